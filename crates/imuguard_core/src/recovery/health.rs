//! Whether the recovery can be flown on, and why not: the outcome of each attempt to align a
//! position fit with the attitude history, while the recovery is idle (the cross-check's, so
//! the answer is known before the IMU is lost) and while it feeds back (its corrections).
//!
//! A fit is *aligned* when it is valid (enough fixes within its span, specific force above
//! the least trusted) and the history reaches back to the time it refers to (the fix's
//! measurement time less the fit's lag). The recovery is *ready* when the last alignment is
//! at most [`MAX_CORRECTION_AGE_US`] old, and *usable* when, feeding back, it has been
//! corrected at least once since it started and is ready.

use fmath::time::since_us;

/// How old the last aligned fit may be for the recovery to be ready, us: the position
/// channel's staleness timeout (half a second without a good fix).
pub const MAX_CORRECTION_AGE_US: u32 = 500_000;

/// Why the recovery is not usable while it feeds back, or not ready while it is idle
/// ([`Health::reason`]; 0 when it is).
pub mod why {
    /// Ready (idle), usable (feeding back).
    pub const READY: u8 = 0;
    /// No fit has been aligned within [`super::MAX_CORRECTION_AGE_US`], and no attempt failed
    /// since the last aligned one: the position fixes stopped (or none came yet).
    pub const NO_FIX: u8 = 1;
    /// The last fit was not valid: too few fixes within its span, a gap, or the specific force
    /// below the least trusted (near free fall).
    pub const FIT_INVALID: u8 = 2;
    /// The last fit refers to a time older than the attitude history reaches: the position's
    /// delay plus the fit's lag exceed the history's span (raise its spacing,
    /// `RecoveryConfig::history_spacing_us`).
    pub const FIT_TOO_OLD: u8 = 3;
    /// Feeding back and ready, but not corrected since it started: the first fix measured
    /// after the isolation (its time less the fit's lag after it) has not come yet. The
    /// feedback is the trusted attitude of the isolation, propagated on the model.
    pub const STARTING: u8 = 4;
}

/// The recovery's health, every tick.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Health {
    /// The recovery feeds back, has been corrected since it started, and is ready: the
    /// feedback may be flown on.
    pub usable: bool,
    /// A fit was aligned within the last [`MAX_CORRECTION_AGE_US`] (idle: a recovery started
    /// now would be corrected).
    pub ready: bool,
    /// Why not usable while feeding back, why not ready while idle (`why::*`; 0: usable,
    /// ready).
    pub reason: u8,
    /// Fits that could not be aligned since the recovery started (idle: since the guard
    /// started), saturating.
    pub skipped: u16,
    /// Time since the last aligned fit, us (`u32::MAX`: none yet).
    pub correction_age_us: u32,
}

/// What the recovery keeps of its attempts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Attempts {
    /// Time of the last aligned fit, us (valid when `aligned`).
    last_us: u32,
    aligned: bool,
    /// The last attempt's outcome (`why::READY` when it aligned).
    last: u8,
    skipped: u16,
}

impl Attempts {
    pub(super) const NONE: Attempts = Attempts {
        last_us: 0,
        aligned: false,
        last: why::READY,
        skipped: 0,
    };

    /// One attempt at `t_us`: aligned, or failed for `reason`.
    #[inline]
    pub(super) fn note(&mut self, t_us: u32, reason: u8) {
        self.last = reason;
        if reason == why::READY {
            self.last_us = t_us;
            self.aligned = true;
        } else {
            self.skipped = self.skipped.saturating_add(1);
        }
    }

    /// Count the skipped attempts from now on (the recovery starts).
    pub(super) fn restart_count(&mut self) {
        self.skipped = 0;
    }

    /// The health at `t_us`; `corrected`: the recovery feeds back and has been corrected
    /// since it started (None: it is idle).
    #[inline]
    pub(super) fn health(&self, t_us: u32, corrected: Option<bool>) -> Health {
        let age = if self.aligned {
            since_us(t_us, self.last_us)
        } else {
            u32::MAX
        };
        let ready = age <= MAX_CORRECTION_AGE_US;
        Health {
            usable: ready && corrected == Some(true),
            ready,
            reason: if ready && corrected == Some(false) {
                why::STARTING
            } else if ready {
                why::READY
            } else if self.last != why::READY {
                self.last
            } else {
                why::NO_FIX
            },
            skipped: self.skipped,
            correction_age_us: age,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_health_says_why_the_recovery_cannot_be_flown_on() {
        let mut a = Attempts::NONE;
        let h = a.health(1_000, Some(false));
        assert_eq!(
            (h.usable, h.ready, h.reason, h.correction_age_us),
            (false, false, why::NO_FIX, u32::MAX)
        );
        a.note(10_000, why::FIT_TOO_OLD);
        a.note(30_000, why::FIT_TOO_OLD);
        let h = a.health(40_000, Some(false));
        assert_eq!((h.ready, h.reason, h.skipped), (false, why::FIT_TOO_OLD, 2));
        a.note(50_000, why::READY);
        // Ready, feeding back, not corrected since it started.
        let h = a.health(55_000, Some(false));
        assert_eq!((h.usable, h.ready, h.reason), (false, true, why::STARTING));
        let h = a.health(60_000, Some(true));
        assert_eq!(
            (h.usable, h.ready, h.reason, h.correction_age_us),
            (true, true, why::READY, 10_000)
        );
        // Idle: ready, but not usable (nothing feeds back).
        assert!(!a.health(60_000, None).usable && a.health(60_000, None).ready);
        // A failure after an aligned fit: still ready while that one is recent.
        a.note(70_000, why::FIT_INVALID);
        assert!(a.health(80_000, Some(true)).usable);
        // Old: not ready, with the last failure as the reason; with no failure, no fix.
        let h = a.health(50_000 + MAX_CORRECTION_AGE_US + 1, Some(true));
        assert_eq!((h.usable, h.reason), (false, why::FIT_INVALID));
        a.note(600_000, why::READY);
        let h = a.health(600_000 + MAX_CORRECTION_AGE_US + 1, Some(true));
        assert_eq!((h.usable, h.reason), (false, why::NO_FIX));
        // The clock wraps.
        let mut w = Attempts::NONE;
        w.note(u32::MAX - 5, why::READY);
        assert_eq!(w.health(10, Some(true)).correction_age_us, 16);
        a.restart_count();
        assert_eq!(a.health(0, None).skipped, 0);
    }
}
