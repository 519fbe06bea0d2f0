//! The wind's turbulence filters a block of ticks at a time (`quadsim::wind`), for
//! `imuguard.sim.wind.Wind.block`: float64 in and out, m/s before Python's scale by sigma.

use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray2};
use pyo3::prelude::*;
use quadsim::wind::{Filter, MAX_STATES};

use crate::convert::out_rows;
use crate::errors;

/// Run one axis's filter `x' = A x + B n`, `y = C x'` over `noise` (k, n): `a` (s, s), `b`
/// (s,), `c` (s,) with s = 1 or 2, `x` the n vehicles' states (n, s), updated in place.
/// Returns `y` (k, n).
#[pyfunction]
pub fn wind_filter_block<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray1<'py, f64>,
    c: PyReadonlyArray1<'py, f64>,
    mut x: PyReadwriteArray2<'py, f64>,
    noise: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (a, b, c) = (a.as_array(), b.as_array(), c.as_array());
    let s = a.shape()[0];
    if !(1..=MAX_STATES).contains(&s) || a.shape()[1] != s {
        return Err(errors::shape("a", "(1, 1) or (2, 2)", a.shape()));
    }
    for (name, v) in [("b", &b), ("c", &c)] {
        if v.len() != s {
            return Err(errors::shape(name, &format!("({s},)"), v.shape()));
        }
    }
    let mut f = Filter {
        states: s,
        a: [[0.0; MAX_STATES]; MAX_STATES],
        b: [0.0; MAX_STATES],
        c: [0.0; MAX_STATES],
    };
    for i in 0..s {
        for j in 0..s {
            f.a[i][j] = a[[i, j]];
        }
        f.b[i] = b[i];
        f.c[i] = c[i];
    }
    let n = x.as_array().shape()[0];
    let noise = noise.as_array();
    if noise.shape()[1] != n {
        return Err(errors::shape("noise", &format!("(K, {n})"), noise.shape()));
    }
    let k = noise.shape()[0];
    let z: Vec<f64> = noise.iter().copied().collect();
    let xs = out_rows("x", x.as_slice_mut(), n, s)?;
    let mut y = vec![0.0f64; k * n];
    py.detach(|| f.run_block(xs, &z, &mut y));
    let y = numpy::ndarray::Array2::from_shape_vec((k, n), y)
        .map_err(|e| errors::value(e.to_string()))?;
    Ok(y.into_pyarray(py))
}
