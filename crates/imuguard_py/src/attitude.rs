//! The attitude recovery of `attitude_recover`, batched over recorded samples: the attitude of
//! a thrust direction, the acceleration fit of position fixes, and the two composed.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use attitude_recover::{
    attitude_from_thrust as core_attitude, AccelFit, AccelFitConfig, AttitudeRecovery,
    AttitudeRecoveryConfig,
};

use crate::batch::par_row_blocks;
use crate::convert::{check_len, check_rows, row_f32, set_array1, set_array2, time_of, to_us, XYZ};
use crate::errors;

/// Capacity of the position window of the attitude recovery exposed to Python.
pub const FIT_CAP: usize = 32;

/// Roll and pitch (rad) per sample, and whether each is valid (zero where not set).
struct Attitudes {
    roll: Vec<f64>,
    pitch: Vec<f64>,
    valid: Vec<bool>,
}

impl Attitudes {
    fn new(n: usize) -> Self {
        Attitudes {
            roll: vec![0.0; n],
            pitch: vec![0.0; n],
            valid: vec![false; n],
        }
    }

    fn set(&mut self, i: usize, roll: f32, pitch: f32, valid: bool) {
        self.roll[i] = roll as f64;
        self.pitch[i] = pitch as f64;
        self.valid[i] = valid;
    }
}

/// Roll and pitch (rad) from the thrust direction (NED, any magnitude) and yaw (rad), batched.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn attitude_from_thrust<'py>(
    py: Python<'py>,
    thrust: PyReadonlyArray2<'py, f64>,
    yaw: PyReadonlyArray1<'py, f64>,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
)> {
    let t = thrust.as_array();
    let y = yaw.as_array();
    check_rows("thrust", &t, XYZ, None)?;
    let n = t.shape()[0];
    check_len("yaw", &y, n)?;
    // (The wrapper hands C-contiguous float64; a strided view is copied once here.)
    let (t, y) = (t.as_standard_layout(), y.as_standard_layout());
    let (ts, ys) = (t.as_slice().unwrap_or(&[]), y.as_slice().unwrap_or(&[]));
    let mut roll = vec![0.0f64; n];
    let mut pitch = vec![0.0f64; n];
    let mut valid = vec![0.0f64; n];
    py.detach(|| {
        let mut outs: [&mut [f64]; 3] = [&mut roll, &mut pitch, &mut valid];
        par_row_blocks(&mut outs, &[1, 1, 1], n, |first, o| {
            let [r, p, v] = o else { return };
            for (k, ((r, p), v)) in r.iter_mut().zip(p.iter_mut()).zip(v.iter_mut()).enumerate() {
                let i = first + k;
                let th = [ts[3 * i] as f32, ts[3 * i + 1] as f32, ts[3 * i + 2] as f32];
                let a = core_attitude(th, ys[i] as f32);
                (*r, *p, *v) = (a.roll as f64, a.pitch as f64, a.valid as u8 as f64);
            }
        })
    });
    let valid: Vec<bool> = valid.iter().map(|&v| v != 0.0).collect();
    Ok((
        roll.into_pyarray(py),
        pitch.into_pyarray(py),
        valid.into_pyarray(py),
    ))
}

/// Acceleration (NED, m/s^2) from timestamped position samples, one estimate per sample.
/// Returns `(accel (N,3), vel (N,3), t_ref (N,), valid (N,), noise_gain (N,))`; `t_ref` is
/// the time (s, same origin as `t`) the estimate refers to.
#[pyfunction]
pub fn accel_from_positions<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    p: PyReadonlyArray2<'py, f64>,
    window: usize,
    max_span_s: f32,
) -> PyResult<Bound<'py, PyDict>> {
    let t = t.as_array();
    let p = p.as_array();
    check_rows("p", &p, XYZ, Some(t.len()))?;
    let n = t.len();
    let mut fit =
        AccelFit::<FIT_CAP>::new(AccelFitConfig { window, max_span_s }).map_err(errors::recover)?;
    let (acc, vel, tref, valid, gain) = py.detach(|| {
        let mut acc = vec![0.0f64; XYZ * n];
        let mut vel = vec![0.0f64; XYZ * n];
        let mut tref = vec![f64::NAN; n];
        let mut valid = vec![false; n];
        let mut gain = vec![0.0f64; n];
        for i in 0..n {
            let us = to_us(t[i]);
            fit.push(us, row_f32(&p, i));
            let e = fit.fit();
            if e.valid {
                for a in 0..XYZ {
                    acc[XYZ * i + a] = e.accel_ned[a] as f64;
                    vel[XYZ * i + a] = e.vel_ned[a] as f64;
                }
                // The reference time lies at most one window before the newest sample.
                tref[i] = time_of(t[i], us, e.t_ref_us);
                gain[i] = e.noise_gain as f64;
                valid[i] = true;
            }
        }
        (acc, vel, tref, valid, gain)
    });
    let d = PyDict::new(py);
    set_array2(&d, "accel", acc, XYZ)?;
    set_array2(&d, "vel", vel, XYZ)?;
    set_array1(&d, "t_ref", tref)?;
    set_array1(&d, "valid", valid)?;
    set_array1(&d, "noise_gain", gain)?;
    Ok(d)
}

/// Roll and pitch from position samples and heading: the full recovery pipeline, batched.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn recover_attitude<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    p: PyReadonlyArray2<'py, f64>,
    yaw: PyReadonlyArray1<'py, f64>,
    window: usize,
    max_span_s: f32,
    gravity: f32,
    min_specific_force: f32,
) -> PyResult<Bound<'py, PyDict>> {
    let t = t.as_array();
    let p = p.as_array();
    let yaw = yaw.as_array();
    let n = t.len();
    check_rows("p", &p, XYZ, Some(n))?;
    check_len("yaw", &yaw, n)?;
    let cfg = AttitudeRecoveryConfig {
        fit: AccelFitConfig { window, max_span_s },
        gravity,
        min_specific_force,
    };
    let mut rec = AttitudeRecovery::<FIT_CAP>::new(cfg).map_err(errors::recover)?;
    let (a, tref) = py.detach(|| {
        let mut a = Attitudes::new(n);
        let mut tref = vec![f64::NAN; n];
        for i in 0..n {
            let us = to_us(t[i]);
            rec.push_position(us, row_f32(&p, i));
            let r = rec.recover(yaw[i] as f32);
            if r.valid {
                a.set(i, r.roll, r.pitch, true);
                tref[i] = time_of(t[i], us, r.t_ref_us);
            }
        }
        (a, tref)
    });
    let d = PyDict::new(py);
    set_array1(&d, "roll", a.roll)?;
    set_array1(&d, "pitch", a.pitch)?;
    set_array1(&d, "valid", a.valid)?;
    set_array1(&d, "t_ref", tref)?;
    Ok(d)
}
