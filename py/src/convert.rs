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
