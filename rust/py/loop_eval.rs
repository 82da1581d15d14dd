//! `uvms_osc._core.LoopEvaluator`: the built-in references and tasks of one
//! `uvms_osc.simulate` run, evaluated in one native call per step.
//!
//! `simulate` builds one per run with the controller's model, every task and its reference,
//! a row buffer (a float64 NumPy array it owns) and, per task, the columns of that row where
//! the task's quantities go. A task is evaluated here when it and its reference both
//! describe themselves through `native_spec()` (the exact-class rule of docs/design.md,
//! parsed by `native.rs` as for the `Simulator`) and fit each other (a frame or position
//! task with a pose reference, the joint task with a joint reference of `n_joints` angles);
//! `native` tells `simulate` which, and it calls every other task and reference through
//! their Python methods, as before.
//!
//! `evaluate(t, xi, zeta)` writes, for those tasks, the reference value, the task value, the
//! error, the error rate and the feedforward `x_ddot_d` into the row, with the same functions
//! in the same order as the native loop (`Reference::evaluate`, `TaskKind::error`, the
//! frame Jacobian for `J zeta - x_dot_d`, `TaskKind::value`), so the two loops agree bit for bit
//! on these numbers. No task law runs here: the laws and their state stay in Python.
use super::convert::{vec_arg, xi_arg};
use super::model::PyModel;
use crate::algorithms::{forward_kinematics, frame_jacobian};
use crate::control::TaskKind;
use crate::data::Data;
use crate::model::Model;
use crate::sim::Reference;
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// One natively evaluated task: its kind, its reference and where its numbers go.
struct Item {
    kind: TaskKind,
    reference: Reference,
    /// Task dimension `d` and width of the reference/value columns (7, 3 or `n_joints`).
    dim: usize,
    value_dim: usize,
    /// Row offsets of `[reference value, value, error, error rate, feedforward]`.
    cols: [usize; 5],
}

/// Per-call scratch: the kinematics of the model at `xi`, the frame Jacobian and the
/// reference's value, rate and acceleration.
struct Scratch {
    data: Data,
    J: DMatrix<f64>,
    value: Vec<f64>,
    rate: Vec<f64>,
    accel: Vec<f64>,
}

/// Runs `f`, turning a panic into a RuntimeError (no Rust panic reaches Python). Unlike
/// `convert::native` it keeps the GIL: a step's evaluation is about a microsecond, less than
/// releasing and retaking the GIL costs, and releasing it would let another Python thread
/// take the interpreter in the middle of a simulation step.
fn guarded<T>(f: impl FnOnce() -> T) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|_| {
        PyRuntimeError::new_err("internal error in the uvms_osc core (please report): LoopEvaluator.evaluate")
    })
}

#[pyclass(name = "LoopEvaluator", module = "uvms_osc._core", frozen)]
pub struct PyLoopEvaluator {
    model: Arc<Model>,
    items: Vec<Item>,
    native: Vec<bool>,
    row: Py<PyArray1<f64>>,
    scratch: Mutex<Scratch>,
}

#[pymethods]
impl PyLoopEvaluator {
    /// `LoopEvaluator(model, tasks, references, row, columns)`: `columns[i]` is
    /// `(reference, value, error, error_rate, feedforward)`, the offsets in `row` (a writable,
    /// contiguous float64 1-D array) of task `i`'s blocks. Tasks or references without a native
    /// spec, or that do not fit, are left to Python (`native[i]` False).
    #[new]
    fn new(
        model: Bound<'_, PyModel>,
        tasks: &Bound<'_, PyAny>,
        references: &Bound<'_, PyAny>,
        row: Bound<'_, PyArray1<f64>>,
        columns: Vec<[usize; 5]>,
    ) -> PyResult<Self> {
        let model = model.get().model.clone();
        let tasks: Vec<Bound<'_, PyAny>> = tasks.try_iter()?.collect::<PyResult<_>>()?;
        let refs: Vec<Bound<'_, PyAny>> = references.try_iter()?.collect::<PyResult<_>>()?;
        if tasks.len() != refs.len() || tasks.len() != columns.len() {
            return Err(PyValueError::new_err(format!(
                "{} tasks, {} references and {} column sets: expected equal numbers",
                tasks.len(),
                refs.len(),
                columns.len()
            )));
        }
        if !row.is_c_contiguous() || row.try_readwrite().is_err() {
            return Err(PyTypeError::new_err("row: expected a writable, contiguous float64 array"));
        }
        let width = row.len();
        let mut items = Vec::new();
        let mut flags = Vec::with_capacity(tasks.len());
        for (i, (t, r)) in tasks.iter().zip(&refs).enumerate() {
            let kind = super::native::task(&model, t, i)?;
            let has_spec = r.hasattr("native_spec")? && !r.call_method0("native_spec")?.is_none();
            if matches!(kind, TaskKind::External(_)) || !has_spec {
                flags.push(false);
                continue;
            }
            let reference = super::native::reference(r, i)?;
            if !kind.accepts(&model, &reference) {
                flags.push(false);
                continue;
            }
            let dim = kind.dim(&model);
            let value_dim = kind.value_dim(&model);
            let cols = columns[i];
            let widths = [value_dim, value_dim, dim, dim, dim];
            if cols.iter().zip(widths).any(|(&c, w)| c.checked_add(w).is_none_or(|end| end > width)) {
                return Err(PyValueError::new_err(format!(
                    "columns[{i}]: {cols:?} with widths {widths:?} do not fit a row of {width}"
                )));
            }
            items.push(Item { kind, reference, dim, value_dim, cols });
            flags.push(true);
        }
        let n = 7usize.max(model.n_joints);
        let scratch = Scratch {
            data: Data::new(&model),
            J: DMatrix::zeros(6, model.nv),
            value: vec![0.0; n],
            rate: vec![0.0; n],
            accel: vec![0.0; n],
        };
        Ok(PyLoopEvaluator { model, items, native: flags, row: row.unbind(), scratch: Mutex::new(scratch) })
    }

    /// Per task, whether `evaluate` fills its columns (else `simulate` calls it in Python).
    #[getter]
    fn native(&self) -> Vec<bool> {
        self.native.clone()
    }

    /// Writes the natively evaluated tasks' reference value, value, error, error rate and
    /// feedforward at time `t` and state `(xi, zeta)` into the row.
    fn evaluate(
        &self,
        py: Python<'_>,
        t: f64,
        xi: &Bound<'_, PyAny>,
        zeta: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let m = &*self.model;
        let (xi, zeta) = (xi_arg(xi, m.nq)?, vec_arg(zeta, "zeta", m.nv)?);
        let (xi, zeta) = (xi.as_slice()?, zeta.as_slice()?);
        let row = self.row.bind(py);
        let mut row = row.try_readwrite().map_err(|e| PyValueError::new_err(format!("row: {e}")))?;
        let row = row.as_slice_mut()?;
        let items = &self.items;
        guarded(|| {
            let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
            let Scratch { data, J, value, rate, accel } = &mut *guard;
            forward_kinematics(m, data, xi);
            for it in items {
                let [c_ref, c_val, c_e, c_ed, c_ff] = it.cols;
                let (d, vd) = (it.dim, it.value_dim);
                it.reference.evaluate(t, value, rate, accel);
                it.kind.error(m, data, xi, value, &mut row[c_e..c_e + d]);
                match it.kind {
                    TaskKind::Frame(f) | TaskKind::Position(f) => {
                        // error rate J zeta - x_dot_d, summed as the native loop does
                        frame_jacobian(m, data, f, J);
                        for r in 0..d {
                            let mut s = 0.0;
                            for c in 0..m.nv {
                                s += J[(r, c)] * zeta[c];
                            }
                            row[c_ed + r] = s - rate[r];
                        }
                    }
                    _ => {
                        for r in 0..d {
                            row[c_ed + r] = zeta[Model::idx_v(r)] - rate[r];
                        }
                    }
                }
                it.kind.value(m, data, xi, &mut row[c_val..c_val + vd]);
                row[c_ref..c_ref + vd].copy_from_slice(&value[..vd]);
                row[c_ff..c_ff + d].copy_from_slice(&accel[..d]);
            }
        })
    }

    /// Copies `values` (`length` floats) into `row[offset:offset + length]`; returns whether
    /// all of them are finite. `simulate` stores the state and `tau` with it, which is also
    /// its check for a run that went non-finite.
    fn store(
        &self,
        py: Python<'_>,
        offset: usize,
        length: usize,
        values: &Bound<'_, PyAny>,
    ) -> PyResult<bool> {
        let values = match values.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
            Ok(a) if a.is_c_contiguous() => a,
            _ => super::py_modules::numpy_ascontiguousarray(py)?
                .call1((values, "float64"))?
                .extract::<numpy::PyReadonlyArray1<'_, f64>>()
                .map_err(|_| PyValueError::new_err("values: expected a 1-D float array"))?,
        };
        let v = values.as_slice()?;
        if v.len() != length {
            return Err(PyValueError::new_err(format!("values: expected {length} numbers, got {}", v.len())));
        }
        let row = self.row.bind(py);
        let mut row = row.try_readwrite().map_err(|e| PyValueError::new_err(format!("row: {e}")))?;
        let row = row.as_slice_mut()?;
        let Some(dst) = offset.checked_add(v.len()).and_then(|end| row.get_mut(offset..end)) else {
            return Err(PyValueError::new_err(format!(
                "values: {} numbers at offset {offset} do not fit a row of {}",
                v.len(),
                row.len()
            )));
        };
        dst.copy_from_slice(v);
        Ok(v.iter().all(|x| x.is_finite()))
    }

    fn __repr__(&self) -> String {
        format!("LoopEvaluator({} of {} tasks native)", self.items.len(), self.native.len())
    }
}
