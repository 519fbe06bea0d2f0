//! The estimator's vehicle model (`svsf_core::Model`, `VehicleParams`): rollouts and checks.

use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use svsf_core::{Model, State, NX};

use crate::convert::config::PyParams;
use crate::convert::{check_len, put_row, to_array2, MOTORS};
use crate::convert::{check_motor_rows, motor_row_f32};
use crate::errors;

/// Roll out the discrete model from `x0` under motor commands `u` (T, 4); rotor states start
/// at the first command. Returns the states after each tick, (T, 12).
#[pyfunction]
pub fn propagate<'py>(
    py: Python<'py>,
    params: PyParams,
    dt: f32,
    x0: PyReadonlyArray1<'py, f64>,
    u: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let model = Model::new(params.to_core()?, dt).map_err(errors::core)?;
    let x0 = x0.as_array();
    check_len("x0", &x0, NX)?;
    let u = u.as_array();
    check_motor_rows("u", &u, None)?;
    let n = u.shape()[0];
    let out = py.detach(|| {
        let mut x = State::from_iterator(x0.iter().map(|v| *v as f32));
        let mut w = if n > 0 {
            motor_row_f32(&u, 0)
        } else {
            [0.0; MOTORS]
        };
        let mut out = vec![0.0f64; n * NX];
        for k in 0..n {
            let uk = motor_row_f32(&u, k);
            model.motor_step(&mut w, &uk);
            x = model.predict(&x, &w).x;
            put_row(&mut out, k, x.as_slice());
        }
        out
    });
    Ok(to_array2(out, NX).into_pyarray(py))
}

/// Validate a parameter set with the core's rules (raises `ValueError` naming the field).
#[pyfunction]
pub fn validate_params(params: PyParams) -> PyResult<()> {
    params.to_core().map(|_| ())
}

/// Hover command of each motor for the parameter set.
#[pyfunction]
pub fn hover_command(params: PyParams) -> PyResult<f32> {
    Ok(params.to_core()?.hover_command())
}
