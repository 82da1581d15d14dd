//! `uvms_osc.Simulator` (the native closed loop) and `simulate_batch` (many loops on rayon
//! threads, GIL released, deterministic whatever the thread count).
use super::control::PyController;
use super::convert::{count_arg, native, to_pyerr, vec_arg};
use super::current::{current_arg, current_dict};
use super::model::PyModel;
use super::py_modules;
use crate::actuators::{CommandStage, FaultKind, ThrusterFault};
use crate::algorithms::Integrator;
use crate::sim::{check_counts, SimState};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::IntoPyArray;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use std::sync::Mutex;

#[pyclass(name = "Simulator", module = "uvms_osc._core", frozen)]
pub struct PySimulator {
    state: Mutex<SimState>,
    task_names: Vec<String>,
    metadata: PyObject,
}

fn rows2(py: Python<'_>, flat: &[f64], k: usize, w: usize) -> PyObject {
    Array2::from_shape_vec((k, w), flat[..k * w].to_vec())
        .expect("shape")
        .into_pyarray(py)
        .into_any()
        .unbind()
}

/// Columns `cols` of the first `k` rows of a row-major buffer `w` wide, as a `k x cols.len()`
/// array (one task's block of the flat recording).
fn columns(py: Python<'_>, flat: &[f64], k: usize, w: usize, cols: std::ops::Range<usize>) -> PyObject {
    Array2::from_shape_fn((k, cols.len()), |(t, c)| flat[t * w + cols.start + c])
        .into_pyarray(py)
        .into_any()
        .unbind()
}

#[pymethods]
impl PySimulator {
    /// `Simulator(plant, controller, task_laws, references, xi0, zeta0, t_final, dt,
    /// integrator="euler", current=None, allocator=None, control_dt=None, record="control",
    /// options=None)`: the closed loop of `uvms_osc.simulate`, run natively. Every law,
    /// reference and task must describe itself through `native_spec()` (the built-in `PD`,
    /// `GSTA`, `MinJerkWaypoints`, `PoseReference`, `JointReference` and tasks do; see
    /// `native.rs`); everything else runs through `uvms_osc.simulate`. `current`: the sea
    /// current the plant moves in, as plain data (`current.rs`); the controller does not know it.
    /// With `allocator=ThrusterAllocator(...)`, `tau` goes through the allocation, the plant's
    /// thruster lag and limits, and the plant gets `A u_actual` (as in `uvms_osc.simulate`).
    /// `control_dt` (a multiple of `dt`) is the control period, `record` "control" or "step";
    /// `options` a `uvms_osc.RunOptions`, under the keyword arguments given.
    #[new]
    /// `faults`: `uvms_osc.ThrusterFault`s on the plant's thrusters (`tell_allocator`: the
    /// allocator solves within the faulted limits from each fault's time on). `command_stage`:
    /// `"hold"`, `"lag_inverse"` or `"lag_allocate"` (`uvms_osc.actuators.COMMAND_STAGES`).
    #[pyo3(signature = (plant, controller, task_laws, references, xi0, zeta0, t_final = None, dt = None, integrator = None, current = None, allocator = None, control_dt = None, record = None, options = None, faults = None, tell_allocator = None, command_stage = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        plant: Bound<'_, PyModel>,
        controller: Bound<'_, PyController>,
        task_laws: &Bound<'_, PyAny>,
        references: &Bound<'_, PyAny>,
        xi0: &Bound<'_, PyAny>,
        zeta0: &Bound<'_, PyAny>,
        t_final: Option<&Bound<'_, PyAny>>,
        dt: Option<&Bound<'_, PyAny>>,
        integrator: Option<&Bound<'_, PyAny>>,
        current: Option<&Bound<'_, PyAny>>,
        allocator: Option<&Bound<'_, PyAny>>,
        control_dt: Option<&Bound<'_, PyAny>>,
        record: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyAny>>,
        faults: Option<&Bound<'_, PyAny>>,
        tell_allocator: Option<&Bound<'_, PyAny>>,
        command_stage: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        // One record of the run settings: `options` with every keyword given layered over it.
        let given = PyDict::new(py);
        for (k, v) in [
            ("t_final", t_final),
            ("dt", dt),
            ("integrator", integrator),
            ("current", current),
            ("allocator", allocator),
            ("control_dt", control_dt),
            ("record", record),
            ("faults", faults),
            ("tell_allocator", tell_allocator),
            ("command_stage", command_stage),
        ] {
            if let Some(v) = v {
                given.set_item(k, v)?;
            }
        }
        let opts = py_modules::run_options_resolve(py)?.call((options,), Some(&given))?;
        opts.call_method1("check_controller", (&controller,))?;
        let t_final: f64 = opts.getattr("t_final")?.extract()?;
        let dt: f64 = opts.getattr("dt")?.extract()?;
        let integrator: String = opts.getattr("integrator")?.extract()?;
        let control_dt: Option<f64> = opts.getattr("control_dt")?.extract()?;
        let record_steps = opts.getattr("record")?.extract::<String>()? == "step";
        let current_obj = opts.getattr("current")?;
        let current = current_arg(if current_obj.is_none() { None } else { Some(&current_obj) })?;
        let allocator_obj = opts.getattr("allocator")?;
        let allocator: Option<Bound<'_, super::actuators::PyAllocator>> = if allocator_obj.is_none() {
            None
        } else {
            let kind = allocator_obj.get_type().name()?.to_string();
            Some(allocator_obj.downcast_into().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "allocator: expected a uvms_osc.ThrusterAllocator or None, got {kind}"
                ))
            })?)
        };
        let faults_obj = opts.getattr("faults")?;
        let faults_py = if faults_obj.len()? > 0 { Some(faults_obj.clone()) } else { None };
        let faults = fault_list(Some(&faults_obj))?;
        let tell_allocator: bool = opts.getattr("tell_allocator")?.extract()?;
        let stage: CommandStage =
            opts.getattr("command_stage")?.extract::<String>()?.parse().map_err(to_pyerr)?;
        if !(dt.is_finite() && dt > 0.0) || !(t_final.is_finite() && t_final >= 0.0) {
            return Err(PyValueError::new_err("dt must be positive and t_final nonnegative, both finite"));
        }
        let method: Integrator = integrator.parse().map_err(to_pyerr)?;
        let c = controller.get();
        let pm = plant.get().model.clone();
        let dims = c.ctrl.dims.clone();
        let laws_py: Vec<Bound<'_, PyAny>> = task_laws.try_iter()?.collect::<PyResult<_>>()?;
        let refs_py: Vec<Bound<'_, PyAny>> = references.try_iter()?.collect::<PyResult<_>>()?;
        check_counts(dims.len(), laws_py.len(), refs_py.len()).map_err(to_pyerr)?;
        let laws = laws_py
            .iter()
            .enumerate()
            .map(|(i, l)| super::native::law(l, dims[i], i))
            .collect::<PyResult<Vec<_>>>()?;
        let refs = refs_py
            .iter()
            .enumerate()
            .map(|(i, r)| super::native::reference(r, i))
            .collect::<PyResult<Vec<_>>>()?;
        let xi0 = super::convert::xi_named(xi0, "xi0", pm.nq)?.as_slice()?.to_vec();
        let zeta0 = vec_arg(zeta0, "zeta0", pm.nv)?.as_slice()?.to_vec();
        let n_steps_f = (t_final / dt).round();
        let act_row = if allocator.is_some() { 2 * (pm.n_actuators() + pm.nv) } else { 0 };
        let row = (pm.nq + 2 * pm.nv + 1 + c.ctrl.dims.iter().sum::<usize>() * 8 + act_row) as f64 * 8.0;
        if n_steps_f * row > 8.0 * (1u64 << 30) as f64 {
            return Err(PyValueError::new_err(format!(
                "t_final / dt = {n_steps_f:.0} steps would need {:.1} GiB of recording; run shorter horizons",
                n_steps_f * row / (1u64 << 30) as f64
            )));
        }
        let n_steps = n_steps_f as usize;
        let mut st =
            SimState::new(pm, c.model.clone(), c.ctrl.clone(), laws, refs, xi0, zeta0, dt, n_steps, method)
                .and_then(|st| st.with_control(control_dt, record_steps))
                .map_err(to_pyerr)?;
        st = st.with_current(current.clone());
        if let Some(a) = &allocator {
            st = st.with_actuators(a.get().alloc.clone()).map_err(to_pyerr)?;
        }
        st = st.with_faults(faults, tell_allocator).map_err(to_pyerr)?;
        st = st.with_command_stage(stage).map_err(to_pyerr)?;
        let task_names = c
            .tasks
            .iter()
            .map(|t| {
                t.bind(py).getattr("name").and_then(|n| n.extract()).unwrap_or_else(|_| "task".to_string())
            })
            .collect();
        let kw = PyDict::new(py);
        kw.set_item("dt", dt)?;
        kw.set_item("t_final", t_final)?;
        kw.set_item("integrator", &integrator)?;
        kw.set_item("control_dt", st.model.control_dt)?;
        kw.set_item("record", if record_steps { "step" } else { "control" })?;
        kw.set_item("plant_integration", "native")?;
        kw.set_item("laws", PyList::new(py, &laws_py)?)?;
        kw.set_item("tasks", PyList::new(py, c.tasks.iter().map(|t| t.bind(py)))?)?;
        kw.set_item("controller", &controller)?;
        kw.set_item("plant", &plant)?;
        kw.set_item("simulator", "uvms_osc._core.Simulator")?;
        kw.set_item("current", current_dict(py, current.as_ref())?)?;
        kw.set_item("allocator", &allocator)?;
        if let Some(f) = faults_py {
            kw.set_item("faults", f)?;
            kw.set_item("tell_allocator", tell_allocator)?;
        }
        kw.set_item("command_stage", stage.name())?;
        let meta = py_modules::run_metadata(py)?.call((), Some(&kw))?;
        Ok(PySimulator { state: Mutex::new(st), task_names, metadata: meta.unbind() })
    }

    /// One closed-loop step; False once the run is over.
    fn step(&self, py: Python<'_>) -> PyResult<bool> {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let s: &mut SimState = &mut st;
        native(py, || s.step())
    }

    /// Up to `n_steps` steps (all remaining if None), GIL released. Returns the steps taken.
    #[pyo3(signature = (n_steps = None))]
    fn run(&self, py: Python<'_>, n_steps: Option<&Bound<'_, PyAny>>) -> PyResult<usize> {
        let n = count_arg(n_steps, "n_steps", 0)?.unwrap_or(usize::MAX);
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let s: &mut SimState = &mut st;
        native(py, || s.run(n))
    }

    /// Back to the initial state, laws reset; the recording is overwritten from row 0.
    fn reset(&self) {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).reset();
    }

    #[getter]
    fn k(&self) -> usize {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).data.k
    }
    #[getter]
    fn n_steps(&self) -> usize {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).model.n_steps
    }
    #[getter]
    fn t(&self) -> f64 {
        let st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        st.data.k as f64 * st.model.dt
    }
    #[getter]
    fn xi<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        numpy::PyArray1::from_slice(py, &self.state.lock().unwrap_or_else(|e| e.into_inner()).data.xi)
    }
    #[getter]
    fn zeta<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        numpy::PyArray1::from_slice(py, &self.state.lock().unwrap_or_else(|e| e.into_inner()).data.zeta)
    }
    #[getter]
    fn status(&self) -> String {
        self.state
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .data
            .status
            .clone()
            .unwrap_or_else(|| "ok".into())
    }

    /// The recording so far as a `uvms_osc.simulation.SimulationResult`.
    fn result(&self, py: Python<'_>) -> PyResult<PyObject> {
        let st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let rec_cls = py_modules::task_record(py)?;
        let (m, d) = (&st.model, &st.data);
        let (k, nq, nv) = (d.rows, m.plant.nq, m.plant.nv);
        let r = &d.rec;
        let (D, V) = (m.ctrl.total_dim(), m.value_row[m.ctrl.tasks.len()]);
        let tasks = PyList::empty(py);
        for i in 0..m.ctrl.tasks.len() {
            let (rows, vals) = (d.cd.rows(i), m.value_row[i]..m.value_row[i + 1]);
            let kw = PyDict::new(py);
            kw.set_item("name", &self.task_names[i])?;
            kw.set_item("dim", rows.len())?;
            kw.set_item("reference", columns(py, &r.reference, k, V, vals.clone()))?;
            kw.set_item("value", columns(py, &r.value, k, V, vals))?;
            kw.set_item("error", columns(py, &r.error, k, D, rows.clone()))?;
            kw.set_item("error_rate", columns(py, &r.error_rate, k, D, rows.clone()))?;
            kw.set_item("acceleration", columns(py, &r.acceleration, k, D, rows.clone()))?;
            let nt = m.ctrl.tasks.len();
            kw.set_item("rank", Array1::from_shape_fn(k, |t| r.rank[t * nt + i]).into_pyarray(py))?;
            if m.laws[i].is_stateful() {
                kw.set_item("sigma", columns(py, &r.sigma, k, D, rows.clone()))?;
                kw.set_item("v", columns(py, &r.v, k, D, rows))?;
            }
            tasks.append(rec_cls.call((), Some(&kw))?)?;
        }
        let kw = PyDict::new(py);
        kw.set_item("t", Array1::from_vec(r.t[..k].to_vec()).into_pyarray(py))?;
        kw.set_item("xi", rows2(py, &r.xi, k, nq))?;
        kw.set_item("zeta", rows2(py, &r.zeta, k, nv))?;
        kw.set_item("tau", rows2(py, &r.tau, k, nv))?;
        kw.set_item("tasks", tasks)?;
        kw.set_item("xi_final", numpy::PyArray1::from_slice(py, &d.xi))?;
        kw.set_item("zeta_final", numpy::PyArray1::from_slice(py, &d.zeta))?;
        kw.set_item("metadata", self.metadata.bind(py).call_method0("copy")?)?;
        kw.set_item("status", d.status.clone().unwrap_or_else(|| "ok".into()))?;
        if m.actuation.is_some() {
            let na = m.plant.n_actuators();
            kw.set_item("u_command", rows2(py, &r.u_command, k, na))?;
            kw.set_item("u_actual", rows2(py, &r.u_actual, k, na))?;
            kw.set_item("allocation_residual", rows2(py, &r.residual, k, nv))?;
            kw.set_item("tau_applied", rows2(py, &r.tau_applied, k, nv))?;
            kw.set_item("allocation_miss", rows2(py, &r.allocation_miss, k, m.ctrl.tasks.len()))?;
        }
        Ok(py_modules::simulation_result(py)?.call((), Some(&kw))?.unbind())
    }
}

/// `faults`: None or a sequence of objects with `thruster`, `t`, `kind` and `value`
/// (`uvms_osc.ThrusterFault`).
pub(crate) fn fault_list(faults: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<ThrusterFault>> {
    let mut out = Vec::new();
    let Some(fs) = faults.filter(|f| !f.is_none()) else { return Ok(out) };
    for (i, f) in fs.try_iter()?.enumerate() {
        let f = f?;
        let get = |name: &str| {
            f.getattr(name).map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "faults[{i}]: expected a uvms_osc.ThrusterFault (no attribute {name:?})"
                ))
            })
        };
        let kind: String = get("kind")?.extract()?;
        let kind = match kind.as_str() {
            "dead" => FaultKind::Dead,
            "stuck" => FaultKind::Stuck,
            "weak" => FaultKind::Weak,
            other => {
                return Err(PyValueError::new_err(format!(
                    "faults[{i}].kind: expected \"dead\", \"stuck\" or \"weak\", got {other:?}"
                )))
            }
        };
        out.push(ThrusterFault {
            thruster: get("thruster")?.extract()?,
            t: get("t")?.extract()?,
            kind,
            value: get("value")?.extract()?,
        });
    }
    Ok(out)
}

/// Runs every simulator to the end of its horizon on `threads` rayon threads (all cores if
/// None; else a positive integer), with the GIL released, and returns stacked arrays. Each
/// loop is independent, so the output is bitwise the same for any thread count.
#[pyfunction]
#[pyo3(signature = (simulators, threads = None))]
pub fn run_batch(
    py: Python<'_>,
    simulators: Vec<Bound<'_, PySimulator>>,
    threads: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyObject> {
    let threads = count_arg(threads, "threads", 1)?;
    if simulators.is_empty() {
        return Err(PyValueError::new_err("simulators: expected at least one Simulator"));
    }
    for (i, s) in simulators.iter().enumerate() {
        for o in &simulators[..i] {
            if o.is(s) {
                return Err(PyValueError::new_err(format!(
                    "simulators[{i}]: the same Simulator appears twice"
                )));
            }
        }
    }
    let mut guards: Vec<_> =
        simulators.iter().map(|s| s.get().state.lock().unwrap_or_else(|e| e.into_inner())).collect();
    let (nq, nv, K) = (guards[0].model.plant.nq, guards[0].model.plant.nv, guards[0].model.n_rows);
    let m0 = &guards[0].model;
    let (dt0, every0, steps0) = (m0.dt, m0.control_every, m0.record_steps);
    for (i, g) in guards.iter().enumerate() {
        let g = &g.model;
        if g.plant.nq != nq || g.n_rows != K {
            return Err(PyValueError::new_err(format!(
                "simulators[{i}]: every simulator must have the same model size and number of steps"
            )));
        }
        if g.dt != dt0 || g.control_every != every0 || g.record_steps != steps0 {
            return Err(PyValueError::new_err(format!(
                "simulators[{i}]: every simulator must have the same dt, control_dt and record"
            )));
        }
    }
    let mut refs: Vec<&mut SimState> = guards.iter_mut().map(|g| &mut **g).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0).min(simulators.len()))
        .build()
        .map_err(|e| PyValueError::new_err(format!("threads: {e}")))?;
    native(py, || {
        pool.install(|| {
            refs.par_iter_mut().for_each(|s| {
                s.reset();
                s.run(usize::MAX);
            })
        })
    })?;
    let B = refs.len();
    let mut xi = Array3::<f64>::zeros((B, K, nq));
    let mut zeta = Array3::<f64>::zeros((B, K, nv));
    let mut tau = Array3::<f64>::zeros((B, K, nv));
    let r = refs[0].model.ctrl.tasks.len();
    let mut errors: Vec<Array3<f64>> =
        (0..r).map(|i| Array3::zeros((B, K, refs[0].model.ctrl.dims[i]))).collect();
    let mut ranks: Vec<Array2<i64>> = (0..r).map(|_| Array2::zeros((B, K))).collect();
    let mut steps = Vec::with_capacity(B);
    let mut rows = Vec::with_capacity(B);
    let mut status = Vec::with_capacity(B);
    for (b, s) in refs.iter().enumerate() {
        let (m, d) = (&s.model, &s.data);
        let (k, nt, D) = (d.rows, m.ctrl.tasks.len(), m.ctrl.total_dim());
        steps.push(d.k);
        rows.push(k);
        status.push(d.status.clone().unwrap_or_else(|| "ok".into()));
        for t in 0..k {
            for c in 0..nq {
                xi[(b, t, c)] = d.rec.xi[t * nq + c];
            }
            for c in 0..nv {
                zeta[(b, t, c)] = d.rec.zeta[t * nv + c];
                tau[(b, t, c)] = d.rec.tau[t * nv + c];
            }
            for i in 0..r.min(nt) {
                let rows_i = d.cd.rows(i);
                for c in 0..rows_i.len().min(errors[i].shape()[2]) {
                    errors[i][(b, t, c)] = d.rec.error[t * D + rows_i.start + c];
                }
                ranks[i][(b, t)] = d.rec.rank[t * nt + i];
            }
        }
    }
    let m0 = &refs[0].model;
    let (dt, every) = (m0.dt, if m0.record_steps { 1 } else { m0.control_every });
    drop(refs);
    drop(guards);
    let out = PyDict::new(py);
    out.set_item("t", Array1::from_shape_fn(K, |k| (k * every) as f64 * dt).into_pyarray(py))?;
    out.set_item("xi", xi.into_pyarray(py))?;
    out.set_item("zeta", zeta.into_pyarray(py))?;
    out.set_item("tau", tau.into_pyarray(py))?;
    out.set_item("errors", PyList::new(py, errors.into_iter().map(|e| e.into_pyarray(py)))?)?;
    out.set_item("ranks", PyList::new(py, ranks.into_iter().map(|e| e.into_pyarray(py)))?)?;
    out.set_item("steps", steps)?;
    out.set_item("rows", rows)?;
    out.set_item("status", status)?;
    Ok(out.into_any().unbind())
}
