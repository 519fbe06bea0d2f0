//! The attitude cross-check ([`GROUP_CROSS`](super::GROUP_CROSS)): the fused roll and pitch
//! at the time a position fit refers to against the attitude recovered from that fit and the
//! compass heading (paper eq. 7-9, the recovery's own computation), squared and smoothed over
//! about five fixes. Independent of the IMU's gyro: an accelerometer attack bends the fused
//! attitude, and the position-derived attitude disagrees with it.

use super::{fresh, Frame};
use crate::recovery::{why, RecoveryCore};

/// Smoothing of the cross-check's squared attitude difference, per position fix (an
/// exponential average over about 5 fixes, 100 ms at 50 Hz).
const CROSS_ALPHA: f32 = 0.2;

/// Where the cross-check of the last position fix stands.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Stage {
    Idle,
    Fit,
    Compare(u32, [f32; 3]),
}

/// The smoothed squared difference, its stage and the last compass heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CrossCheck {
    cross: f32,
    seen: bool,
    stage: Stage,
    heading: Option<f32>,
}

impl CrossCheck {
    pub(super) fn new() -> Self {
        CrossCheck {
            cross: 0.0,
            seen: false,
            stage: Stage::Idle,
            heading: None,
        }
    }

    /// Forget everything.
    pub(super) fn reset(&mut self) {
        *self = CrossCheck::new();
    }

    /// Note the frame's compass heading, if good (`ok`: bits of [`fresh`]).
    #[inline]
    pub(super) fn heading(&mut self, f: &Frame, ok: u8) {
        if ok & fresh::HEADING != 0 {
            self.heading = Some(f.heading);
        }
    }

    /// One tick while the recovery is idle: record the fused attitude in the recovery's
    /// history, advance the comparison of the last fix and feed a new fix to the fit. Returns
    /// the new smoothed squared difference (rad^2) on the tick it changes.
    #[inline]
    pub(super) fn update<const H: usize>(
        &mut self,
        recovery: &mut RecoveryCore<H>,
        f: &Frame,
        ok: u8,
        dt: f32,
    ) -> Option<f32> {
        if ok & fresh::ATTITUDE != 0 {
            recovery.record(f.t_us, [f.attitude[0], f.attitude[1]]);
        }
        let mut changed = None;
        // Spread over the two ticks after the fix (the fix's own tick carries the estimator's
        // position correction and, at 100 Hz, the compass): the fit on the first, the thrust
        // attitude and the comparison on the second.
        match self.stage {
            Stage::Fit => {
                self.stage = match recovery.fit_thrust() {
                    Some((t_ref, thrust)) => Stage::Compare(t_ref, thrust),
                    None => {
                        recovery.note_attempt(f.t_us, why::FIT_INVALID);
                        Stage::Idle
                    }
                };
            }
            Stage::Compare(t_ref, thrust) => {
                self.stage = Stage::Idle;
                changed = self.compare(recovery, dt, f.t_us, t_ref, thrust, f.attitude[2]);
            }
            Stage::Idle => {}
        }
        let velocity = (ok & fresh::VELOCITY != 0).then_some(f.velocity);
        if ok & fresh::POSITION != 0 && recovery.feed_fix(f.position_time_us, f.position, velocity)
        {
            self.stage = Stage::Fit;
        }
        changed
    }

    #[allow(clippy::too_many_arguments)]
    fn compare<const H: usize>(
        &mut self,
        recovery: &mut RecoveryCore<H>,
        dt: f32,
        t_us: u32,
        t_ref: u32,
        thrust: [f32; 3],
        fused_yaw: f32,
    ) -> Option<f32> {
        let yaw = self.heading.unwrap_or(fused_yaw);
        let Some((roll, pitch)) = recovery.thrust_attitude(thrust, yaw) else {
            recovery.note_attempt(t_us, why::FIT_INVALID);
            return None;
        };
        // The fused attitude at t_ref (the recovery's history holds it while it is idle).
        let Some(a) = recovery.attitude_at(t_ref) else {
            recovery.note_attempt(t_us, why::FIT_TOO_OLD);
            return None;
        };
        recovery.note_idle_alignment(t_us, t_ref, dt);
        let (dr, dp) = (roll - a[0], pitch - a[1]);
        let e2 = fmath::min(dr * dr + dp * dp, 1.0e6);
        if !e2.is_finite() {
            return None;
        }
        self.cross = if self.seen {
            self.cross + CROSS_ALPHA * (e2 - self.cross)
        } else {
            e2
        };
        self.seen = true;
        Some(self.cross)
    }
}
