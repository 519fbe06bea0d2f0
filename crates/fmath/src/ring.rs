//! [`Ring`]: the one fixed-capacity ring buffer of the core crates (no heap, no panic).
//!
//! The newest `len <= cap` values pushed are kept in an array of `N`; `cap <= N` is chosen at
//! construction (most rings use all of `N`; the estimator's residual window is a run-time
//! length inside its compile-time capacity). Entries are addressed by age: [`Ring::back`]`(0)`
//! is the newest. Every access is bounds-checked through `get`, so a bad index is `None`, not
//! a panic; O(1) per operation.

/// A ring of at most `cap <= N` values of `T`; a push to a full ring overwrites the oldest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ring<T, const N: usize> {
    buf: [T; N],
    /// Next write position, in `0..cap` (0 when `cap == 0`).
    next: usize,
    /// Number of stored values, `0..=cap`.
    len: usize,
    cap: usize,
}

impl<T: Copy, const N: usize> Ring<T, N> {
    /// An empty ring of capacity `N`, its storage filled with `fill`.
    #[inline]
    pub const fn new(fill: T) -> Self {
        Ring {
            buf: [fill; N],
            next: 0,
            len: 0,
            cap: N,
        }
    }

    /// An empty ring of capacity `cap` clamped to `1..=N` (a run-time window inside the
    /// storage of `N`).
    #[inline]
    pub const fn with_capacity(fill: T, cap: usize) -> Self {
        let cap = if cap == 0 { 1 } else { cap };
        Ring {
            buf: [fill; N],
            next: 0,
            len: 0,
            cap: if cap < N { cap } else { N },
        }
    }

    /// The capacity (`1..=N`, or 0 when `N` is 0).
    #[inline]
    pub fn capacity(&self) -> usize {
        self.cap
    }

    /// Number of stored values.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` when nothing is stored.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `true` when a push overwrites the oldest value.
    #[inline]
    pub fn is_full(&self) -> bool {
        self.len >= self.cap
    }

    /// `true` when the next push writes the first slot: after `cap` pushes since the last
    /// wrap (or clear), the ring then holds exactly its last `cap` values in slot order.
    #[inline]
    pub fn at_start(&self) -> bool {
        self.next == 0
    }

    /// Forget every value (the storage keeps its contents; see [`Ring::reset`]).
    #[inline]
    pub fn clear(&mut self) {
        self.next = 0;
        self.len = 0;
    }

    /// Forget every value and fill the storage with `fill`.
    #[inline]
    pub fn reset(&mut self, fill: T) {
        self.buf = [fill; N];
        self.clear();
    }

    /// Add `v` as the newest value (overwriting the oldest when full).
    #[inline]
    pub fn push(&mut self, v: T) {
        self.push_in_place(|slot, _| *slot = v);
    }

    /// Add a newest value by editing, in place, the slot it goes to: `f(slot, evicting)` with
    /// `evicting` true when the slot still holds the oldest value (the ring is full), false
    /// when it holds whatever was left there (the fill value after [`Ring::reset`]). Returns
    /// `f`'s result, or None (nothing stored) when the capacity is 0.
    #[inline]
    pub fn push_in_place<R>(&mut self, f: impl FnOnce(&mut T, bool) -> R) -> Option<R> {
        let evicting = self.is_full();
        let slot = self.buf.get_mut(self.next)?;
        let r = f(slot, evicting);
        self.next = if self.next + 1 >= self.cap {
            0
        } else {
            self.next + 1
        };
        if self.len < self.cap {
            self.len += 1;
        }
        Some(r)
    }

    /// The value `k` pushes before the newest (`k = 0`: the newest), or None when `k >= len`.
    #[inline]
    pub fn back(&self, k: usize) -> Option<&T> {
        if k >= self.len {
            return None;
        }
        let i = if k < self.next {
            self.next - 1 - k
        } else {
            // k < len <= cap, so cap - 1 - k does not underflow.
            self.next + (self.cap - 1 - k)
        };
        self.buf.get(i)
    }

    /// The newest value, or None when empty.
    #[inline]
    pub fn newest(&self) -> Option<&T> {
        self.back(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_newest_values_by_age() {
        let mut r = Ring::<u32, 4>::new(0);
        assert!(r.is_empty() && !r.is_full() && r.at_start());
        assert_eq!((r.newest(), r.back(0), r.capacity()), (None, None, 4));
        for v in 1..=3 {
            r.push(v);
        }
        assert_eq!(
            (r.len(), r.newest(), r.back(2), r.back(3)),
            (3, Some(&3), Some(&1), None)
        );
        for v in 4..=10 {
            r.push(v);
            assert_eq!(r.newest(), Some(&v));
        }
        assert!(r.is_full());
        assert_eq!(r.len(), 4);
        for k in 0..4 {
            assert_eq!(r.back(k), Some(&(10 - k as u32)));
        }
        assert_eq!(r.back(4), None);
        assert_eq!(r.back(usize::MAX), None);
        r.clear();
        assert!(r.is_empty() && r.at_start());
        assert_eq!(r.newest(), None);
    }

    #[test]
    fn push_in_place_sees_the_evicted_slot_once_full() {
        let mut r = Ring::<u32, 3>::new(7);
        let mut seen = [(0u32, false); 5];
        for (v, s) in seen.iter_mut().enumerate() {
            let got = r.push_in_place(|slot, evicting| {
                *s = (*slot, evicting);
                *slot = v as u32 + 10;
            });
            assert_eq!(got, Some(()));
        }
        assert_eq!(
            seen,
            [(7, false), (7, false), (7, false), (10, true), (11, true)]
        );
        r.reset(1);
        assert_eq!(r.push_in_place(|slot, e| (*slot, e)), Some((1, false)));
    }

    #[test]
    fn a_run_time_capacity_wraps_inside_the_storage() {
        let mut r = Ring::<u32, 8>::with_capacity(0, 3);
        assert_eq!(r.capacity(), 3);
        let mut starts = 0;
        for v in 1..=9 {
            r.push(v);
            starts += r.at_start() as u32;
        }
        assert_eq!(starts, 3);
        assert_eq!(
            (r.len(), r.back(0), r.back(2), r.back(3)),
            (3, Some(&9), Some(&7), None)
        );
        assert_eq!(Ring::<u32, 2>::with_capacity(0, 5).capacity(), 2);
    }

    #[test]
    fn a_zero_capacity_stores_nothing_and_does_not_panic() {
        let mut r = Ring::<u32, 4>::with_capacity(0, 0);
        assert_eq!(r.capacity(), 1);
        r.push(1);
        r.push(2);
        assert_eq!((r.len(), r.newest(), r.back(1)), (1, Some(&2), None));
        let mut z = Ring::<u32, 0>::new(0);
        z.push(1);
        assert_eq!(z.push_in_place(|_, _| ()), None);
        assert!(z.is_empty() && z.is_full());
        assert_eq!((z.len(), z.newest()), (0, None));
    }
}
