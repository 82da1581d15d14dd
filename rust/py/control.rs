//! `uvms_osc.TaskPriorityController`: the Rust controller (eqs. 9–18) with Python tasks.
//! Built-in tasks (`native_spec()` not None, see `native.rs`) are evaluated natively; any
//! other task object is called back for `jacobian(model, xi)` and
//! `bias_acceleration(model, xi, zeta)`.
use super::convert::{mat_arg, mat_out, to_pyerr, vec_arg, vec_out, xi_arg};
use super::model::PyModel;
use crate::control::{
    form_projectors, Controller, ControllerData, Projectors, RankTransition, TaskColumns, TaskKind,
    DEFAULT_RANK_THRESHOLD, DEFAULT_TRANSITION_WIDTH,
};
use crate::data::Data;
use crate::model::Model;
use nalgebra::{DMatrix, DVector};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::sync::{Arc, Mutex};

pub(crate) struct State {
    pub data: Data,
    pub cd: ControllerData,
}

#[pyclass(name = "TaskPriorityController", module = "uvms_osc._core", frozen)]
pub struct PyController {
    pub(crate) model_py: Py<PyModel>,
    pub(crate) model: Arc<Model>,
    pub(crate) ctrl: Controller,
    pub(crate) tasks: Vec<PyObject>,
    pub(crate) state: Mutex<State>,
}

/// `rank_threshold` as one value per task; None is the core's [`DEFAULT_RANK_THRESHOLD`].
pub(crate) fn thresholds(rank_threshold: Option<&Bound<'_, PyAny>>, r: usize) -> PyResult<Vec<f64>> {
    per_task(rank_threshold, DEFAULT_RANK_THRESHOLD, "rank_threshold", r)
}

/// A float for every task or one per task; None is `default` for every task.
pub(crate) fn per_task(
    value: Option<&Bound<'_, PyAny>>,
    default: f64,
    name: &str,
    r: usize,
) -> PyResult<Vec<f64>> {
    let obj = match value {
        Some(o) if !o.is_none() => o.clone(),
        _ => return Ok(vec![default; r]),
    };
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(vec![x; r]);
    }
    obj.extract::<Vec<f64>>()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected a float or a sequence of floats")))
}

impl PyController {
    /// Prepare + external tasks + solve; the state lock is held by the caller.
    pub(crate) fn run(
        &self,
        py: Python<'_>,
        st: &mut State,
        xi: &[f64],
        zeta: &[f64],
        a: &[f64],
    ) -> PyResult<()> {
        let m = &*self.model;
        let State { data, cd } = st;
        let ctrl = &self.ctrl;
        let prep = super::convert::native(py, || ctrl.prepare(m, data, cd, xi, zeta))?;
        prep.map_err(to_pyerr)?;
        for (i, k) in ctrl.tasks.iter().enumerate() {
            if let TaskKind::External(d) = k {
                let t = self.tasks[i].bind(py);
                let xi_a = vec_out(py, xi);
                let z_a = vec_out(py, zeta);
                let J = t.call_method1("jacobian", (self.model_py.bind(py), &xi_a))?;
                let (_, _, flat) = mat_arg(&J, &format!("tasks[{i}].jacobian()"), Some(*d), Some(m.nv))?;
                let jd = t.call_method1("bias_acceleration", (self.model_py.bind(py), &xi_a, &z_a))?;
                let jd = vec_arg(&jd, &format!("tasks[{i}].bias_acceleration()"), *d)?;
                cd.jacobian_rows_mut(i).copy_from_slice(&flat);
                cd.bias_mut(i).copy_from_slice(jd.as_slice()?);
            }
        }
        // N_i is not formed here: the output forms it from the factors when it is read.
        super::convert::native(py, || ctrl.solve(cd, a, Projectors::Skip))?;
        Ok(())
    }
}

#[pymethods]
impl PyController {
    /// `TaskPriorityController(model_estimate, tasks, rank_threshold=None,
    /// rank_transition="hard", transition_width=None)`: eqs. (9)–(18) on the estimated model.
    /// `rank_threshold` (float or one per task) bounds the eigenvalues of
    /// `J_i M^-1 N_i J_i^T` that count as controllable; None takes `DEFAULT_RANK_THRESHOLD`
    /// (the core's constant, exported as `uvms_osc._core.DEFAULT_RANK_THRESHOLD`).
    /// `rank_transition="smooth"` blends each eigen-direction in from weight 0 at `eps_i` to 1
    /// at `eps_i (1 + transition_width_i)` (C^1), so `tau` is continuous across rank changes;
    /// `transition_width` is a float or one per task (None: `DEFAULT_TRANSITION_WIDTH`).
    #[new]
    #[pyo3(signature = (model_estimate, tasks, rank_threshold = None, rank_transition = "hard", transition_width = None))]
    fn new(
        model_estimate: Bound<'_, PyModel>,
        tasks: &Bound<'_, PyAny>,
        rank_threshold: Option<&Bound<'_, PyAny>>,
        rank_transition: &str,
        transition_width: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = model_estimate.get().model.clone();
        let mut objs = Vec::new();
        let mut kinds = Vec::new();
        for (i, t) in tasks.try_iter()?.enumerate() {
            let t = t?;
            if t.hasattr("bind")? {
                t.call_method1("bind", (&model_estimate,))?;
            }
            kinds.push(super::native::task(&model, &t, i)?);
            objs.push(t.unbind());
        }
        let th = thresholds(rank_threshold, kinds.len())?;
        let transition = match rank_transition {
            "hard" => RankTransition::Hard,
            "smooth" => RankTransition::Smooth,
            other => {
                return Err(PyValueError::new_err(format!(
                    "rank_transition: expected 'hard' or 'smooth', got '{other}'"
                )))
            }
        };
        let widths = per_task(transition_width, DEFAULT_TRANSITION_WIDTH, "transition_width", kinds.len())?;
        let ctrl = Controller::new(&model, kinds, th)
            .map_err(to_pyerr)?
            .with_transition(transition, widths)
            .map_err(to_pyerr)?;
        let cd = ctrl.data(&model);
        let data = Data::new(&model);
        Ok(PyController {
            model_py: model_estimate.unbind(),
            model,
            ctrl,
            tasks: objs,
            state: Mutex::new(State { data, cd }),
        })
    }

    #[getter]
    fn tasks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.tasks.iter().map(|t| t.bind(py)))
    }
    #[getter]
    fn model_estimate(&self, py: Python<'_>) -> Py<PyModel> {
        self.model_py.clone_ref(py)
    }
    /// The controller's model (alias of `model_estimate`, as `uvms_osc.simulate` expects).
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model_py.clone_ref(py)
    }
    #[getter]
    fn rank_thresholds(&self) -> Vec<f64> {
        self.ctrl.thresholds.clone()
    }
    /// "hard" (the paper's eigenvalue threshold) or "smooth".
    #[getter]
    fn rank_transition(&self) -> &'static str {
        match self.ctrl.transition {
            RankTransition::Hard => "hard",
            RankTransition::Smooth => "smooth",
        }
    }
    /// Per task, the smooth transition's band is `eps_i .. eps_i (1 + transition_width_i)`.
    #[getter]
    fn transition_widths(&self) -> Vec<f64> {
        self.ctrl.transition_widths.clone()
    }
    #[getter]
    fn dims(&self) -> Vec<usize> {
        self.ctrl.dims.clone()
    }

    /// Evaluate eqs. (9)–(18) at `(xi, zeta)` for the desired task accelerations (one array
    /// per task). Returns a `uvms_osc.control.output.ControlOutput`.
    fn compute<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        zeta: &Bound<'py, PyAny>,
        accelerations: &Bound<'py, PyAny>,
    ) -> PyResult<PyObject> {
        let m = &*self.model;
        let (xi, zeta) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?);
        let (xi, zeta) = (xi.as_slice()?, zeta.as_slice()?);
        let r = self.ctrl.tasks.len();
        let items: Vec<Bound<'py, PyAny>> = accelerations
            .try_iter()
            .map_err(|_| {
                PyTypeError::new_err(format!(
                    "accelerations: expected a sequence of {} arrays (one per task), got {}",
                    self.ctrl.tasks.len(),
                    accelerations.get_type()
                ))
            })?
            .collect::<PyResult<_>>()?;
        if items.len() != r {
            return Err(PyValueError::new_err(format!(
                "accelerations: expected {r} arrays (one per task), got {}",
                items.len()
            )));
        }
        let mut a = Vec::with_capacity(self.ctrl.total_dim());
        for (i, it) in items.iter().enumerate() {
            a.extend_from_slice(vec_arg(it, &format!("accelerations[{i}]"), self.ctrl.dims[i])?.as_slice()?);
        }
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        self.run(py, &mut st, xi, zeta, &a)?;
        output(py, &self.ctrl, &st.cd)
    }

    /// Pickles as `TaskPriorityController(model_estimate, tasks, rank_thresholds,
    /// rank_transition, transition_widths)` (the model through its dict form); the copy
    /// computes bitwise the same outputs.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Py<PyModel>, Bound<'py, PyList>, Vec<f64>, &'static str, Vec<f64>))>
    {
        let py = slf.py();
        let c = slf.get();
        Ok((
            slf.get_type().into_any(),
            (
                c.model_py.clone_ref(py),
                PyList::new(py, c.tasks.iter().map(|t| t.bind(py)))?,
                c.ctrl.thresholds.clone(),
                c.rank_transition(),
                c.ctrl.transition_widths.clone(),
            ),
        ))
    }

    fn __repr__(&self) -> String {
        let smooth = match self.ctrl.transition {
            RankTransition::Hard => String::new(),
            RankTransition::Smooth => {
                format!(", rank_transition='smooth', transition_width={:?}", self.ctrl.transition_widths)
            }
        };
        format!(
            "TaskPriorityController({} tasks, rank_threshold={:?}{smooth})",
            self.ctrl.tasks.len(),
            self.ctrl.thresholds
        )
    }
}

/// What `compute` hands to `uvms_osc.control.output.CoreControlOutput`: copies of the few
/// factors of one solve, from which the output's fields are converted (and `N_i` formed, as
/// `Projectors::Form` would) on first access.
#[pyclass(name = "ControlFactors", module = "uvms_osc._core", frozen)]
pub struct PyControlFactors {
    columns: Vec<TaskColumns>,
    task_row: Vec<usize>,
    Jt: DMatrix<f64>,
    PJt: DMatrix<f64>,
    Lambda: Vec<DMatrix<f64>>,
    U: Vec<DMatrix<f64>>,
    eigenvalues: Vec<DVector<f64>>,
    weights: Vec<DVector<f64>>,
    rank: Vec<usize>,
    tau_i: DMatrix<f64>,
    Minv: DMatrix<f64>,
}

impl PyControlFactors {
    /// Task `i`'s eigenvectors `U_i` (the first `rank` columns are its controllable basis),
    /// their transition weights and its rank `m_i`, for `GSTAKernel.advance`.
    pub(crate) fn task_basis(&self, i: usize) -> Option<(&DMatrix<f64>, &[f64], usize)> {
        let (U, w, &m) = (self.U.get(i)?, self.weights.get(i)?, self.rank.get(i)?);
        (m <= U.ncols() && m <= w.len()).then_some((U, w.as_slice(), m))
    }
}

#[pymethods]
impl PyControlFactors {
    /// The task Jacobians `J_i`, one (d_i, nv) array per task.
    fn jacobians<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(
            py,
            (0..self.task_row.len() - 1).map(|i| {
                let (a, b) = (self.task_row[i], self.task_row[i + 1]);
                mat_out(py, &self.Jt.columns(a, b - a).transpose())
            }),
        )
    }
    /// `M^-1` of the estimate, (nv, nv).
    fn mass_inverse<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        mat_out(py, &self.Minv)
    }
    /// `tau_i` (eq. 17), one (nv,) array per task.
    fn task_torques<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.tau_i.column_iter().map(|c| vec_out(py, c.as_slice())))
    }
    /// `N_i` (eq. 9), one (nv, nv) array per task, formed from the factors.
    fn projectors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let nv = self.Jt.nrows();
        let dmax = self.U.iter().map(|u| u.nrows()).max().unwrap_or(0);
        let mut N: Vec<DMatrix<f64>> = self.U.iter().map(|_| DMatrix::identity(nv, nv)).collect();
        let (mut a, mut b, mut c) = (vec![0.0; nv * dmax], vec![0.0; nv * dmax], vec![0.0; nv * dmax]);
        py.allow_threads(|| {
            form_projectors(
                &self.columns,
                &self.task_row,
                &self.Jt,
                &self.PJt,
                &self.Lambda,
                &mut N,
                &mut a,
                &mut b,
                &mut c,
            )
        });
        PyList::new(py, N.iter().map(|n| mat_out(py, n)))
    }
    /// `Lambda_i` (eq. 11), one (d_i, d_i) array per task.
    fn task_inertias<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.Lambda.iter().map(|l| mat_out(py, l)))
    }
    /// The first `m_i` eigenvectors of `Phi_i`, one (d_i, m_i) array per task.
    fn controllable_bases<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(
            py,
            self.U.iter().zip(&self.rank).map(|(u, &m)| mat_out(py, &u.columns(0, m).into_owned())),
        )
    }
    /// All eigenvalues of `Phi_i`, decreasing, one (d_i,) array per task.
    fn eigenvalues<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.eigenvalues.iter().map(|e| vec_out(py, e.as_slice())))
    }
    /// The weight of each controllable direction in `Lambda_i`, one (m_i,) array per task.
    fn transition_weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.weights.iter().zip(&self.rank).map(|(w, &m)| vec_out(py, &w.as_slice()[..m])))
    }
}

/// A `uvms_osc.control.output.CoreControlOutput`: `tau` and `ranks` now, the other fields from
/// a copy of the factors when they are first read.
pub(crate) fn output(py: Python<'_>, ctrl: &Controller, cd: &ControllerData) -> PyResult<PyObject> {
    let factors = PyControlFactors {
        columns: ctrl.columns.clone(),
        task_row: cd.task_row.clone(),
        Jt: cd.Jt.clone(),
        PJt: cd.PJt.clone(),
        Lambda: cd.Lambda.clone(),
        U: cd.U.clone(),
        eigenvalues: cd.eigenvalues.clone(),
        weights: cd.weights.clone(),
        rank: cd.rank.clone(),
        tau_i: cd.tau_i.clone(),
        Minv: cd.Minv.clone(),
    };
    let tau = vec_out(py, cd.tau.as_slice());
    let ranks = PyList::new(py, cd.rank.iter())?;
    Ok(super::py_modules::core_control_output(py)?.call1((tau, ranks, Py::new(py, factors)?))?.unbind())
}
