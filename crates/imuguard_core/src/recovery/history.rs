//! The shared part of both recovery modes' timing: the attitude history (roll and pitch by
//! time, at least [`HISTORY_SPACING_US`] apart) and the corrections it is read with.
//!
//! While the recovery is idle the guard records the fused attitude here (for the
//! cross-check); while it is active the recovery records its own propagated attitude, so the
//! observer can compare a recovered attitude with the model's *at the time the fit refers
//! to*. Corrections made since an entry was stored are added when it is read
//! ([`History::attitude_at`]) instead of rewriting the history on every fix.

use fmath::time::{not_before, since_s, since_us};
use fmath::Ring;

/// The default least spacing of the attitude history's entries, us (2 ms at 1 kHz ticks: 56
/// entries cover 112 ms; [`super::RecoveryConfig::history_spacing_us`]).
pub const HISTORY_SPACING_US: u32 = 1_900;

/// Corrections remembered for reading the history (one per position fix: 8 cover 160 ms at
/// 50 Hz, more than the history's span).
const EVENTS: usize = 8;

/// A correction applied at `t_apply` as if at `t_ref` (us), of size `e` (roll, pitch rad).
/// History entries recorded in `[t_ref, t_apply]` predate it and are read with its shift
/// added (instead of rewriting them all on every fix).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Correction {
    pub(super) t_ref: u32,
    pub(super) t_apply: u32,
    pub(super) e: [f32; 2],
}

/// The attitude history of `H` entries `(t_us, [roll, pitch])` and the last corrections.
#[derive(Clone, Debug)]
pub(super) struct History<const H: usize> {
    attitudes: Ring<(u32, [f32; 2]), H>,
    corrections: Ring<Correction, EVENTS>,
    /// Least spacing of the entries, us.
    spacing_us: u32,
}

impl<const H: usize> History<H> {
    /// An empty history written into `slot` in place (no copy of it on the stack).
    #[allow(unsafe_code)]
    pub(super) fn init_at(slot: &mut core::mem::MaybeUninit<Self>, spacing_us: u32) {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written (the rings in place, through `Ring::init_at`).
        unsafe {
            core::ptr::addr_of_mut!((*p).spacing_us).write(spacing_us);
            Ring::<(u32, [f32; 2]), H>::init_at(
                &mut *core::ptr::addr_of_mut!((*p).attitudes).cast(),
                (0, [0.0; 2]),
            );
            Ring::<Correction, EVENTS>::init_at(
                &mut *core::ptr::addr_of_mut!((*p).corrections).cast(),
                Correction {
                    t_ref: 0,
                    t_apply: 0,
                    e: [0.0; 2],
                },
            );
        }
    }

    /// Least spacing of the entries, us.
    #[inline]
    pub(super) fn spacing_us(&self) -> u32 {
        self.spacing_us
    }

    /// Forget every entry and correction.
    pub(super) fn clear(&mut self) {
        self.attitudes.clear();
        self.corrections.clear();
    }

    /// Store `(t_us, attitude)`, unless the newest entry is less than the spacing older.
    #[inline]
    pub(super) fn record(&mut self, t_us: u32, attitude: [f32; 2]) {
        if let Some(&(t_last, _)) = self.attitudes.newest() {
            if since_us(t_us, t_last) < self.spacing_us {
                return;
            }
        }
        self.attitudes.push((t_us, attitude));
    }

    /// Remember a correction (the oldest is forgotten beyond [`EVENTS`]).
    #[inline]
    pub(super) fn add_correction(&mut self, c: Correction) {
        self.corrections.push(c);
    }

    /// The newest stored attitude not after `t_us`, with the corrections made since it was
    /// stored (each shifted by `l1 + l2 s + l3 s^2 / 2`, `gains = [l1, l2, l3]`), or None when
    /// the history does not reach back that far. O(log H + corrections).
    pub(super) fn attitude_at(&self, t_us: u32, gains: [f32; 3]) -> Option<[f32; 2]> {
        // Ages k = 0 (newest) .. len-1; the age of an entry grows with k, so the first k whose
        // entry is not after `t_us` is found by bisection on the wrapping differences.
        let &(newest, newest_att) = self.attitudes.newest()?;
        let want = since_us(newest, t_us);
        if (want as i32) < 0 {
            // t_us is after the newest entry: the newest one.
            return Some(newest_att);
        }
        let len = self.attitudes.len();
        let age =
            |k: usize| -> u32 { since_us(newest, self.attitudes.back(k).map_or(newest, |e| e.0)) };
        let (mut lo, mut hi) = (0usize, len);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if age(mid) >= want {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        let &(t, mut att) = self.attitudes.back(lo)?;
        let [l1, l2, l3] = gains;
        for k in 0..self.corrections.len() {
            let Some(c) = self.corrections.back(k) else {
                break;
            };
            if not_before(t, c.t_ref) && not_before(c.t_apply, t) {
                let s = since_s(t, c.t_ref);
                let shift = l1 + l2 * s + 0.5 * l3 * s * s;
                att[0] += shift * c.e[0];
                att[1] += shift * c.e[1];
            }
        }
        Some(att)
    }
}
