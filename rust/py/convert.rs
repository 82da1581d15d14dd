//! Argument conversion and checks shared by every binding.
use crate::error::Error;
use crate::spec::Value;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyError, PyOverflowError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// Maps a core error to the Python exception of api.md.
pub fn to_pyerr(e: Error) -> PyErr {
    match e {
        Error::Model { .. } => super::ModelError::new_err(e.to_string()),
        Error::UnknownName { .. } => PyKeyError::new_err(e.to_string()),
        Error::Input(_) => PyValueError::new_err(e.to_string()),
        Error::Numerical(_) => PyValueError::new_err(e.to_string()),
    }
}

/// Runs native work with the GIL released, turning any panic into a RuntimeError so that no
/// Rust panic reaches the user.
pub fn native<T: Send, F: FnOnce() -> T + Send>(py: Python<'_>, f: F) -> PyResult<T> {
    py.allow_threads(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))).map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "unknown".into());
        PyRuntimeError::new_err(format!("internal error in the uvms_osc core (please report): {msg}"))
    })
}

/// A float64 1-D array argument of length `n`, finite. Accepts anything `numpy.asarray`
/// accepts; the fast path borrows a contiguous float64 array without copying.
pub fn vec_arg<'py>(obj: &Bound<'py, PyAny>, name: &str, n: usize) -> PyResult<PyReadonlyArray1<'py, f64>> {
    let arr: PyReadonlyArray1<'py, f64> = match obj.extract::<PyReadonlyArray1<'py, f64>>() {
        Ok(a) if a.is_c_contiguous() => a,
        _ => {
            reject_complex(obj, name, &format!("({n},)"))?;
            let a = super::py_modules::numpy_ascontiguousarray(obj.py())?.call1((obj, "float64")).map_err(
                |e| {
                    PyValueError::new_err(format!(
                        "{name}: cannot convert to a float64 array of shape ({n},): {e}"
                    ))
                },
            )?;
            let shape: Vec<usize> = a.getattr("shape")?.extract()?;
            if shape.len() != 1 {
                return Err(PyValueError::new_err(format!(
                    "{name}: expected shape ({n},), got {}",
                    shape_str(&shape)
                )));
            }
            a.extract()?
        }
    };
    if arr.len() != n {
        return Err(PyValueError::new_err(format!("{name}: expected shape ({n},), got ({},)", arr.len())));
    }
    let s = arr.as_slice()?;
    if let Some(k) = s.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("{name}: entry {k} is not finite ({})", s[k])));
    }
    Ok(arr)
}

/// A complex array (or NumPy scalar) would be cast to float64 with only a warning, its
/// imaginary part dropped: refuse it by name.
pub fn reject_complex(obj: &Bound<'_, PyAny>, name: &str, want: &str) -> PyResult<()> {
    if let Ok(dtype) = obj.getattr("dtype") {
        if dtype.getattr("kind").and_then(|k| k.extract::<String>()).is_ok_and(|k| k == "c") {
            return Err(PyValueError::new_err(format!(
                "{name}: expected real numbers of shape {want}, got a complex array"
            )));
        }
    }
    Ok(())
}

/// `xi` (nq): `vec_arg` plus a quaternion that can be normalised.
pub fn xi_arg<'py>(obj: &Bound<'py, PyAny>, nq: usize) -> PyResult<PyReadonlyArray1<'py, f64>> {
    xi_named(obj, "xi", nq)
}

/// As [`xi_arg`], for an argument with another name (e.g. `xi0`).
pub fn xi_named<'py>(obj: &Bound<'py, PyAny>, name: &str, nq: usize) -> PyResult<PyReadonlyArray1<'py, f64>> {
    let arr = vec_arg(obj, name, nq)?;
    let q = &arr.as_slice()?[3..7];
    let n2: f64 = q.iter().map(|x| x * x).sum();
    if !(n2 > 1e-24) {
        return Err(PyValueError::new_err(format!(
            "{name}: the quaternion {name}[3:7] is zero (it is normalised on use, so any nonzero one is accepted)"
        )));
    }
    Ok(arr)
}

/// A float64 2-D array argument of shape `(r, c)`, finite, copied row-major into a Vec.
pub fn mat_arg(
    obj: &Bound<'_, PyAny>,
    name: &str,
    r: Option<usize>,
    c: Option<usize>,
) -> PyResult<(usize, usize, Vec<f64>)> {
    let want = format!(
        "({}, {})",
        r.map(|x| x.to_string()).unwrap_or("m".into()),
        c.map(|x| x.to_string()).unwrap_or("n".into())
    );
    reject_complex(obj, name, &want)?;
    let a = super::py_modules::numpy_ascontiguousarray(obj.py())?.call1((obj, "float64")).map_err(|e| {
        PyValueError::new_err(format!("{name}: cannot convert to a float64 array of shape {want}: {e}"))
    })?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if shape.len() != 2 || r.is_some_and(|x| x != shape[0]) || c.is_some_and(|x| x != shape[1]) {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape {want}, got {}",
            shape_str(&shape)
        )));
    }
    let flat: Vec<f64> = a.call_method0("ravel")?.extract::<PyReadonlyArray1<f64>>()?.as_slice()?.to_vec();
    if let Some(k) = flat.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}: entry [{}, {}] is not finite ({})",
            k / shape[1],
            k % shape[1],
            flat[k]
        )));
    }
    Ok((shape[0], shape[1], flat))
}

/// A count argument (`threads`, `n_steps`): None, or an integer `>= min` (one too large for
/// a machine integer means "as many as possible"). Any other integer is a ValueError, never
/// an OverflowError; a non-integer (a bool, a float, a str) is a TypeError.
pub fn count_arg(obj: Option<&Bound<'_, PyAny>>, name: &str, min: usize) -> PyResult<Option<usize>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let expected = if min == 0 { "a nonnegative integer" } else { "a positive integer" };
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected None or {expected}, got {}",
            obj.get_type()
        )));
    }
    let n: i64 = match obj.extract() {
        Ok(n) => n,
        // Beyond i64: a huge count means "as many as there are", a huge negative one is bad.
        Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => {
            if obj.gt(0)? {
                i64::MAX
            } else {
                i64::MIN
            }
        }
        Err(_) => {
            return Err(PyTypeError::new_err(format!(
                "{name}: expected None or {expected}, got {}",
                obj.get_type()
            )))
        }
    };
    if n < min as i64 {
        return Err(PyValueError::new_err(format!("{name}: expected None or {expected}, got {obj}")));
    }
    Ok(Some(usize::try_from(n).unwrap_or(usize::MAX)))
}

pub fn shape_str(shape: &[usize]) -> String {
    match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

pub fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A column-major nalgebra matrix as a row-major NumPy array.
pub fn mat_out<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A Python object (dict, list, numbers, numpy arrays) as a generic [`Value`] tree.
pub fn to_value(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    let here = if path.is_empty() { "model" } else { path };
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return match obj.extract::<i64>() {
            Ok(i) => Ok(Value::Int(i)),
            Err(_) => Err(super::ModelError::new_err(format!("{here}: integer out of range"))),
        };
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Value::Str(obj.extract()?));
    }
    if let Ok(d) = obj.downcast::<PyDict>() {
        let mut items = Vec::with_capacity(d.len());
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                super::ModelError::new_err(format!("{here}: keys must be strings, got {}", k.get_type()))
            })?;
            let sub = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
            items.push((key, to_value(&v, &sub)?));
        }
        return Ok(Value::Map(items));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            items.push(to_value(&v?, &format!("{here}[{i}]"))?);
        }
        return Ok(Value::List(items));
    }
    // numpy arrays and scalars
    if obj.hasattr("tolist")? {
        let t = obj.call_method0("tolist")?;
        return to_value(&t, path);
    }
    Err(super::ModelError::new_err(format!("{here}: unsupported type {}", obj.get_type())))
}

/// A generic [`Value`] tree as plain Python objects.
pub fn from_value(py: Python<'_>, v: &Value) -> PyResult<PyObject> {
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        Value::Int(i) => i.into_pyobject(py)?.into_any().unbind(),
        Value::Float(f) => f.into_pyobject(py)?.into_any().unbind(),
        Value::Str(s) => s.into_pyobject(py)?.into_any().unbind(),
        Value::List(items) => {
            let l = PyList::empty(py);
            for it in items {
                l.append(from_value(py, it)?)?;
            }
            l.into_any().unbind()
        }
        Value::Map(items) => {
            let d = PyDict::new(py);
            for (k, it) in items {
                d.set_item(k, from_value(py, it)?)?;
            }
            d.into_any().unbind()
        }
    })
}
