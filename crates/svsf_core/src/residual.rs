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
//!
//! Two layouts, by the number of columns `C`: one column per state (`C = NX`, the default:
//! eq. 5 as written), or one per sensor group (`C = `[`SENSOR_GROUPS`], the guard's: its
//! statistics are group sums, so the window stores a tick's group sum, not its states).

use crate::{idx, mask, Bits, Error, Field, NX};

/// Largest squared error one state's tick contributes (a finite but absurd sample saturates
/// here, so the sums stay finite: at most 3 x 65535 x 1e30 in a column).
pub const MAX_SQUARE: f32 = 1.0e30;

/// Number of columns of a residual by sensor group (`Residual<W, SENSOR_GROUPS>`): one per
/// group of [`GROUP_STATES`]. The velocity, which no sensor of the guard measures, is in
/// none.
pub const SENSOR_GROUPS: usize = 4;

/// The states of each column of a residual by sensor group: the position (x, y, z), the roll
/// and pitch, the yaw, the rates (p, q, r).
pub const GROUP_STATES: [u16; SENSOR_GROUPS] =
    [mask::POSITION, mask::ROLL_PITCH, mask::YAW, mask::RATES];

/// Sliding-window residual over `N <= W` ticks, in `C` columns: one per state (`C = NX`, the
/// default) or one per sensor group (`C = `[`SENSOR_GROUPS`]; the velocity's measurements
/// are then ignored).
///
/// A column's sum is the sum of its states' squared a-priori errors over the window, its
/// count the number of (tick, state) measurements in the window: per state, that state's
/// `r_j` and measured ticks; per group, the sums and counts of its states added (the same
/// values up to f32 rounding: each tick's group sum is formed first). [`Residual::sum`] and
/// [`Residual::count`] take a state and give its column's.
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

impl<const W: usize, const C: usize> Residual<W, C> {
    /// Whether the columns are the sensor groups; checks `C` at compile time.
    const GROUPED: bool = {
        assert!(
            C == NX || C == SENSOR_GROUPS,
            "a residual has a column per state (12) or per sensor group (4)"
        );
        C == SENSOR_GROUPS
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
        if j >= NX {
            return None;
        }
        if !Self::GROUPED {
            return Some(j);
        }
        // (The velocity is in no group.)
        let mut c = 0;
        while c < SENSOR_GROUPS {
            if GROUP_STATES[c] & (1 << j) != 0 {
                return Some(c);
            }
            c += 1;
        }
        None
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
        let _ = Self::GROUPED;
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
    // (Out of line: inlined in the guard's tick it changes the register allocation of the
    // whole tick; with the groups written out, inlined is -3 instructions on the M4's
    // monitoring mean, +3 while recovering, where the push does not run, and +12 B.)
    #[inline(never)]
    pub fn push(&mut self, e: &[f32; NX], mask: u16) {
        let mask = mask & Self::STATES;
        let h = self.head as usize;
        let (Some(slot), Some(old_mask)) = (self.buf.get_mut(h), self.fresh.get_mut(h)) else {
            return;
        };
        let full = self.filled >= self.n;
        // Only columns measured now or in the slot being overwritten change anything: an
        // entry whose bits are clear in both is 0 and stays 0.
        let old_bits = if full { *old_mask } else { 0 };
        let (sum, fresh_sum, count) = (&mut self.sum, &mut self.fresh_sum, &mut self.count);
        if Self::GROUPED {
            // (Each group written out, its states constants: no loop over the groups or the
            // states on the 1 kHz path.)
            let cols = (&mut *slot, &mut *sum, &mut *fresh_sum, &mut *count);
            group::<C, 0, { idx::X }, 3>(cols, e, mask, old_bits);
            let cols = (&mut *slot, &mut *sum, &mut *fresh_sum, &mut *count);
            group::<C, 1, { idx::ROLL }, 2>(cols, e, mask, old_bits);
            let cols = (&mut *slot, &mut *sum, &mut *fresh_sum, &mut *count);
            group::<C, 2, { idx::YAW }, 1>(cols, e, mask, old_bits);
            let cols = (&mut *slot, &mut *sum, &mut *fresh_sum, &mut *count);
            group::<C, 3, { idx::P }, 3>(cols, e, mask, old_bits);
        } else {
            part(slot, sum, fresh_sum, count, e, mask, old_bits);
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
    /// squared). With `C = NX` the column is the state; with [`SENSOR_GROUPS`] the group of
    /// [`GROUP_STATES`].
    pub fn sums(&self) -> &[f32; C] {
        &self.sum
    }

    /// Number of measurements inside the window, per column (per state: its measured ticks).
    pub fn counts(&self) -> &[u16; C] {
        &self.count
    }

    /// The sum of state `j`'s column ([`Residual::sums`]); 0 for a state not stored.
    #[inline]
    pub fn sum(&self, j: usize) -> f32 {
        match Self::column(j) {
            Some(c) => self.sum.get(c).copied().unwrap_or(0.0),
            None => 0.0,
        }
    }

    /// The count of state `j`'s column ([`Residual::counts`]); 0 for a state not stored.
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

/// A squared error, saturated so that a wild (finite) sample cannot overflow the sums.
/// (Compare-and-select, not f32::min/max: the same values, NaN included, in half the
/// instructions on the Cortex-M4F, which has no vmaxnm.)
#[inline(always)]
fn square(e: f32) -> f32 {
    let sq = e * e;
    if sq < MAX_SQUARE {
        sq
    } else {
        MAX_SQUARE // (also a NaN)
    }
}

/// The window's sum after the slot holding `old` takes `v`, clamped at 0 (which also clears a
/// NaN).
#[inline(always)]
fn slide(sum: f32, old: f32, v: f32) -> f32 {
    let t = sum - old + v;
    if t > 0.0 {
        t
    } else {
        0.0
    }
}

/// The columns of one slot of the window and the sums: the slot, the running and fresh
/// sums, the counts.
type Columns<'a, const C: usize> = (
    &'a mut [f32; C],
    &'a mut [f32; C],
    &'a mut [f32; C],
    &'a mut [u16; C],
);

/// The column `COL` of a push, the group of the `LEN` states from `FIRST`: `mask` the states
/// measured now, `old` those of the slot evicted.
#[inline(always)]
fn group<const C: usize, const COL: usize, const FIRST: usize, const LEN: usize>(
    (slot, sum, fresh_sum, count): Columns<'_, C>,
    e: &[f32; NX],
    mask: u16,
    old: u16,
) {
    let states = const {
        let states = ((1u16 << LEN) - 1) << FIRST;
        assert!(LEN <= 3 && COL < SENSOR_GROUPS && GROUP_STATES[COL] == states);
        states
    };
    // (Set bits of at most three: no population count on the Cortex-M4F.)
    const POP3: [i32; 8] = [0, 1, 1, 2, 1, 2, 2, 3];
    let (now, old) = (mask & states, old & states);
    if now | old == 0 {
        return;
    }
    let mut v = 0.0;
    #[allow(clippy::needless_range_loop)] // k is the state, tested in `now` and read in `e`
    for k in FIRST..FIRST + LEN {
        if now & (1 << k) != 0 {
            v += square(e[k]);
        }
    }
    sum[COL] = slide(sum[COL], slot[COL], v);
    fresh_sum[COL] += v;
    slot[COL] = v;
    let n = count[COL] as i32 + POP3[((now >> FIRST) & 7) as usize]
        - POP3[((old >> FIRST) & 7) as usize];
    count[COL] = n.clamp(0, u16::MAX as i32) as u16;
}

/// A push of the residual with a column per state (bit `k`: entry `k` of every slice), over
/// the states measured now or in the slot evicted: `e` the a-priori errors, `mask` the
/// states measured now, `old_bits` those of the slot evicted.
#[inline(always)]
fn part(
    slot: &mut [f32],
    sum: &mut [f32],
    fresh_sum: &mut [f32],
    count: &mut [u16],
    e: &[f32],
    mask: u16,
    old_bits: u16,
) {
    for k in Bits(mask | old_bits) {
        let bit = 1u16 << k;
        let now = mask & bit != 0;
        let v = if now { square(e[k]) } else { 0.0 };
        sum[k] = slide(sum[k], slot[k], v);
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
