//! The staleness monitor: which channels have gone without a good (fresh, finite) sample for
//! longer than their timeout ([`STALE_US`]).
//!
//! Wrapping microseconds; a jump back in time reads as very old. One channel is checked per
//! tick, in turn: the good samples since its last check move its time on. A stop is reported
//! a few ticks after its timeout (at most 4, and one more for each position fix in between),
//! for a fifth of the work. Reported, not acted on.

use super::{fresh, STALE_US};
use fmath::time::since_us;

/// Per channel (bit order of [`fresh`]): the time of its last good sample as of its last
/// check, the good samples since then (bits), the stale bits and the channel checked next.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct StaleMonitor {
    pub(super) last_good_us: [u32; 5],
    pub(super) seen: u8,
    stale: u8,
    pub(super) next: u8,
    /// False until the first tick (after construction or reset), which starts every clock.
    started: bool,
}

impl StaleMonitor {
    /// Forget everything: the next tick starts every channel's clock.
    pub(super) fn reset(&mut self) {
        *self = StaleMonitor::default();
    }

    /// The stale bits of the last tick.
    pub(super) fn stale(&self) -> u8 {
        self.stale
    }

    /// One tick at `t_us` with the good channels `ok` (bits of [`fresh`]): the stale bits.
    #[inline]
    pub(super) fn update(&mut self, t_us: u32, ok: u8) -> u8 {
        if !self.started {
            self.started = true;
            self.last_good_us = [t_us; 5];
            self.seen = 0;
            self.stale = 0;
            self.next = 0;
        }
        self.seen |= ok;
        // Not on a position fix's tick, the heaviest one (the estimator's correction).
        if ok & fresh::POSITION == 0 {
            let i = self.next as usize;
            let bit = 1u8 << (i & 7);
            if let (Some(last), Some(limit)) = (self.last_good_us.get_mut(i), STALE_US.get(i)) {
                if self.seen & bit != 0 {
                    *last = t_us;
                    self.seen &= !bit;
                }
                let over = since_us(t_us, *last) > *limit;
                self.stale = (self.stale & !bit) | ((over as u8) << (i & 7));
            }
            self.next = if i >= 4 { 0 } else { i as u8 + 1 };
        }
        self.stale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_clock_starts_at_the_first_tick_after_construction_or_reset() {
        // A flight whose clock starts late (t = 100 s) and whose position comes only after
        // 100 ms: not stale (the timeout is 500 ms), whatever the time before.
        let only_imu = fresh::GYRO | fresh::ACCEL | fresh::ATTITUDE | fresh::HEADING;
        for reset in [false, true] {
            let mut m = StaleMonitor::default();
            if reset {
                for k in 0..1000u32 {
                    m.update(k * 1000, only_imu | fresh::POSITION);
                }
                m.reset();
            }
            for k in 0..100u32 {
                let s = m.update(100_000_000 + k * 1000, only_imu);
                assert_eq!(s, 0, "reset {reset}, tick {k}");
            }
            // And the position's timeout still runs from that first tick.
            let mut stale = 0;
            for k in 100..700u32 {
                stale = m.update(100_000_000 + k * 1000, only_imu);
            }
            assert_eq!(stale, fresh::POSITION, "reset {reset}");
        }
    }
}
