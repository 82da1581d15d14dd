//! `uvms_osc._core.GSTAKernel` and `PDKernel`: the arithmetic of the stacked built-in laws of
//! one `uvms_osc.simulate` run (`uvms_osc.control.laws._GSTAStack`, `_PDStack`), one native
//! call per step each.
//!
//! The numbers stay in Python-owned arrays: the row buffer of `simulate` (the task errors,
//! rates, feedforwards, accelerations, and the GSTA `sigma` and integrator state `v`, each
//! law group one contiguous block of coordinates) and the stack's `v_dot` array. A kernel
//! holds handles to them, the blocks' offsets and the stacked per-coordinate gains, and
//! borrows the arrays on each call, so a call converts no argument array.
//!
//! The arithmetic is the native `Simulator`'s own (`rust/sim/laws.rs`: `pd_acceleration`,
//! `gsta_coordinate`, `integrate_controllable`, which `Law` calls too), so the Python-driven
//! loop and the native loop compute the same numbers. `GSTAKernel.advance` reads each task's
//! controllable basis, weights and rank straight from the controller's `ControlFactors` (the
//! Rust controller's output); with any other controller `simulate` advances in Python.
use super::control::PyControlFactors;
use crate::sim::laws::{gsta_coordinate, integrate_controllable, pd_acceleration, GstaGains};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use std::sync::Mutex;

/// Runs `f`, turning a panic into a RuntimeError (no Rust panic reaches Python); keeps the GIL,
/// as `LoopEvaluator.evaluate` does (a call is well under a microsecond).
fn guarded<T>(what: &str, f: impl FnOnce() -> T) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|_| {
        PyRuntimeError::new_err(format!("internal error in the uvms_osc core (please report): {what}"))
    })
}

/// A writable, contiguous float64 array, checked once at construction.
fn writable(a: &Bound<'_, PyArray1<f64>>, name: &str) -> PyResult<()> {
    if !a.is_c_contiguous() || a.try_readwrite().is_err() {
        return Err(PyTypeError::new_err(format!("{name}: expected a writable, contiguous float64 array")));
    }
    Ok(())
}

/// The blocks `offsets[k] .. offsets[k] + n` fit in a row of `width`.
fn fit(offsets: &[usize], n: usize, width: usize, names: &[&str]) -> PyResult<()> {
    for (&o, name) in offsets.iter().zip(names) {
        if o.checked_add(n).is_none_or(|end| end > width) {
            return Err(PyValueError::new_err(format!(
                "offsets: the {name} block of {n} numbers at {o} does not fit a row of {width}"
            )));
        }
    }
    Ok(())
}

/// One stacked gain, one value per coordinate.
fn gain(g: Vec<f64>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    if g.len() != n {
        return Err(PyValueError::new_err(format!(
            "{name}: has {} entries, the stack has {n} coordinates",
            g.len()
        )));
    }
    Ok(g)
}

#[pyclass(name = "PDKernel", module = "uvms_osc._core", frozen)]
pub struct PyPDKernel {
    row: Py<PyArray1<f64>>,
    /// Row offsets of the `[error, error rate, feedforward, acceleration]` blocks.
    offsets: [usize; 4],
    kp: Vec<f64>,
    kd: Vec<f64>,
}

#[pymethods]
impl PyPDKernel {
    /// `PDKernel(row, offsets, kp, kd)`: `offsets` are the starts in `row` of the stack's
    /// `(error, error_rate, feedforward, acceleration)` blocks, `kp`, `kd` one gain per
    /// coordinate (their length is the stack's size).
    #[new]
    fn new(row: Bound<'_, PyArray1<f64>>, offsets: [usize; 4], kp: Vec<f64>, kd: Vec<f64>) -> PyResult<Self> {
        writable(&row, "row")?;
        let n = kp.len();
        let kd = gain(kd, "kd", n)?;
        fit(&offsets, n, row.len(), &["error", "error_rate", "feedforward", "acceleration"])?;
        Ok(PyPDKernel { row: row.unbind(), offsets, kp, kd })
    }

    /// Eq. (23) for every coordinate: `a = x_ddot_d - kd e_dot - kp e`, into the row.
    fn command(&self, py: Python<'_>) -> PyResult<()> {
        let row = self.row.bind(py);
        let mut row = row.try_readwrite().map_err(|e| PyValueError::new_err(format!("row: {e}")))?;
        let row = row.as_slice_mut()?;
        let [c_e, c_ed, c_ff, c_a] = self.offsets;
        let (kp, kd) = (&self.kp, &self.kd);
        guarded("PDKernel.command", || {
            for k in 0..kp.len() {
                row[c_a + k] = pd_acceleration(kp[k], kd[k], row[c_e + k], row[c_ed + k], row[c_ff + k]);
            }
        })
    }

    fn __repr__(&self) -> String {
        format!("PDKernel({} coordinates)", self.kp.len())
    }
}

#[pyclass(name = "GSTAKernel", module = "uvms_osc._core", frozen)]
pub struct PyGSTAKernel {
    row: Py<PyArray1<f64>>,
    v_dot: Py<PyArray1<f64>>,
    /// Row offsets of the `[error, error rate, feedforward, acceleration, sigma, v]` blocks.
    offsets: [usize; 6],
    A: Vec<f64>,
    B: Vec<f64>,
    L: Vec<f64>,
    Omega: Vec<f64>,
    eps: Vec<f64>,
    /// Per law: its task's index in the controller's output, and its dimension.
    tasks: Vec<usize>,
    dims: Vec<usize>,
    /// `advance`'s `c = diag(w) U_k^T v_dot`, one law at a time, and the held step's weights.
    tmp: Mutex<Vec<f64>>,
    zeros: Vec<f64>,
}

#[pymethods]
impl PyGSTAKernel {
    /// `GSTAKernel(row, offsets, v_dot, A, B, L, Omega, eps, tasks, dims)`: `offsets` are the
    /// starts in `row` of the stack's `(error, error_rate, feedforward, acceleration, sigma,
    /// v)` blocks; `v_dot` the stack's own array; `A`, `B`, `L`, `Omega`, `eps` one value per
    /// coordinate; per law, `tasks` its task index in the controller and `dims` its dimension
    /// (in stack order, summing to the stack's size).
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (row, offsets, v_dot, A, B, L, Omega, eps, tasks, dims))]
    fn new(
        row: Bound<'_, PyArray1<f64>>,
        offsets: [usize; 6],
        v_dot: Bound<'_, PyArray1<f64>>,
        A: Vec<f64>,
        B: Vec<f64>,
        L: Vec<f64>,
        Omega: Vec<f64>,
        eps: Vec<f64>,
        tasks: Vec<usize>,
        dims: Vec<usize>,
    ) -> PyResult<Self> {
        writable(&row, "row")?;
        writable(&v_dot, "v_dot")?;
        let n = dims.iter().sum::<usize>();
        if tasks.len() != dims.len() {
            return Err(PyValueError::new_err(format!(
                "tasks: {} entries for {} laws (dims)",
                tasks.len(),
                dims.len()
            )));
        }
        if v_dot.len() != n {
            return Err(PyValueError::new_err(format!("v_dot: has {} entries, the stack {n}", v_dot.len())));
        }
        let (A, B, L, Omega) =
            (gain(A, "A", n)?, gain(B, "B", n)?, gain(L, "L", n)?, gain(Omega, "Omega", n)?);
        let eps = gain(eps, "eps", n)?;
        if !eps.iter().all(|&e| e > 0.0) {
            return Err(PyValueError::new_err("eps: must be positive"));
        }
        fit(&offsets, n, row.len(), &["error", "error_rate", "feedforward", "acceleration", "sigma", "v"])?;
        let dmax = dims.iter().copied().max().unwrap_or(0);
        Ok(PyGSTAKernel {
            row: row.unbind(),
            v_dot: v_dot.unbind(),
            offsets,
            A,
            B,
            L,
            Omega,
            eps,
            tasks,
            dims,
            tmp: Mutex::new(vec![0.0; dmax]),
            zeros: vec![0.0; dmax],
        })
    }

    /// Eqs. (25), (26), (28) for every coordinate: `sigma`, `a` into the row, `v_dot` into its
    /// array, from the row's error, error rate, feedforward and `v` (`Law::Gsta::command`).
    fn command(&self, py: Python<'_>) -> PyResult<()> {
        let row = self.row.bind(py);
        let mut row = row.try_readwrite().map_err(|e| PyValueError::new_err(format!("row: {e}")))?;
        let row = row.as_slice_mut()?;
        let v_dot = self.v_dot.bind(py);
        let mut v_dot = v_dot.try_readwrite().map_err(|e| PyValueError::new_err(format!("v_dot: {e}")))?;
        let v_dot = v_dot.as_slice_mut()?;
        let [c_e, c_ed, c_ff, c_a, c_s, c_v] = self.offsets;
        let Self { A, B, L, Omega, eps, .. } = self;
        guarded("GSTAKernel.command", || {
            for k in 0..v_dot.len() {
                let g = GstaGains { A: A[k], B: B[k], L: L[k], Omega: Omega[k], eps: eps[k] };
                let (e, e_dot, ff, v) = (row[c_e + k], row[c_ed + k], row[c_ff + k], row[c_v + k]);
                (row[c_s + k], v_dot[k], row[c_a + k]) = gsta_coordinate(g, e, e_dot, ff, v);
            }
        })
    }

    /// `v += dt U_k diag(w) U_k^T v_dot` per law (`Law::advance`), with its task's
    /// controllable basis `U_k` (the first `m_i` columns of `U_i`), weights and rank from
    /// `factors` (the Rust controller's `ControlFactors` of this step); `held` uses zero
    /// weights (the anti-windup hold): one bool for every law, or one per task of the
    /// controller (indexed by task).
    fn advance(
        &self,
        py: Python<'_>,
        dt: f64,
        factors: PyRef<'_, PyControlFactors>,
        held: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let held: Vec<bool> = match held.extract::<bool>() {
            Ok(b) => vec![b; self.tasks.iter().copied().max().map_or(0, |m| m + 1)],
            Err(_) => held.extract()?,
        };
        if let Some(&i) = self.tasks.iter().find(|&&i| i >= held.len()) {
            return Err(PyValueError::new_err(format!("held: no entry for task {i}")));
        }
        let f = &*factors;
        for (j, (&i, &d)) in self.tasks.iter().zip(&self.dims).enumerate() {
            match f.task_basis(i) {
                Some((U, _, _)) if U.nrows() == d => {}
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "factors: no basis of dimension {d} for task {i} (law {j} of the stack)"
                    )))
                }
            }
        }
        let row = self.row.bind(py);
        let mut row = row.try_readwrite().map_err(|e| PyValueError::new_err(format!("row: {e}")))?;
        let row = row.as_slice_mut()?;
        let v_dot = self.v_dot.bind(py);
        let v_dot = v_dot.try_readonly().map_err(|e| PyValueError::new_err(format!("v_dot: {e}")))?;
        let v_dot = v_dot.as_slice()?;
        let c_v = self.offsets[5];
        guarded("GSTAKernel.advance", || {
            let mut tmp = self.tmp.lock().unwrap_or_else(|e| e.into_inner());
            let mut start = 0;
            for (&i, &d) in self.tasks.iter().zip(&self.dims) {
                let (U, weights, rank) = f.task_basis(i).expect("checked above");
                let w = if held[i] { &self.zeros[..rank] } else { &weights[..rank] };
                let (v, vd) = (&mut row[c_v + start..c_v + start + d], &v_dot[start..start + d]);
                integrate_controllable(v, vd, U, w, rank, dt, &mut tmp);
                start += d;
            }
        })
    }

    fn __repr__(&self) -> String {
        format!("GSTAKernel({} laws, {} coordinates)", self.dims.len(), self.A.len())
    }
}
