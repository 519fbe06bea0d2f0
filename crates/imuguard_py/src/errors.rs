//! The one place where errors become Python exceptions.
//!
//! Every error the binding raises is a `ValueError`: the core's own errors (their `Display`
//! text) and the binding's argument checks (a shape, a choice, a positive number). Nothing
//! else in the crate builds an exception.

use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

/// Any message as a `ValueError`.
pub fn value(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// An error of the estimator or the guard (`svsf_core::Error`).
pub fn core(e: svsf_core::Error) -> PyErr {
    value(e.to_string())
}

/// An error of the attitude recovery (`attitude_recover::RecoverError`).
pub fn recover(e: attitude_recover::RecoverError) -> PyErr {
    value(e.to_string())
}

/// An invalid truth vehicle or closed loop of the simulator (`quadsim::InvalidVehicle`).
pub fn truth(e: quadsim::InvalidVehicle) -> PyErr {
    value(e.to_string())
}

/// An input array of the wrong shape.
pub fn shape(name: &str, want: &str, got: &[usize]) -> PyErr {
    value(format!("{name} must have shape {want}, got {got:?}"))
}

/// An output array of the wrong size (`want` names the shape).
pub fn out_shape(name: &str, want: &str) -> PyErr {
    value(format!("{name} must have shape {want}"))
}

/// An output array that is not C-contiguous.
pub fn not_contiguous(name: &str) -> PyErr {
    value(format!("{name} must be C-contiguous"))
}

/// A number that must be finite and positive.
pub fn not_positive(name: &str, got: f64) -> PyErr {
    value(format!("{name} must be a positive number, got {got}"))
}

/// A string that must be one of `choices`: "`name` must be 'a', 'b' or 'c', got 'd'".
pub fn not_one_of(name: &str, choices: &[&str], got: &str) -> PyErr {
    let quoted: Vec<String> = choices.iter().map(|c| format!("'{c}'")).collect();
    let listed = match quoted.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    };
    value(format!("{name} must be {listed}, got {got:?}"))
}
