//! [`RecoveryMode::Paper`](super::RecoveryMode::Paper): the paper's plain recovery. Roll and
//! pitch are each recovered attitude as it arrives (50 Hz, delayed), yaw the compass sample;
//! the rates are differences of consecutive values (the paper does not say how the rate
//! feedback is formed; this is our reading).

use super::{at, Attitude};
use fmath::time::since_s;

/// The paper mode's own state: the last recovered `(t_ref, roll, pitch)`, the last heading
/// sample `(t, yaw)` and the differenced rates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Paper {
    rec: Option<(u32, f32, f32)>,
    heading: Option<(u32, f32)>,
    rates: [f32; 3],
}

impl Paper {
    /// Forget the last values.
    pub(super) fn reset(&mut self) {
        *self = Paper::default();
    }

    /// The rate feedback p, q, r (rad/s).
    #[inline]
    pub(super) fn rates(&self) -> [f32; 3] {
        self.rates
    }

    /// A compass sample `h` (rad) at `t_us`: the yaw of `x`, the yaw rate from the last one.
    #[inline]
    pub(super) fn compass(&mut self, x: &mut Attitude, t_us: u32, h: f32) {
        if let Some((t0, h0)) = self.heading {
            let dt = since_s(t_us, t0);
            if dt > 0.0 {
                self.rates[2] = fmath::wrap_pi(h - h0) / dt;
            }
        }
        self.heading = Some((t_us, h));
        x[at::YAW] = h;
    }

    /// A recovered attitude referring to `t_ref`: the roll and pitch of `x`, their rates from
    /// the last one.
    #[inline]
    pub(super) fn correct(&mut self, x: &mut Attitude, t_ref: u32, roll: f32, pitch: f32) {
        if let Some((t0, r0, p0)) = self.rec {
            let dt = since_s(t_ref, t0);
            if dt > 0.0 {
                self.rates[0] = (roll - r0) / dt;
                self.rates[1] = (pitch - p0) / dt;
            }
        }
        self.rec = Some((t_ref, roll, pitch));
        x[at::ROLL] = roll;
        x[at::PITCH] = pitch;
    }
}
