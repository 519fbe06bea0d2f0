//! RotorPy's `Imu.measurement` (`rotorpy/sensors/imu.py`) and `MotionCapture.measurement`
//! (`rotorpy/sensors/external_mocap.py`, without artifacts: the engine's settings). RotorPy's
//! frames; SI.
//!
//! Their white noise: RotorPy draws `np.random.normal(scale=density)` per axis (the legacy
//! generator: `0 + density * z` of a standard normal `z`) and scales it by the sensor's
//! `rate_scale` (`sqrt(sampling_rate / 2)`). Here `normal()` gives the `z`s, one per call, in
//! RotorPy's order (per measurement below).

use super::{add, cross, matrix_of_quat, mul, mul_t, quat, three, State, V3};
use super::{M3, W};

/// One `Imu`'s settings and its bias state.
#[derive(Clone, Debug, PartialEq)]
pub struct Imu {
    /// `R_BS` (the sensor frame in the body) and `p_BS` (its position, m, body).
    pub r_bs: M3,
    pub p_bs: V3,
    /// `rate_scale`, sqrt(Hz).
    pub rate_scale: f64,
    /// `gravity_vector`, m/s^2 (world).
    pub gravity: V3,
    /// `accel_variance`, `gyro_variance` (the normals' scales, "noise density"), and the
    /// bias random walks.
    pub accel_density: V3,
    pub gyro_density: V3,
    pub accel_walk: V3,
    pub gyro_walk: V3,
    /// The biases now (m/s^2, rad/s), from `initial_bias`.
    pub accel_bias: V3,
    pub gyro_bias: V3,
}

/// A measurement's axes plus `rate_scale * |density| * z` each (`z` from `normal()`).
fn noisy(v: V3, rate_scale: f64, density: V3, normal: &mut impl FnMut() -> f64) -> V3 {
    let mut out = v;
    for k in 0..3 {
        out[k] += rate_scale * (density[k].abs() * normal());
    }
    out
}

impl Imu {
    /// `measurement(state, {vdot, wdot}, with_noise=True)`: `(accel, gyro)` in the sensor
    /// frame (m/s^2, rad/s). Normals drawn: 3 for the accelerometer's bias walk, 3 for the
    /// gyro's, 3 for the accelerometer's noise, 3 for the gyro's.
    pub fn measurement(
        &mut self,
        s: &State,
        vdot: V3,
        wdot: V3,
        normal: &mut impl FnMut() -> f64,
    ) -> (V3, V3) {
        let r_wb = matrix_of_quat(quat(s));
        let w = three(s, W);
        let p = mul(&r_wb, self.p_bs);
        let a = add(add(vdot, cross(wdot, p)), cross(w, cross(w, p)));
        // R_SW = R_BS^T R_WB^T, applied to (a - g).
        let f = [
            a[0] - self.gravity[0],
            a[1] - self.gravity[1],
            a[2] - self.gravity[2],
        ];
        let mut accel = mul_t(&self.r_bs, mul_t(&r_wb, f));
        let mut gyro = w;
        for k in 0..3 {
            self.accel_bias[k] += self.accel_walk[k] * normal() / self.rate_scale;
        }
        for k in 0..3 {
            self.gyro_bias[k] += self.gyro_walk[k] * normal() / self.rate_scale;
        }
        accel = add(accel, self.accel_bias);
        gyro = add(gyro, self.gyro_bias);
        let accel = noisy(accel, self.rate_scale, self.accel_density, normal);
        let gyro = noisy(gyro, self.rate_scale, self.gyro_density, normal);
        (accel, gyro)
    }
}

/// One `MotionCapture`'s settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Mocap {
    /// `rate_scale`, sqrt(Hz).
    pub rate_scale: f64,
    /// `pos_density` (m), `vel_density` (m/s), `att_density` (rad), `rate_density` (rad/s),
    /// per axis, per sqrt(Hz).
    pub pos_density: V3,
    pub vel_density: V3,
    pub att_density: V3,
    pub rate_density: V3,
}

/// One motion-capture measurement: position, velocity, attitude (`[x, y, z, w]`), rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    pub x: V3,
    pub v: V3,
    pub q: [f64; 4],
    pub w: V3,
}

impl Mocap {
    /// `measurement(state, with_noise=True)`. Normals drawn: 3 position, 3 velocity, 3
    /// rates, 3 attitude. The attitude's noise is `q * R(I + hat(dphi))`, scipy's rotation
    /// of the non-orthogonal matrix (its orthogonal polar factor: the rotation by
    /// `atan(|dphi|)` about `dphi`).
    pub fn measurement(&self, s: &State, normal: &mut impl FnMut() -> f64) -> Fix {
        let x = noisy(three(s, 0), self.rate_scale, self.pos_density, normal);
        let v = noisy(three(s, 3), self.rate_scale, self.vel_density, normal);
        let w = noisy(three(s, W), self.rate_scale, self.rate_density, normal);
        let dphi = noisy([0.0; 3], self.rate_scale, self.att_density, normal);
        let q = quat(s);
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        let q = q.map(|c| c / n);
        let th = (dphi[0] * dphi[0] + dphi[1] * dphi[1] + dphi[2] * dphi[2]).sqrt();
        let d = if th > 0.0 {
            let half = 0.5 * th.atan();
            let k = half.sin() / th;
            [dphi[0] * k, dphi[1] * k, dphi[2] * k, half.cos()]
        } else {
            [0.0, 0.0, 0.0, 1.0]
        };
        Fix {
            x,
            v,
            q: product(q, d),
            w,
        }
    }
}

/// The Hamilton product `a b` of `[x, y, z, w]` quaternions (scipy's `a * b`: `b` first).
pub fn product(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let (ax, ay, az, aw) = (a[0], a[1], a[2], a[3]);
    let (bx, by, bz, bw) = (b[0], b[1], b[2], b[3]);
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}
