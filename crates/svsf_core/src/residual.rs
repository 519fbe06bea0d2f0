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

use crate::{mask, Bits, Error, Field, NX};

/// Largest squared error one tick contributes (a finite but absurd sample saturates here, so
/// the sums stay finite: at most 65535 x 1e30).
pub const MAX_SQUARE: f32 = 1.0e30;

/// Number of columns of a residual over every state but the velocity (which no sensor of the
/// guard measures): `Residual<W, NO_VELOCITY>`.
pub const NO_VELOCITY: usize = NX - 3;

/// Sliding-window residual over `N <= W` ticks, of `C` states: all 12 (`C = NX`, the
/// default) or all but the velocity (`C = `[`NO_VELOCITY`]: the window then does not store
/// the velocity states, whose measurements are ignored).
///
/// The sums and counts are kept per column: column `c` is state `c` for `C = NX`; for
/// [`NO_VELOCITY`] the positions are columns 0-2 and the states from the roll on follow
/// (state `j` in column `j - 3`). [`Residual::sum`] and [`Residual::count`] take a state.
/// The values are those of the full residual, state by state (each state's sum is its own).
#[derive(Clone, Debug)]
pub struct Residual<const W: usize, const C: usize = NX> {
    buf: [[f32; C]; W],
    fresh: [u16; W],
    sum: [f32; C],
    fresh_sum: [f32; C],
    count: [u16; C],
    // (`u16`: the window is at most W <= 65535 ticks.)
    n: u16,
    head: u16,
    filled: u16,
}

/// Six states from a part's first (the positions and the velocity; the roll and after).
const LOW: u16 = mask::POSITION | mask::VELOCITY;
/// The first of the states whose column is the state less the ones not stored.
const ROLL: usize = crate::idx::ROLL;

impl<const W: usize, const C: usize> Residual<W, C> {
    /// States not stored, from [`crate::idx::VX`] on (0 or 3); checks `C` at compile time.
    const SKIP: usize = {
        assert!(
            C == NX || C == NO_VELOCITY,
            "a residual stores 12 or 9 states"
        );
        NX - C
    };

    /// The states stored (bit mask of [`mask`]).
    pub const STATES: u16 = if C == NX {
        mask::ALL
    } else {
        mask::ALL & !mask::VELOCITY
    };

    /// The column of state `j`, or None for a state not stored (or past [`NX`]).
    #[inline]
    pub const fn column(j: usize) -> Option<usize> {
        if j >= NX || Self::STATES & (1 << j) == 0 {
            None
        } else if j < ROLL {
            Some(j)
        } else {
            Some(j - Self::SKIP)
        }
    }

    /// A residual over `n` ticks; `1 <= n <= W` and `W <= 65535`.
    pub fn new(n: usize) -> Result<Self, Error> {
        if n == 0 || n > W || W > u16::MAX as usize {
            return Err(Error::InvalidConfig(Field::ResidualWindow));
        }
        let mut slot = core::mem::MaybeUninit::uninit();
        Self::empty_at(&mut slot, n);
        // SAFETY: `empty_at` wrote every field.
        #[allow(unsafe_code)]
        Ok(unsafe { slot.assume_init() })
    }

    /// [`Residual::new`] of a window already checked (by [`crate::Svsf::new`]: `n <= W <=
    /// 65535`, so the cast is exact), written into `slot` in place (the window is most of
    /// the estimator's bytes: no copy of it on the stack).
    #[allow(unsafe_code)]
    pub(crate) fn empty_at(slot: &mut core::mem::MaybeUninit<Self>, n: usize) -> &mut Self {
        let _ = Self::SKIP;
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is formed; the two windows
        // (arrays of f32 and u16, for which all-zero bytes are 0.0 and 0) as bytes.
        unsafe {
            core::ptr::addr_of_mut!((*p).buf).write_bytes(0, 1);
            core::ptr::addr_of_mut!((*p).fresh).write_bytes(0, 1);
            core::ptr::addr_of_mut!((*p).sum).write([0.0; C]);
            core::ptr::addr_of_mut!((*p).fresh_sum).write([0.0; C]);
            core::ptr::addr_of_mut!((*p).count).write([0; C]);
            core::ptr::addr_of_mut!((*p).n).write(n as u16);
            core::ptr::addr_of_mut!((*p).head).write(0);
            core::ptr::addr_of_mut!((*p).filled).write(0);
            slot.assume_init_mut()
        }
    }

    /// Window length `N`, ticks.
    pub fn window(&self) -> usize {
        self.n as usize
    }

    /// Clear the window.
    pub fn reset(&mut self) {
        // `n` was validated by `new`; rebuilding cannot fail.
        let n = self.n;
        self.buf = [[0.0; C]; W];
        self.fresh = [0; W];
        self.sum = [0.0; C];
        self.fresh_sum = [0.0; C];
        self.count = [0; C];
        self.n = n;
        self.head = 0;
        self.filled = 0;
    }

    /// Add one tick: `e` the a-priori errors, `mask` bit `j` set when state `j` was measured.
    /// Unmeasured entries of `e` are ignored, and so are the states not stored.
    // (Out of line: inlined in the guard's tick, the two-part push changed the register
    // allocation of the whole tick, +37 instructions on the M4's monitoring mean; out of line,
    // +17 there and -7 while recovering, where the push does not run.)
    #[inline(never)]
    pub fn push(&mut self, e: &[f32; NX], mask: u16) {
        let mask = mask & Self::STATES;
        let h = self.head as usize;
        let (Some(slot), Some(old_mask)) = (self.buf.get_mut(h), self.fresh.get_mut(h)) else {
            return;
        };
        let full = self.filled >= self.n;
        // Only states measured now or in the slot being overwritten change anything: an entry
        // whose bit is clear in both is 0 and stays 0.
        let old_bits = if full { *old_mask } else { 0 };
        let bits = mask | old_bits;
        let (sum, fresh_sum, count) = (&mut self.sum, &mut self.fresh_sum, &mut self.count);
        if Self::SKIP == 0 {
            part(slot, sum, fresh_sum, count, e, mask, old_bits, bits);
        } else {
            // (In two parts, each indexed from its first state and first column, so that a
            // state's column costs nothing: the positions (velocity bits clear), then the
            // states from the roll on.)
            part(slot, sum, fresh_sum, count, e, mask, old_bits, bits & LOW);
            let c = ROLL - Self::SKIP;
            part(
                &mut slot[c..],
                &mut sum[c..],
                &mut fresh_sum[c..],
                &mut count[c..],
                &e[ROLL..],
                mask >> ROLL,
                old_bits >> ROLL,
                (bits >> ROLL) & LOW,
            );
        }
        *old_mask = mask;
        if self.filled < self.n {
            self.filled += 1;
        }
        // (Compared before it is stored: no truncation to u16 on the way.)
        let next = h + 1;
        if next >= self.n as usize {
            self.head = 0;
            // The ring holds exactly the last n values now: their fresh sum is exact.
            self.sum = self.fresh_sum;
            self.fresh_sum = [0.0; C];
        } else {
            self.head = next as u16;
        }
    }

    /// `r` per column: sums of squared a-priori errors over the window (units of each state,
    /// squared). With `C = NX` the column is the state.
    pub fn sums(&self) -> &[f32; C] {
        &self.sum
    }

    /// Number of measured ticks inside the window, per column.
    pub fn counts(&self) -> &[u16; C] {
        &self.count
    }

    /// The sum of state `j` ([`Residual::sums`]); 0 for a state not stored.
    #[inline]
    pub fn sum(&self, j: usize) -> f32 {
        match Self::column(j) {
            Some(c) => self.sum.get(c).copied().unwrap_or(0.0),
            None => 0.0,
        }
    }

    /// The count of state `j` ([`Residual::counts`]); 0 for a state not stored.
    #[inline]
    pub fn count(&self, j: usize) -> u16 {
        match Self::column(j) {
            Some(c) => self.count.get(c).copied().unwrap_or(0),
            None => 0,
        }
    }

    /// True once `N` ticks have been pushed since the last reset.
    pub fn is_full(&self) -> bool {
        self.filled >= self.n
    }
}

/// The part of a push over the states of `bits` (bit `k`: entry `k` of every slice): `e` the
/// a-priori errors, `mask` the states measured now, `old_bits` those of the slot evicted.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn part(
    slot: &mut [f32],
    sum: &mut [f32],
    fresh_sum: &mut [f32],
    count: &mut [u16],
    e: &[f32],
    mask: u16,
    old_bits: u16,
    bits: u16,
) {
    for k in Bits(bits) {
        let bit = 1u16 << k;
        let now = mask & bit != 0;
        // Saturated so that a wild (finite) sample cannot overflow the sums.
        // (Compare-and-select, not f32::min/max: the same values, NaN included, in half
        // the instructions on the Cortex-M4F, which has no vmaxnm.)
        let sq = e[k] * e[k];
        let v = if !now {
            0.0
        } else if sq < MAX_SQUARE {
            sq
        } else {
            MAX_SQUARE // (also a NaN)
        };
        // Clamped at 0, which also clears a NaN.
        let t = sum[k] - slot[k] + v;
        sum[k] = if t > 0.0 { t } else { 0.0 };
        fresh_sum[k] += v;
        slot[k] = v;
        let n = count[k] as i32 + now as i32 - (old_bits & bit != 0) as i32;
        count[k] = n.clamp(0, u16::MAX as i32) as u16;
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
