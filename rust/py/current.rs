//! Sea-current arguments: `current=` of `Model.bias_forces`, `forward_dynamics` and `step`
//! (one instant: a velocity, or a velocity and an acceleration) and of `Simulator` (plain
//! data the native loop evaluates at every step).
use super::convert::vec_arg;
use super::py_modules;
use crate::hydro::current::{Current, Flow};
use crate::spatial::V3;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn v3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<V3> {
    let a = vec_arg(obj, name, 3)?;
    let s = a.as_slice()?;
    Ok(V3::new(s[0], s[1], s[2]))
}

/// `current=None | v_c (3,) | (v_c, a_c) (2, 3)`, inertial frame, m/s and m/s².
pub fn flow_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Flow>> {
    let Some(obj) = obj else { return Ok(None) };
    if obj.is_none() {
        return Ok(None);
    }
    super::convert::reject_complex(obj, "current", "(3,) or (2, 3)")?;
    let a = py_modules::numpy_ascontiguousarray(obj.py())?.call1((obj, "float64")).map_err(|e| {
        PyValueError::new_err(format!("current: expected v_c (3,) or (v_c, a_c) (2, 3), floats: {e}"))
    })?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    match shape.as_slice() {
        [3] => Ok(Some(Flow { v: v3(&a, "current")?, a: V3::zeros() })),
        [2, 3] => Ok(Some(Flow {
            v: v3(&a.get_item(0)?, "current[0] (v_c)")?,
            a: v3(&a.get_item(1)?, "current[1] (a_c)")?,
        })),
        _ => Err(PyValueError::new_err(format!(
            "current: expected v_c of shape (3,) or (v_c, a_c) of shape (2, 3), got shape {shape:?}"
        ))),
    }
}

fn number(d: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
    let v = d.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("current.{key}: missing")))?;
    let x: f64 =
        v.extract().map_err(|_| PyTypeError::new_err(format!("current.{key}: expected a number")))?;
    if !x.is_finite() {
        return Err(PyValueError::new_err(format!("current.{key}: not finite ({x})")));
    }
    Ok(x)
}

fn vector(d: &Bound<'_, PyDict>, key: &str) -> PyResult<V3> {
    let v = d.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("current.{key}: missing")))?;
    v3(&v, &format!("current.{key}"))
}

/// `Simulator(current=...)`: None; a constant velocity (3,); a plain-data dict
/// `{"kind": "constant", "velocity": [3]}` or `{"kind": "sinusoid", "mean": [3],
/// "amplitude": [3], "period": T, "phase": phi}`; or an object whose `native_spec()` returns
/// such a dict (`uvms_osc.currents`).
pub fn current_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Current>> {
    let Some(obj) = obj else { return Ok(None) };
    if obj.is_none() {
        return Ok(None);
    }
    let spec = if obj.hasattr("native_spec")? { obj.call_method0("native_spec")? } else { obj.clone() };
    if let Ok(d) = spec.downcast::<PyDict>() {
        let kind: String = d
            .get_item("kind")?
            .ok_or_else(|| PyValueError::new_err("current.kind: missing ('constant' or 'sinusoid')"))?
            .extract()
            .map_err(|_| PyTypeError::new_err("current.kind: expected a str"))?;
        return match kind.as_str() {
            "constant" => Ok(Some(Current::Constant { velocity: vector(d, "velocity")? })),
            "sinusoid" => {
                let period = number(d, "period")?;
                if !(period > 0.0) {
                    return Err(PyValueError::new_err(format!(
                        "current.period: must be positive, got {period}"
                    )));
                }
                let phase = if d.contains("phase")? { number(d, "phase")? } else { 0.0 };
                Ok(Some(Current::Sinusoid {
                    mean: vector(d, "mean")?,
                    amplitude: vector(d, "amplitude")?,
                    period,
                    phase,
                }))
            }
            other => Err(PyValueError::new_err(format!(
                "current.kind: unknown '{other}' (expected 'constant' or 'sinusoid')"
            ))),
        };
    }
    if spec.is_callable() {
        return Err(PyTypeError::new_err(
            "current: a Python callable has no native form; pass a constant velocity, a dict \
             ({'kind': 'constant'|'sinusoid', ...}) or a uvms_osc.currents object, or run uvms_osc.simulate",
        ));
    }
    Ok(Some(Current::Constant { velocity: v3(&spec, "current")? }))
}

/// The current as the plain-data dict of `current_arg` (None in still water), for the run's
/// metadata.
pub fn current_dict(py: Python<'_>, c: Option<&Current>) -> PyResult<PyObject> {
    let Some(c) = c else { return Ok(py.None()) };
    let d = PyDict::new(py);
    match c {
        Current::Constant { velocity } => {
            d.set_item("kind", "constant")?;
            d.set_item("velocity", velocity.as_slice().to_vec())?;
        }
        Current::Sinusoid { mean, amplitude, period, phase } => {
            d.set_item("kind", "sinusoid")?;
            d.set_item("mean", mean.as_slice().to_vec())?;
            d.set_item("amplitude", amplitude.as_slice().to_vec())?;
            d.set_item("period", *period)?;
            d.set_item("phase", *phase)?;
        }
    }
    Ok(d.into_any().unbind())
}
