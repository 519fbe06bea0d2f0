//! The residual of eq. 5: per state, the sum of squared a-priori errors over the last `N` ticks.
//!
//! `r_j = sum_{i=k-N+1}^{k} e_{j,i|i-1}^2`, where ticks without a fresh measurement of state `j`
//! contribute 0 (and are counted, so `r_j / count_j` is the mean over the measured ticks).
//! The paper writes `r` with the a-posteriori estimate `z - H x`; with `H = I` the SVSF's
//! a-posteriori error shrinks by `gamma` every tick whatever the sensors do (see
//! `docs/model.md`), so the informative error is the a-priori one and that is what is summed.
//!
//! Storage is a ring buffer of fixed capacity `W` ticks (`N <= W`, chosen at run time). The sums
//! are kept by adding the newest and subtracting the oldest value (O(1) per tick); to stop f32
//! rounding from accumulating, a second sum restarted at each wrap of the ring replaces the
//! running sum every `N` ticks. (Not `fmath::Ring`: the window is a run-time length inside
//! the capacity, and each push edits the slot it evicts in place.)

use crate::{Bits, Error, Field, NX};

/// Largest squared error one tick contributes (a finite but absurd sample saturates here, so
/// the sums stay finite: at most 65535 x 1e30).
pub const MAX_SQUARE: f32 = 1.0e30;

/// Sliding-window residual over `N <= W` ticks for the 12 states.
#[derive(Clone, Debug)]
pub struct Residual<const W: usize> {
    buf: [[f32; NX]; W],
    fresh: [u16; W],
    sum: [f32; NX],
    fresh_sum: [f32; NX],
    count: [u16; NX],
    n: usize,
    head: usize,
    filled: usize,
}

impl<const W: usize> Residual<W> {
    /// A residual over `n` ticks; `1 <= n <= W` and `W <= 65535`.
    pub fn new(n: usize) -> Result<Self, Error> {
        if n == 0 || n > W || W > u16::MAX as usize {
            return Err(Error::InvalidConfig(Field::ResidualWindow));
        }
        Ok(Self::empty(n))
    }

    /// [`Residual::new`] of a window already checked (by [`crate::Svsf::new`]).
    pub(crate) fn empty(n: usize) -> Self {
        Residual {
            buf: [[0.0; NX]; W],
            fresh: [0; W],
            sum: [0.0; NX],
            fresh_sum: [0.0; NX],
            count: [0; NX],
            n,
            head: 0,
            filled: 0,
        }
    }

    /// Window length `N`, ticks.
    pub fn window(&self) -> usize {
        self.n
    }

    /// Clear the window.
    pub fn reset(&mut self) {
        // `n` was validated by `new`; rebuilding cannot fail.
        let n = self.n;
        self.buf = [[0.0; NX]; W];
        self.fresh = [0; W];
        self.sum = [0.0; NX];
        self.fresh_sum = [0.0; NX];
        self.count = [0; NX];
        self.n = n;
        self.head = 0;
        self.filled = 0;
    }

    /// Add one tick: `e` the a-priori errors, `mask` bit `j` set when state `j` was measured.
    /// Unmeasured entries of `e` are ignored.
    #[inline]
    pub fn push(&mut self, e: &[f32; NX], mask: u16) {
        let h = self.head;
        let (Some(slot), Some(old_mask)) = (self.buf.get_mut(h), self.fresh.get_mut(h)) else {
            return;
        };
        let full = self.filled >= self.n;
        // Only states measured now or in the slot being overwritten change anything: an entry
        // whose bit is clear in both is 0 and stays 0.
        let old_bits = if full { *old_mask } else { 0 };
        for j in Bits(mask | old_bits) {
            let bit = 1u16 << j;
            let now = mask & bit != 0;
            // Saturated so that a wild (finite) sample cannot overflow the sums.
            // (Compare-and-select, not f32::min/max: the same values, NaN included, in half
            // the instructions on the Cortex-M4F, which has no vmaxnm.)
            let sq = e[j] * e[j];
            let v = if !now {
                0.0
            } else if sq < MAX_SQUARE {
                sq
            } else {
                MAX_SQUARE // (also a NaN)
            };
            // Clamped at 0, which also clears a NaN.
            let t = self.sum[j] - slot[j] + v;
            self.sum[j] = if t > 0.0 { t } else { 0.0 };
            self.fresh_sum[j] += v;
            slot[j] = v;
            let c = self.count[j] as i32 + now as i32 - (old_bits & bit != 0) as i32;
            self.count[j] = c.clamp(0, u16::MAX as i32) as u16;
        }
        *old_mask = mask;
        if self.filled < self.n {
            self.filled += 1;
        }
        self.head += 1;
        if self.head >= self.n {
            self.head = 0;
            // The ring holds exactly the last n values now: their fresh sum is exact.
            self.sum = self.fresh_sum;
            self.fresh_sum = [0.0; NX];
        }
    }

    /// `r`: sums of squared a-priori errors over the window (units of each state, squared).
    pub fn sums(&self) -> &[f32; NX] {
        &self.sum
    }

    /// Number of measured ticks of each state inside the window.
    pub fn counts(&self) -> &[u16; NX] {
        &self.count
    }

    /// True once `N` ticks have been pushed since the last reset.
    pub fn is_full(&self) -> bool {
        self.filled >= self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn sliding_sum_matches_direct_sum() {
        let mut r = Residual::<16>::new(10).unwrap();
        let mut hist: [[f32; NX]; 100] = [[0.0; NX]; 100];
        let mut masks = [0u16; 100];
        let mut s = 12345u32;
        for k in 0..100 {
            let mut e = [0.0f32; NX];
            for v in e.iter_mut() {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                *v = (s % 1000) as f32 / 100.0 - 5.0;
            }
            let mask = if k % 3 == 0 { 0x0FFF } else { 0x0E00 };
            r.push(&e, mask);
            hist[k] = e;
            masks[k] = mask;
            let lo = k.saturating_sub(9);
            for j in 0..NX {
                let mut direct = 0.0f32;
                let mut cnt = 0u16;
                for i in lo..=k {
                    if masks[i] & (1 << j) != 0 {
                        direct += hist[i][j] * hist[i][j];
                        cnt += 1;
                    }
                }
                assert!((r.sums()[j] - direct).abs() <= 1e-3 * (1.0 + direct));
                assert_eq!(r.counts()[j], cnt);
            }
        }
    }

    #[test]
    fn rejects_bad_window() {
        assert!(Residual::<8>::new(0).is_err());
        assert!(Residual::<8>::new(9).is_err());
        assert!(Residual::<8>::new(8).is_ok());
    }
}
