//! `uvms_osc.Model`: the api.md methods over the Rust core.
use super::convert::{from_value, mat_out, native, to_pyerr, to_value, vec_arg, vec_out, xi_arg};
use super::current::flow_arg;
use super::py_modules;
use crate::algorithms as alg;
use crate::algorithms::{Integrator, Terms};
use crate::data::Data;
use crate::hydro::current::Flow;
use crate::model::Model;
use crate::spec::ModelSpec;
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// A floating-base tree of links with hydrodynamics (seed eq. 1). Immutable once built;
/// its scratch space is private and reused by every call.
#[pyclass(name = "Model", module = "uvms_osc._core", frozen)]
pub struct PyModel {
    pub(crate) model: Arc<Model>,
    pub(crate) data: Mutex<Data>,
}

impl PyModel {
    pub fn from_model(model: Model) -> Self {
        let data = Data::new(&model);
        PyModel { model: Arc::new(model), data: Mutex::new(data) }
    }
    fn data(&self) -> std::sync::MutexGuard<'_, Data> {
        // A poisoned lock only means an earlier call panicked; the scratch is overwritten anyway.
        self.data.lock().unwrap_or_else(|e| e.into_inner())
    }
    fn frame(&self, frame: &Bound<'_, PyAny>) -> PyResult<usize> {
        let name: String = frame.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!("frame: expected a str, got {}", frame.get_type()))
        })?;
        self.model.frame_index(&name).map_err(|_| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "frame: unknown frame '{name}'; the model has {}",
                self.model.frames.iter().map(|f| format!("'{}'", f.name)).collect::<Vec<_>>().join(", ")
            ))
        })
    }
    /// A `(rows, cols)` matrix that depends on the configuration only: check `xi`, run the
    /// forward kinematics (GIL released), then `fill` it (the frame Jacobian, `B`, `A`).
    fn kinematic_matrix<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        rows: usize,
        cols: usize,
        fill: impl Fn(&Model, &Data, &mut DMatrix<f64>) + Sync,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = &*self.model;
        let xi = xi_arg(xi, m.nq)?;
        let xi = xi.as_slice()?;
        let out = native(py, || {
            let mut d = self.data();
            alg::forward_kinematics(m, &mut d, xi);
            let mut out = DMatrix::zeros(rows, cols);
            fill(m, &d, &mut out);
            out
        })?;
        Ok(mat_out(py, &out))
    }
}

#[pymethods]
impl PyModel {
    /// Build from the api.md schema dict. Raises ModelError naming the field path.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let v = to_value(d, "")?;
        let spec = ModelSpec::from_value(&v).map_err(to_pyerr)?;
        Ok(PyModel::from_model(Model::new(spec).map_err(to_pyerr)?))
    }

    /// Build from a TOML file with the structure of the schema dict.
    #[staticmethod]
    fn from_toml(path: std::path::PathBuf) -> PyResult<Self> {
        let bytes = std::fs::read(&path)
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display())))?;
        // A file that opens but is not UTF-8 is a bad document, not an I/O failure.
        let text = String::from_utf8(bytes).map_err(|e| {
            super::ModelError::new_err(format!(
                "toml: {}: not valid UTF-8 (at byte {})",
                path.display(),
                e.utf8_error().valid_up_to()
            ))
        })?;
        let spec = ModelSpec::from_toml_str(&text).map_err(to_pyerr)?;
        Ok(PyModel::from_model(Model::new(spec).map_err(to_pyerr)?))
    }

    /// The schema dict; `Model.from_dict(m.to_dict())` rebuilds the same model.
    fn to_dict(&self, py: Python<'_>) -> PyResult<PyObject> {
        from_value(py, &self.model.spec.to_value())
    }

    /// Pickles through the dict form: `Model.from_dict(m.to_dict())`, which rebuilds a model
    /// that computes bitwise the same results (the schema holds every input number exactly).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (PyObject,))> {
        let py = slf.py();
        Ok((slf.get_type().getattr("from_dict")?, (slf.get().to_dict(py)?,)))
    }

    /// Build from a URDF file and an optional hydrodynamics sidecar (docs/urdf.md). The
    /// URDF is mapped to the schema dict by `uvms_osc.urdf` (Python, standard-library XML),
    /// then built as `from_dict` builds it.
    #[classmethod]
    #[pyo3(signature = (path, hydrodynamics=None, base_link=None, *, lock_zero_range=true, xacro_args=None, packages=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_urdf(
        _cls: &Bound<'_, pyo3::types::PyType>,
        path: &Bound<'_, PyAny>,
        hydrodynamics: Option<&Bound<'_, PyAny>>,
        base_link: Option<&str>,
        lock_zero_range: bool,
        xacro_args: Option<&Bound<'_, PyAny>>,
        packages: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let py = path.py();
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("lock_zero_range", lock_zero_range)?;
        kwargs.set_item("xacro_args", xacro_args)?;
        kwargs.set_item("packages", packages)?;
        let spec =
            py_modules::urdf_spec_from_urdf(py)?.call((path, hydrodynamics, base_link), Some(&kwargs))?;
        Self::from_dict(&spec)
    }

    /// Write the model as URDF plus hydrodynamics sidecar; `from_urdf` reads it back.
    #[pyo3(signature = (path, hydrodynamics=None))]
    fn to_urdf(
        &self,
        py: Python<'_>,
        path: &Bound<'_, PyAny>,
        hydrodynamics: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let d = self.to_dict(py)?;
        py_modules::urdf_write_urdf(py)?.call1((d, path, hydrodynamics))?;
        Ok(())
    }

    #[getter]
    fn n_joints(&self) -> usize {
        self.model.n_joints
    }
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq
    }
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv
    }
    #[getter]
    fn n_links(&self) -> usize {
        self.model.n_links()
    }
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.model.links.iter().map(|l| l.name.clone()).collect()
    }
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames.iter().map(|f| f.name.clone()).collect()
    }
    #[getter]
    fn n_thrusters(&self) -> usize {
        self.model.thrusters.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(links={}, n_joints={}, nv={}, frames={}, thrusters={})",
            self.model.n_links(),
            self.model.n_joints,
            self.model.nv,
            self.model.frames.len(),
            self.model.thrusters.len()
        )
    }

    /// `M(theta)`, rigid body plus added mass, (nv, nv).
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let xi = xi_arg(xi, self.model.nq)?;
        let xi = xi.as_slice()?;
        let m = &*self.model;
        let M = native(py, || {
            let mut d = self.data();
            alg::forward_kinematics(m, &mut d, xi);
            alg::crba(m, &mut d);
            d.M.clone()
        })?;
        Ok(mat_out(py, &M))
    }

    /// `d(D(theta, zeta) zeta)/d zeta`, (nv, nv): the derivative of the damping forces with
    /// respect to the generalized velocity, on the velocity relative to `current` (as for
    /// `bias_forces`); symmetric positive semidefinite. The implicit integrator's `H`.
    #[pyo3(signature = (xi, zeta, current = None))]
    fn damping_derivative<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        current: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flow = flow_arg(current)?;
        let m = &*self.model;
        let (xi, zeta) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?);
        let (xi, zeta) = (xi.as_slice()?, zeta.as_slice()?);
        let H = native(py, || {
            let mut d = self.data();
            alg::forward_kinematics(m, &mut d, xi);
            alg::forward_velocity(m, &mut d, zeta);
            alg::damping_derivative(m, &mut d, flow.as_ref());
            d.H.clone()
        })?;
        Ok(mat_out(py, &H))
    }

    /// `C(theta, zeta) zeta`, rigid body plus added mass, (nv,).
    fn coriolis_forces<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.bias_terms(py, xi, zeta, Terms::CORIOLIS)
    }
    /// `D(theta, zeta) zeta`, (nv,).
    fn damping_forces<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.bias_terms(py, xi, zeta, Terms::DAMPING)
    }
    /// `g(xi)`, (nv,).
    fn restoring_forces<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let zeta = PyArray1::<f64>::zeros(py, self.model.nv, false);
        self.bias_terms(py, xi, zeta.as_any(), Terms::RESTORING)
    }
    /// `n = C zeta + D zeta + g` (eq. 6), (nv,). `current`: None (still water), the inertial
    /// current velocity `v_c` (3,), or `(v_c, a_c)` (2, 3) (hydro/current.rs).
    #[pyo3(signature = (xi, zeta, current = None))]
    fn bias_forces<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        current: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let flow = flow_arg(current)?;
        self.bias_terms_in(py, xi, zeta, Terms::ALL, flow.as_ref())
    }

    /// `zeta_dot = M^-1 (tau - n)`, (nv,); `current` as for `bias_forces`.
    #[pyo3(signature = (xi, zeta, tau, current = None))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        current: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = &*self.model;
        let (xi, zeta, tau) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?, vec_arg(tau, "tau", m.nv)?);
        let (xi, zeta, tau) = (xi.as_slice()?, zeta.as_slice()?, tau.as_slice()?);
        let flow = flow_arg(current)?;
        let out = native(py, || {
            let mut out = vec![0.0; m.nv];
            alg::forward_dynamics_in(m, &mut self.data(), xi, zeta, tau, flow.as_ref(), &mut out).map(|_| out)
        })?
        .map_err(to_pyerr)?;
        Ok(vec_out(py, &out))
    }

    /// `tau = M zeta_dot + n`, (nv,).
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        zeta_dot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = &*self.model;
        let (xi, zeta, zd) =
            (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?, vec_arg(zeta_dot, "zeta_dot", m.nv)?);
        let (xi, zeta, zd) = (xi.as_slice()?, zeta.as_slice()?, zd.as_slice()?);
        let out = native(py, || {
            let mut out = vec![0.0; m.nv];
            alg::inverse_dynamics(m, &mut self.data(), xi, zeta, zd, &mut out);
            out
        })?;
        Ok(vec_out(py, &out))
    }

    /// `xi_dot = J_xi(q) zeta` (eqs. 1a, 2), (nq,).
    fn configuration_rate<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = &*self.model;
        let (xi, zeta) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?);
        let mut out = vec![0.0; m.nq];
        alg::configuration_rate(m, xi.as_slice()?, zeta.as_slice()?, &mut out);
        Ok(vec_out(py, &out))
    }

    /// `1/2 zeta^T M zeta`.
    fn kinetic_energy(
        &self,
        py: Python<'_>,
        xi: &Bound<'_, PyAny>,
        zeta: &Bound<'_, PyAny>,
    ) -> PyResult<f64> {
        let m = &*self.model;
        let (xi, zeta) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?);
        let (xi, zeta) = (xi.as_slice()?, zeta.as_slice()?);
        native(py, || alg::kinetic_energy(m, &mut self.data(), xi, zeta))
    }

    /// Inertial position (3,) and scalar-first unit quaternion (4,) of `frame`.
    fn frame_pose<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        let m = &*self.model;
        let f = self.frame(frame)?;
        let xi = xi_arg(xi, m.nq)?;
        let xi = xi.as_slice()?;
        let X = native(py, || {
            let mut d = self.data();
            alg::forward_kinematics(m, &mut d, xi);
            alg::frame_pose(m, &d, f)
        })?;
        Ok((vec_out(py, X.p.as_slice()), vec_out(py, &crate::spatial::rot_to_quat(&X.R))))
    }

    /// (6, nv): maps `zeta` to `[p_dot^I; w^I]` of the frame origin.
    fn frame_jacobian<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        self.kinematic_matrix(py, xi, 6, self.model.nv, |m, d, J| alg::frame_jacobian(m, d, f, J))
    }

    /// (6,): `J_dot zeta`, the frame's classical `[p_ddot^I; w_dot^I]` at `zeta_dot = 0`.
    fn frame_bias_acceleration<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = &*self.model;
        let f = self.frame(frame)?;
        let (xi, zeta) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?);
        let (xi, zeta) = (xi.as_slice()?, zeta.as_slice()?);
        let a = native(py, || {
            let mut d = self.data();
            alg::forward_kinematics(m, &mut d, xi);
            alg::forward_velocity(m, &mut d, zeta);
            alg::frame_bias_acceleration(m, &mut d, f)
        })?;
        Ok(vec_out(py, a.as_slice()))
    }

    /// `B(xi)`, (nv, n_thrusters), with `tau = B u`.
    fn thruster_matrix<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (nv, nt) = (self.model.nv, self.model.thrusters.len());
        self.kinematic_matrix(py, xi, nv, nt, alg::thruster_matrix)
    }

    /// `A(xi) = [B(xi), S^T]`, (nv, n_thrusters + n_joints), with `tau = A u` for the thrust
    /// `u[:n_thrusters]` (N) and the joint motor torques `u[n_thrusters:]` (N m).
    fn actuation_matrix<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (nv, na) = (self.model.nv, self.model.n_actuators());
        self.kinematic_matrix(py, xi, nv, na, alg::actuation_matrix)
    }

    /// `(lower, upper)`, each (n_thrusters + n_joints,): thrust `f_min`, `f_max` (N), then
    /// `-effort`, `+effort` (N m) per joint; `-inf`/`+inf` where unlimited.
    #[getter]
    fn actuator_limits<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        (vec_out(py, &self.model.actuator_lower), vec_out(py, &self.model.actuator_upper))
    }

    /// (n_thrusters + n_joints,): first-order time constants (s) of the actuators; 0 is no
    /// lag (the joint motors have none).
    #[getter]
    fn actuator_time_constants<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.model.actuator_time_constant)
    }

    #[getter]
    fn n_actuators(&self) -> usize {
        self.model.n_actuators()
    }

    /// One integration step under constant `tau`: returns the new `(xi, zeta)`.
    /// `integrator` is "euler" (the paper's ODE1), "euler_exp", "rk4", "implicit" or "rosenbrock2";
    /// `current` (as for `bias_forces`) is held over the step.
    #[pyo3(signature = (xi, zeta, tau, dt, integrator = "euler", current = None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        dt: f64,
        integrator: &str,
        current: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        let flow = flow_arg(current)?;
        let m = &*self.model;
        let method: Integrator = integrator.parse().map_err(to_pyerr)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PyValueError::new_err(format!("dt: must be positive and finite, got {dt}")));
        }
        let (xi, zeta, tau) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?, vec_arg(tau, "tau", m.nv)?);
        let (mut x, mut z) = (xi.as_slice()?.to_vec(), zeta.as_slice()?.to_vec());
        let tau = tau.as_slice()?;
        native(py, || alg::step_in(m, &mut self.data(), &mut x, &mut z, tau, dt, method, flow.as_ref()))?
            .map_err(to_pyerr)?;
        Ok((vec_out(py, &x), vec_out(py, &z)))
    }
}

impl PyModel {
    fn bias_terms<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        terms: Terms,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.bias_terms_in(py, xi, zeta, terms, None)
    }

    fn bias_terms_in<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        terms: Terms,
        flow: Option<&Flow>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = &*self.model;
        let (xi, zeta) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?);
        let (xi, zeta) = (xi.as_slice()?, zeta.as_slice()?);
        let out = native(py, || {
            let mut d = self.data();
            let mut out = vec![0.0; m.nv];
            alg::forward_kinematics(m, &mut d, xi);
            alg::rnea_in(m, &mut d, zeta, None, terms, flow, &mut out);
            out
        })?;
        Ok(vec_out(py, &out))
    }
}
