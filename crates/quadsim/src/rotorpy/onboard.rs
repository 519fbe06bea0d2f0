//! The RotorPy engine's flight-software parts, which RotorPy lacks
//! (`imuguard.rotorpy.engine`): the onboard attitude fusion and the motion capture's
//! transport delay. NED/FRD, ZYX Euler (rad), SI.

use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};

use super::V3;

/// Complementary filter time constants of the fusion: tilt towards the accelerometer, yaw
/// towards the heading, s (`FUSION_TAU_TILT`, `FUSION_TAU_YAW`).
pub const TAU_TILT: f64 = 0.5;
pub const TAU_YAW: f64 = 1.0;
/// The gravity the fusion's accelerometer gate is relative to, m/s^2.
const G: f64 = 9.81;

/// An angle into [-pi, pi) (Python's `(a + pi) % (2 pi) - pi`).
pub fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// The onboard attitude estimate (`_Fusion`) from gyro, accelerometer and heading: ZYX Euler
/// angles integrated from the body rates, the tilt pulled towards the accelerometer's gravity
/// direction while its norm is within half and one and a half g, the yaw towards the heading.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fusion {
    /// Roll, pitch, yaw, rad.
    pub e: V3,
}

impl Fusion {
    /// One step of `dt` s on the gyro (rad/s FRD), the accelerometer (m/s^2 FRD) and the
    /// heading (rad, `None` without a fresh one); returns the estimate.
    pub fn step(&mut self, gyro: V3, accel: V3, heading: Option<f64>, dt: f64) -> V3 {
        let (r, p) = (self.e[0], self.e[1]);
        let (cr, sr, cp, tp) = (r.cos(), r.sin(), p.cos().max(1e-3), p.tan());
        let de = [
            gyro[0] + (gyro[1] * sr + gyro[2] * cr) * tp,
            gyro[1] * cr - gyro[2] * sr,
            (gyro[1] * sr + gyro[2] * cr) / cp,
        ];
        for k in 0..3 {
            self.e[k] += dt * de[k];
        }
        let a = accel.map(|v| -v);
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if a.iter().all(|v| v.is_finite()) && 0.5 * G < n && n < 1.5 * G {
            let roll = a[1].atan2(a[2]);
            let pitch = (-a[0]).atan2(a[1].hypot(a[2]));
            let k = dt / TAU_TILT;
            self.e[0] += k * wrap(roll - self.e[0]);
            self.e[1] += k * wrap(pitch - self.e[1]);
        }
        if let Some(h) = heading.filter(|h| h.is_finite()) {
            self.e[2] += (dt / TAU_YAW) * wrap(h - self.e[2]);
        }
        self.e[2] = wrap(self.e[2]);
        self.e
    }
}

/// One motion-capture fix on its way: when it is delivered, when it was measured (s), its
/// position (m NED), velocity (m/s NED) and yaw (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    pub deliver: f64,
    pub time: f64,
    pub position: V3,
    pub velocity: V3,
    pub yaw: f64,
}

/// The motion capture's transport delay: fixes in measurement order, delivered once their
/// time has come (within 1e-9 s). Holds at most delay / fix period + 1 fixes.
#[derive(Clone, Debug, Default)]
pub struct Delay {
    pipe: VecDeque<Fix>,
}

impl Delay {
    /// Send a fix.
    pub fn push(&mut self, f: Fix) {
        self.pipe.push_back(f);
    }

    /// The last fix due by `t` (s), if any fell due (earlier ones are passed over, as the
    /// flight software would overwrite them).
    pub fn due(&mut self, t: f64) -> Option<Fix> {
        let mut last = None;
        while self.pipe.front().is_some_and(|f| f.deliver <= t + 1e-9) {
            last = self.pipe.pop_front();
        }
        last
    }
}
