//! `uvms_osc.ThrusterAllocator`: box-constrained weighted least-squares allocation of `tau`
//! to the thrusters and joint motors (rust/actuators/).
use super::convert::{mat_arg, native, to_pyerr, vec_arg, vec_out, xi_arg};
use super::model::PyModel;
use crate::actuators::{Allocator, AllocatorData, Priority};
use crate::algorithms::forward_kinematics;
use crate::data::Data;
use crate::model::Model;
use nalgebra::DMatrix;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};

pub(crate) struct AllocState {
    pub data: Data,
    pub ad: AllocatorData,
}

#[pyclass(name = "ThrusterAllocator", module = "uvms_osc._core", frozen)]
pub struct PyAllocator {
    pub(crate) model_py: Py<PyModel>,
    pub(crate) model: Arc<Model>,
    pub(crate) alloc: Allocator,
    state: Mutex<AllocState>,
}

/// A core `Model`, or one built from `model.to_dict()` (e.g. the NumPy reference model).
pub(crate) fn core_model<'py>(model: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyModel>> {
    if let Ok(m) = model.downcast::<PyModel>() {
        return Ok(m.clone());
    }
    if model.hasattr("to_dict")? {
        let d = model.call_method0("to_dict")?;
        let spec =
            crate::spec::ModelSpec::from_value(&super::convert::to_value(&d, "")?).map_err(to_pyerr)?;
        let m = Model::new(spec).map_err(to_pyerr)?;
        return Bound::new(model.py(), PyModel::from_model(m));
    }
    Err(PyTypeError::new_err(format!("model: expected a uvms_osc Model, got {}", model.get_type())))
}

#[pymethods]
impl PyAllocator {
    /// `ThrusterAllocator(model, weights=None, regularization=0.0, priority="flat")`: solves
    /// `min ||W^(1/2) (A u - tau)||^2 + regularization ||u||^2` subject to
    /// `lower <= u <= upper`, with `A = model.actuation_matrix(xi)`, `W = diag(weights)` over
    /// the nv rows of `tau` (default all ones) and the bounds `model.actuator_limits`.
    /// `priority="tasks"`: lexicographic in the tasks' acceleration misses first
    /// (`allocate` then needs `jacobians` and `mass_inverse`).
    #[new]
    #[pyo3(signature = (model, weights = None, regularization = 0.0, priority = "flat"))]
    fn new(
        model: &Bound<'_, PyAny>,
        weights: Option<&Bound<'_, PyAny>>,
        regularization: f64,
        priority: &str,
    ) -> PyResult<Self> {
        let priority = match priority {
            "flat" => Priority::Flat,
            "tasks" => Priority::Tasks,
            other => {
                return Err(PyValueError::new_err(format!(
                    "priority: expected \"flat\" or \"tasks\", got {other:?}"
                )))
            }
        };
        let model_py = core_model(model)?;
        let m = model_py.get().model.clone();
        let weights = match weights {
            Some(w) if !w.is_none() => Some(weight_arg(w, m.nv)?),
            _ => None,
        };
        let alloc = Allocator::new(&m, weights, regularization).map_err(to_pyerr)?.with_priority(priority);
        let ad = alloc.data(&m);
        let data = Data::new(&m);
        Ok(PyAllocator {
            model_py: model_py.unbind(),
            model: m,
            alloc,
            state: Mutex::new(AllocState { data, ad }),
        })
    }

    /// Allocate `tau` (nv,) at `xi`. Returns a `uvms_osc.actuators.Allocation` with `u`
    /// (commands within the limits), `tau` (the realized `A u`), `residual` (`A u - tau`),
    /// `saturated` (bool per actuator, at a finite limit), `cost` (the objective),
    /// `iterations` and `converged`; with `jacobians` also `level_costs`.
    ///
    /// `jacobians`: the task Jacobians `J_i` ((d_i, nv) each, in priority order) and
    /// `mass_inverse` `M^-1` (nv, nv) of the controller's step; required with
    /// `priority="tasks"`, optional otherwise (then only `level_costs` is added). `limits`:
    /// `(lower, upper)` in force for this call (a fault the allocator is told of); default the
    /// allocator's own. Consecutive calls with the same task dims warm-start from the last `u`.
    #[pyo3(signature = (xi, tau, jacobians = None, mass_inverse = None, limits = None))]
    fn allocate(
        &self,
        py: Python<'_>,
        xi: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
        jacobians: Option<&Bound<'_, PyAny>>,
        mass_inverse: Option<&Bound<'_, PyAny>>,
        limits: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyObject> {
        let m = &*self.model;
        let (nv, na) = (m.nv, self.alloc.n_actuators());
        let (xi, tau) = (xi_arg(xi, m.nq)?, vec_arg(tau, "tau", nv)?);
        let (xi, tau) = (xi.as_slice()?, tau.as_slice()?);
        let jacobians = jacobians.filter(|j| !j.is_none());
        let mass_inverse = mass_inverse.filter(|j| !j.is_none());
        if self.alloc.priority == Priority::Tasks && (jacobians.is_none() || mass_inverse.is_none()) {
            return Err(PyValueError::new_err(
                "allocate: priority=\"tasks\" needs jacobians (the task Jacobians) and mass_inverse (M^-1)",
            ));
        }
        let tasks = match (jacobians, mass_inverse) {
            (Some(js), Some(mi)) => {
                let mut dims = Vec::new();
                let mut cols: Vec<f64> = Vec::new();
                for (i, j) in js.try_iter()?.enumerate() {
                    let (r, _, flat) = mat_arg(&j?, &format!("jacobians[{i}]"), None, Some(nv))?;
                    dims.push(r);
                    cols.extend(flat); // row-major J_i = column-major J_i^T
                }
                let d: usize = dims.iter().sum();
                let jt = DMatrix::from_column_slice(nv, d, &cols);
                let (_, _, mflat) = mat_arg(mi, "mass_inverse", Some(nv), Some(nv))?;
                let minv = DMatrix::from_row_slice(nv, nv, &mflat);
                let mut task_row = vec![0];
                for &x in &dims {
                    task_row.push(task_row.last().unwrap() + x);
                }
                Some((dims, jt, task_row, minv))
            }
            (None, None) => None,
            _ => return Err(PyValueError::new_err("allocate: jacobians and mass_inverse go together")),
        };
        let (lower, upper) = match limits.filter(|l| !l.is_none()) {
            Some(l) => {
                let (lo, hi): (Bound<'_, PyAny>, Bound<'_, PyAny>) = l
                    .extract()
                    .map_err(|_| PyValueError::new_err("limits: expected a pair (lower, upper)"))?;
                let lo = bound_arg(&lo, "limits[0]", na)?;
                let hi = bound_arg(&hi, "limits[1]", na)?;
                if let Some(j) = (0..na).find(|&j| !(lo[j] <= hi[j])) {
                    return Err(PyValueError::new_err(format!(
                        "limits: lower[{j}] = {} exceeds upper[{j}] = {}",
                        lo[j], hi[j]
                    )));
                }
                (lo, hi)
            }
            None => (self.alloc.lower.clone(), self.alloc.upper.clone()),
        };
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let AllocState { data, ad } = &mut *st;
        let alloc = &self.alloc;
        if let Some((dims, ..)) = &tasks {
            if ad.levels.as_ref().map(|l| &l.dims) != Some(dims) {
                *ad = alloc.data_tasks(m, dims);
            }
        }
        ad.set_limits(&lower, &upper);
        native(py, || {
            forward_kinematics(m, data, xi);
            match &tasks {
                Some((_, jt, task_row, minv)) => alloc.allocate_tasks(m, data, ad, tau, jt, task_row, minv),
                None => alloc.allocate(m, data, ad, tau),
            }
        })?;
        allocation(py, ad, tasks.is_some())
    }

    /// Pickles as `ThrusterAllocator(model, weights, regularization, priority)`.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Py<PyModel>, Vec<f64>, f64, &'static str))> {
        let c = slf.get();
        Ok((
            slf.get_type().into_any(),
            (
                c.model_py.clone_ref(slf.py()),
                c.alloc.weights.clone(),
                c.alloc.regularization,
                priority_name(c.alloc.priority),
            ),
        ))
    }

    /// `"flat"` or `"tasks"`.
    #[getter]
    fn priority(&self) -> &'static str {
        priority_name(self.alloc.priority)
    }

    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model_py.clone_ref(py)
    }
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vec_out(py, &self.alloc.weights)
    }
    #[getter]
    fn regularization(&self) -> f64 {
        self.alloc.regularization
    }
    /// `(lower, upper)` of the commands, as `model.actuator_limits`.
    #[getter]
    fn limits<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray1<f64>>) {
        (vec_out(py, &self.alloc.lower), vec_out(py, &self.alloc.upper))
    }
    #[getter]
    fn n_actuators(&self) -> usize {
        self.alloc.n_actuators()
    }

    fn __repr__(&self) -> String {
        format!(
            "ThrusterAllocator(n_actuators={}, regularization={}, priority={:?})",
            self.alloc.n_actuators(),
            self.alloc.regularization,
            priority_name(self.alloc.priority)
        )
    }
}

/// `n` bounds: numbers, infinite allowed, NaN not.
fn bound_arg(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = super::py_modules::numpy_ascontiguousarray(obj.py())?
        .call1((obj, "float64"))
        .and_then(|a| a.call_method0("tolist"))
        .and_then(|l| l.extract())
        .map_err(|e| PyValueError::new_err(format!("{name}: expected {n} numbers: {e}")))?;
    if v.len() != n {
        return Err(PyValueError::new_err(format!("{name}: expected {n} numbers, got {}", v.len())));
    }
    if let Some(j) = v.iter().position(|x| x.is_nan()) {
        return Err(PyValueError::new_err(format!("{name}: entry {j} is NaN")));
    }
    Ok(v)
}

/// `weights`: a number (every row) or `nv` numbers.
fn weight_arg(w: &Bound<'_, PyAny>, nv: usize) -> PyResult<Vec<f64>> {
    if let Ok(x) = w.extract::<f64>() {
        return Ok(vec![x; nv]);
    }
    Ok(vec_arg(w, "weights", nv)?.as_slice()?.to_vec())
}

pub(crate) fn priority_name(p: Priority) -> &'static str {
    match p {
        Priority::Flat => "flat",
        Priority::Tasks => "tasks",
    }
}

pub(crate) fn allocation(py: Python<'_>, ad: &AllocatorData, levels: bool) -> PyResult<PyObject> {
    let kw = PyDict::new(py);
    kw.set_item("u", vec_out(py, &ad.u))?;
    kw.set_item("tau", vec_out(py, ad.tau.as_slice()))?;
    kw.set_item("residual", vec_out(py, ad.residual.as_slice()))?;
    kw.set_item("saturated", numpy::PyArray1::from_slice(py, &ad.saturated))?;
    kw.set_item("cost", ad.info.cost)?;
    kw.set_item("iterations", ad.info.iterations)?;
    kw.set_item("converged", ad.info.converged)?;
    if levels && ad.levels.is_some() {
        kw.set_item("level_costs", vec_out(py, &ad.level_costs))?;
    }
    Ok(super::py_modules::allocation(py)?.call((), Some(&kw))?.unbind())
}
