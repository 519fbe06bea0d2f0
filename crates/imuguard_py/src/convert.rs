//! Conversions and argument checks between numpy and the core.
//!
//! Arrays come in as float64 (validated and made contiguous by the Python wrappers in
//! `imuguard`) and are read here, checked for shape, into fixed-size f32 or f64 rows; results
//! go back out as float64 arrays. The config objects Python passes are read by attribute in
//! [`config`]. Columns of a [`layout`](crate::layout) row are read through its named fields.

pub mod config;

use numpy::ndarray::{Array1, Array2, ArrayView1, ArrayView2};
use numpy::{AsSliceError, Element, IntoPyArray};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors;
use crate::layout::{cols, feedback};

/// Columns of a 3-vector row (a position, thrust, wind, attitude or rates array).
pub const XYZ: usize = 3;
/// Columns of a motor-command row (PX4 order; entries past the rotor count are ignored).
pub const MOTORS: usize = svsf_core::MAX_ROTORS;

/// `a` must be `(rows, width)` (`rows` None: any number of rows).
pub fn check_rows(
    name: &str,
    a: &ArrayView2<f64>,
    width: usize,
    rows: Option<usize>,
) -> PyResult<()> {
    let s = a.shape();
    if s[1] != width || rows.is_some_and(|r| r != s[0]) {
        let want = match rows {
            Some(r) => format!("({r}, {width})"),
            None => format!("(N, {width})"),
        };
        return Err(errors::shape(name, &want, s));
    }
    Ok(())
}

/// `a` must be motor rows `(rows, k)`, `1 <= k <= MOTORS` (PX4 order; the missing columns
/// read as 0: a quadrotor's four commands need not be padded to eight).
pub fn check_motor_rows(name: &str, a: &ArrayView2<f64>, rows: Option<usize>) -> PyResult<()> {
    let s = a.shape();
    if !(1..=MOTORS).contains(&s[1]) || rows.is_some_and(|r| r != s[0]) {
        let want = match rows {
            Some(r) => format!("({r}, 1 to {MOTORS})"),
            None => format!("(N, 1 to {MOTORS})"),
        };
        return Err(errors::shape(name, &want, s));
    }
    Ok(())
}

/// Motor row `i` (callers checked it with [`check_motor_rows`]), zeros past its columns.
pub fn motor_row(a: &ArrayView2<f64>, i: usize) -> [f64; MOTORS] {
    let k = a.shape()[1].min(MOTORS);
    core::array::from_fn(|j| if j < k { a[[i, j]] } else { 0.0 })
}

/// [`motor_row`] as f32, for the core.
pub fn motor_row_f32(a: &ArrayView2<f64>, i: usize) -> [f32; MOTORS] {
    motor_row(a, i).map(|v| v as f32)
}

/// `a` must be `(n,)`.
pub fn check_len<T>(name: &str, a: &ArrayView1<T>, n: usize) -> PyResult<()> {
    if a.len() != n {
        return Err(errors::shape(name, &format!("({n},)"), a.shape()));
    }
    Ok(())
}

/// `v` must be finite and positive.
pub fn check_positive(name: &str, v: f64) -> PyResult<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(errors::not_positive(name, v));
    }
    Ok(())
}

/// Every row as an array of its `K` columns (callers checked the shape).
pub fn rows<const K: usize>(a: &ArrayView2<f64>) -> Vec<[f64; K]> {
    (0..a.shape()[0]).map(|i| row(a, i)).collect()
}

/// Row `i` of a `(N, K)` array (callers checked the shape).
pub fn row<const K: usize>(a: &ArrayView2<f64>, i: usize) -> [f64; K] {
    core::array::from_fn(|k| a[[i, k]])
}

/// Columns `at..at + K` of row `i`: a field of a [`layout`](crate::layout) row.
pub fn field<const K: usize>(a: &ArrayView2<f64>, i: usize, at: usize) -> [f64; K] {
    core::array::from_fn(|k| a[[i, at + k]])
}

/// [`field`] as f32, for the core.
pub fn field_f32<const K: usize>(a: &ArrayView2<f64>, i: usize, at: usize) -> [f32; K] {
    field(a, i, at).map(|v| v as f32)
}

/// Row `i` of a `(N, K)` array as f32 (callers checked the shape).
pub fn row_f32<const K: usize>(a: &ArrayView2<f64>, i: usize) -> [f32; K] {
    row(a, i).map(|v| v as f32)
}

/// A 0/1 column of row `i` as a flag (any non-zero is set).
pub fn flag(a: &ArrayView2<f64>, i: usize, col: usize) -> bool {
    a[[i, col]] != 0.0
}

/// The data of an output array: C-contiguous, holding `len` elements (`want` names the shape).
fn out_slice<'a, T>(
    name: &str,
    data: Result<&'a mut [T], AsSliceError>,
    len: usize,
    want: &str,
) -> PyResult<&'a mut [T]> {
    let d = data.map_err(|_| errors::not_contiguous(name))?;
    if d.len() != len {
        return Err(errors::out_shape(name, want));
    }
    Ok(d)
}

/// The data of an output array of shape `(n, width)`, checked.
pub fn out_rows<'a, T>(
    name: &str,
    data: Result<&'a mut [T], AsSliceError>,
    n: usize,
    width: usize,
) -> PyResult<&'a mut [T]> {
    out_slice(name, data, n * width, &format!("({n}, {width})"))
}

/// The data of an output array of shape `(n,)`, checked.
pub fn out_len<'a, T>(
    name: &str,
    data: Result<&'a mut [T], AsSliceError>,
    n: usize,
) -> PyResult<&'a mut [T]> {
    out_slice(name, data, n, &format!("({n},)"))
}

/// Seconds (float64, any origin) to the core's wrapping u32 microseconds.
pub fn to_us(t: f64) -> u32 {
    let us = (t * 1.0e6).round();
    if us.is_finite() {
        (us.rem_euclid(4_294_967_296.0)) as u32
    } else {
        0
    }
}

/// The time (s, the origin of `t`) of a core timestamp `then_us`, given that `t` is `now_us`
/// (`then_us` lies at most one wrap before `now_us`).
pub fn time_of(t: f64, now_us: u32, then_us: u32) -> f64 {
    t - now_us.wrapping_sub(then_us) as f64 * 1.0e-6
}

/// f32 values as float64.
pub fn f64s(s: &[f32]) -> Vec<f64> {
    s.iter().map(|v| *v as f64).collect()
}

/// `dst` set to the f32 values `src` (as float64), element by element.
pub fn put(dst: &mut [f64], src: &[f32]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s as f64;
    }
}

/// Row `k` of a flat `(N, src.len())` buffer set to `src` (as float64).
pub fn put_row(dst: &mut [f64], k: usize, src: &[f32]) {
    let w = src.len();
    put(&mut dst[k * w..(k + 1) * w], src);
}

/// A flat buffer of rows of `width` columns as an array.
pub fn to_array2(v: Vec<f64>, width: usize) -> Array2<f64> {
    let rows = v.len() / width;
    Array2::from_shape_vec((rows, width), v).unwrap_or_else(|_| Array2::zeros((0, width)))
}

/// `d[key]` = `v` as a 1-D array.
pub fn set_array1<T: Element>(d: &Bound<'_, PyDict>, key: &str, v: Vec<T>) -> PyResult<()> {
    d.set_item(key, Array1::from(v).into_pyarray(d.py()))
}

/// `d[key]` = the flat buffer `v` as a 2-D array of `width` columns.
pub fn set_array2(d: &Bound<'_, PyDict>, key: &str, v: Vec<f64>, width: usize) -> PyResult<()> {
    d.set_item(key, to_array2(v, width).into_pyarray(d.py()))
}

/// A [`feedback`] row: `use`, the attitude and the rates.
pub fn write_feedback(row: &mut [f64], used: bool, f: &imuguard_core::Feedback) {
    row[feedback::USE] = used as u8 as f64;
    put(&mut row[cols(feedback::ATTITUDE, XYZ)], &f.attitude);
    put(&mut row[cols(feedback::RATES, XYZ)], &f.rates);
}
