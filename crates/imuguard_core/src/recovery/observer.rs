//! [`RecoveryMode::Observer`](super::RecoveryMode::Observer): ours. The attitude and rates are
//! propagated at the tick rate with the rigid-body model driven by the known motor commands
//! (through the motor lag), and corrected by each recovered attitude against the model's
//! attitude *at the time the fitted acceleration refers to* (transport delay and fit lag
//! compensated). The correction `e` is applied as if at that time and carried forward, which
//! is exact for the angle-rate-bias error dynamics: angle `+ (l1 + l2 s + l3 s^2 / 2) e`, rate
//! `+ (l2 + l3 s) e`, torque bias `+ l3 e`, `s` the time since the reference. The stored
//! history gets the same shift when it is read ([`History::attitude_at`]). Yaw and yaw rate
//! are corrected by the compass.

use super::history::{Correction, History};
use super::{at, Attitude};
use fmath::time::{not_before, since_s};
use svsf_core::{Model, Motors};

/// The observer's own state: the estimated torque-bias angular accelerations (roll, pitch),
/// rad/s^2.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Observer {
    bias: [f32; 2],
}

impl Observer {
    /// Forget the bias.
    pub(super) fn reset(&mut self) {
        self.bias = [0.0; 2];
    }

    /// The torque-bias estimate (roll, pitch), rad/s^2.
    #[inline]
    pub(super) fn bias(&self) -> [f32; 2] {
        self.bias
    }

    /// One tick of `dt` s of the model: the rotors follow the commands `u` through the motor
    /// lag, the attitude and rates of `x` are propagated with them and the bias (a non-finite
    /// prediction leaves `x` as it was).
    #[inline]
    pub(super) fn predict(
        &self,
        model: &Model,
        rotor: &mut Motors,
        u: &Motors,
        x: &mut Attitude,
        dt: f32,
    ) {
        model.motor_step_dt(rotor, u, dt);
        // (The attitude is in the model's order.)
        let mut n = model.predict_attitude_dt(x, rotor, dt);
        n[at::P] += dt * self.bias[0];
        n[at::Q] += dt * self.bias[1];
        if fmath::all_finite(&n) {
            *x = n;
        }
    }

    /// A compass sample `h` (rad): yaw and yaw rate of `x` corrected with `yaw_gains`.
    #[inline]
    pub(super) fn compass(&self, x: &mut Attitude, yaw_gains: [f32; 2], h: f32) {
        let e = fmath::wrap_pi(h - x[at::YAW]);
        x[at::YAW] = fmath::wrap_pi(x[at::YAW] + yaw_gains[0] * e);
        x[at::R] += yaw_gains[1] * e;
    }

    /// A recovered `(roll, pitch)` referring to `t_ref`, applied at `t_us` with `gains`:
    /// false (nothing changed) when the history does not reach back to `t_ref`.
    pub(super) fn correct<const H: usize>(
        &mut self,
        x: &mut Attitude,
        history: &mut History<H>,
        gains: [f32; 3],
        t_us: u32,
        t_ref: u32,
        recovered: [f32; 2],
    ) -> bool {
        // The model's attitude at t_ref: the newest stored entry not after it. Older than the
        // history: the correction is skipped (history too short).
        let Some(att) = history.attitude_at(t_ref, gains) else {
            return false;
        };
        let e = [recovered[0] - att[0], recovered[1] - att[1]];
        let [l1, l2, l3] = gains;
        let shift = |s: f32| l1 + l2 * s + 0.5 * l3 * s * s;
        // The stored history predating this correction is read with its shift added
        // (`attitude_at`), so one measurement is not corrected twice.
        history.add_correction(Correction {
            t_ref,
            t_apply: t_us,
            e,
        });
        let s = since_s(t_us, t_ref);
        let s = if not_before(t_us, t_ref) { s } else { 0.0 };
        for (i, ei) in e.iter().enumerate() {
            x[at::ROLL + i] += shift(s) * ei;
            x[at::P + i] += (l2 + l3 * s) * ei;
            self.bias[i] += l3 * ei;
        }
        true
    }
}
