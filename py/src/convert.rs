//! numpy <-> Rust with exact shape and dtype checks.

use numpy::{PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::{err, Kind};

macro_rules! try_int_array {
    ($obj:expr, $out:expr, $n:expr, $name:expr, $($t:ty),*) => {
        $(
            if let Ok(a) = $obj.extract::<PyReadonlyArrayDyn<'_, $t>>() {
                for (i, v) in a.as_array().iter().enumerate() {
                    let v = *v as i128;
                    if !(0..=255).contains(&v) {
                        return Err(err($obj.py(), Kind::Invalid, format!("{}[{i}] = {v} is not a valid action (0..=3)", $name)));
                    }
                    $out[i] = v as u8;
                }
                return Ok(());
            }
        )*
    };
}

/// A shape as Python prints it: `(3,)`, `(2, 3)`.
fn py_shape(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        s => format!("({})", s.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// Read a `(n,)` integer array (any numpy integer dtype) into `out` (len `n`). A Python list or
/// tuple of ints is accepted too. Wrong shape or a non-integer dtype raise `ShapeError`; values
/// outside `0..=255` raise `InvalidInputError` (the engine checks the action range itself).
pub fn read_actions(obj: &Bound<'_, PyAny>, out: &mut [u8], name: &str) -> PyResult<()> {
    let py = obj.py();
    let n = out.len();
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.shape() != [n] {
            return Err(err(
                py,
                Kind::Shape,
                format!("{name} has shape {}, expected ({n},)", py_shape(arr.shape())),
            ));
        }
        try_int_array!(obj, out, n, name, i64, i32, i16, i8, u64, u32, u16, u8);
        let dtype = arr.dtype();
        return Err(err(
            py,
            Kind::Shape,
            format!("{name} has dtype {dtype}, expected an integer dtype"),
        ));
    }
    match obj.extract::<Vec<i64>>() {
        Ok(v) if v.len() == n => {
            for (i, x) in v.iter().enumerate() {
                if !(0..=255).contains(x) {
                    return Err(err(
                        py,
                        Kind::Invalid,
                        format!("{name}[{i}] = {x} is not a valid action (0..=3)"),
                    ));
                }
                out[i] = *x as u8;
            }
            Ok(())
        }
        Ok(v) => Err(err(
            py,
            Kind::Shape,
            format!("{name} has {} elements, expected {n}", v.len()),
        )),
        Err(_) => Err(err(
            py,
            Kind::Shape,
            format!(
                "{name} must be an integer numpy array of shape ({n},), got {}",
                obj.get_type().name()?
            ),
        )),
    }
}

/// Read an optional `(n,)` bool mask.
pub fn read_mask(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<bool>> {
    let py = obj.py();
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.shape() != [n] {
            return Err(err(
                py,
                Kind::Shape,
                format!("reset_mask has shape {}, expected ({n},)", py_shape(arr.shape())),
            ));
        }
        if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, bool>>() {
            return Ok(a.as_array().iter().copied().collect());
        }
        return Err(err(
            py,
            Kind::Shape,
            format!("reset_mask has dtype {}, expected bool", arr.dtype()),
        ));
    }
    match obj.extract::<Vec<bool>>() {
        Ok(v) if v.len() == n => Ok(v),
        Ok(v) => Err(err(
            py,
            Kind::Shape,
            format!("reset_mask has {} elements, expected {n}", v.len()),
        )),
        Err(_) => Err(err(
            py,
            Kind::Shape,
            format!("reset_mask must be a bool array of shape ({n},)"),
        )),
    }
}

/// A JSON value as the Python object `json.loads` would return (ints stay ints, floats floats).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use pyo3::types::{PyBool, PyDict, PyList, PyString};
    use serde_json::Value as V;
    Ok(match v {
        V::Null => py.None().into_bound(py),
        V::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        V::Number(n) => match n.as_i64() {
            Some(i) => i.into_pyobject(py)?.into_any(),
            None => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        V::String(s) => PyString::new(py, s).into_any(),
        V::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        V::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A serializable value as a Python object (through [`json_to_py`]).
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let j = serde_json::to_value(v).map_err(|e| err(py, Kind::Invalid, format!("cannot convert to Python: {e}")))?;
    json_to_py(py, &j)
}

/// Read an `(n,)` integer array or sequence into `i64`s (shape and dtype checked, names `name`).
pub fn read_i64s(obj: &Bound<'_, PyAny>, n: usize, name: &str) -> PyResult<Vec<i64>> {
    read_i64_array(obj, &[n], name)
}

/// Read an integer array (any numpy integer dtype, or nested sequences) of exactly `shape` into
/// row-major `i64`s; wrong shapes or dtypes raise `ShapeError` naming `name`.
pub fn read_i64_array(obj: &Bound<'_, PyAny>, shape: &[usize], name: &str) -> PyResult<Vec<i64>> {
    let py = obj.py();
    let want = py_shape(shape);
    let arr: Bound<'_, PyAny> = if obj.cast::<PyUntypedArray>().is_ok() {
        obj.clone()
    } else {
        let np = py.import("numpy")?;
        np.call_method1("asarray", (obj,)).map_err(|_| {
            err(
                py,
                Kind::Shape,
                format!("{name} must be an integer array of shape {want}"),
            )
        })?
    };
    let u = arr.cast::<PyUntypedArray>().map_err(|_| {
        err(
            py,
            Kind::Shape,
            format!("{name} must be an integer array of shape {want}"),
        )
    })?;
    if u.shape() != shape {
        return Err(err(
            py,
            Kind::Shape,
            format!("{name} has shape {}, expected {want}", py_shape(u.shape())),
        ));
    }
    macro_rules! try_dtype {
        ($($t:ty),*) => {
            $(
                if let Ok(a) = arr.extract::<PyReadonlyArrayDyn<'_, $t>>() {
                    return Ok(a.as_array().iter().map(|&v| v as i64).collect());
                }
            )*
        };
    }
    try_dtype!(i64, i32, i16, i8, u32, u16, u8);
    if let Ok(a) = arr.extract::<PyReadonlyArrayDyn<'_, u64>>() {
        return a
            .as_array()
            .iter()
            .map(|&v| i64::try_from(v).map_err(|_| err(py, Kind::Invalid, format!("{name} value {v} is too large"))))
            .collect();
    }
    Err(err(
        py,
        Kind::Shape,
        format!("{name} has dtype {}, expected an integer dtype", u.dtype()),
    ))
}
