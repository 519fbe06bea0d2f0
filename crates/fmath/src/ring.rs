//! [`Ring`]: the one fixed-capacity ring buffer of the core crates (no heap, no panic).
//!
//! The newest `len <= N` values pushed are kept in an array of `N` (a compile-time capacity:
//! the index arithmetic folds to constants). Entries are addressed by age:
//! [`Ring::back`]`(0)` is the newest. Every access is bounds-checked through `get`, so a bad index is `None`, not
//! a panic; O(1) per operation.

/// A ring of at most `N` values of `T`; a push to a full ring overwrites the oldest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ring<T, const N: usize> {
    buf: [T; N],
    /// Next write position, in `0..N` (0 when `N == 0`). (`u16`, as the length: `N <= 65535`,
    /// checked at compile time; 4 bytes less than two `usize` on a 32-bit target.)
    next: u16,
    /// Number of stored values, `0..=N`.
    len: u16,
}

impl<T: Copy, const N: usize> Ring<T, N> {
    /// An empty ring of capacity `N` (at most 65535), its storage filled with `fill`.
    #[inline]
    pub const fn new(fill: T) -> Self {
        const { assert!(N <= u16::MAX as usize, "a ring holds at most 65535 values") };
        Ring {
            buf: [fill; N],
            next: 0,
            len: 0,
        }
    }

    /// [`Ring::new`] written into `slot` in place: no copy of the ring on the stack (the
    /// firmware's set-up has a stack budget, docs/embedded.md).
    #[inline]
    pub fn init_at(slot: &mut core::mem::MaybeUninit<Self>, fill: T) -> &mut Self {
        const { assert!(N <= u16::MAX as usize, "a ring holds at most 65535 values") };
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written (the buffer element by element, within its N) before
        // the reference is formed.
        unsafe {
            let buf = core::ptr::addr_of_mut!((*p).buf).cast::<T>();
            for i in 0..N {
                buf.add(i).write(fill);
            }
            core::ptr::addr_of_mut!((*p).next).write(0);
            core::ptr::addr_of_mut!((*p).len).write(0);
            slot.assume_init_mut()
        }
    }

    /// The capacity `N`.
    #[inline]
    pub fn capacity(&self) -> usize {
        N
    }

    /// Number of stored values.
    #[inline]
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// `true` when nothing is stored.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `true` when a push overwrites the oldest value.
    #[inline]
    pub fn is_full(&self) -> bool {
        self.len() >= N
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
        let next = self.next as usize;
        let slot = self.buf.get_mut(next)?;
        let r = f(slot, evicting);
        // (Both below N <= 65535: the casts are exact.)
        self.next = if next + 1 >= N { 0 } else { next as u16 + 1 };
        if self.len() < N {
            self.len += 1;
        }
        Some(r)
    }

    /// The value `k` pushes before the newest (`k = 0`: the newest), or None when `k >= len`.
    #[inline]
    pub fn back(&self, k: usize) -> Option<&T> {
        let (next, len) = (self.next as usize, self.len as usize);
        if k >= len {
            return None;
        }
        let i = if k < next {
            next - 1 - k
        } else {
            // k < len <= N, so N - 1 - k does not underflow.
            next + (N - 1 - k)
        };
        self.buf.get(i)
    }

    /// The values, newest first ([`Ring::back`] of 0, 1, ... `len - 1`), without an index
    /// computed per value.
    #[inline]
    pub fn newest_first(&self) -> NewestFirst<'_, T, N> {
        NewestFirst {
            buf: &self.buf,
            next: self.next as usize,
            left: self.len as usize,
        }
    }

    /// The newest value, or None when empty.
    #[inline]
    pub fn newest(&self) -> Option<&T> {
        self.back(0)
    }
}

/// The values of a [`Ring`], newest first ([`Ring::newest_first`]).
pub struct NewestFirst<'a, T, const N: usize> {
    buf: &'a [T; N],
    /// The slot after the next value's.
    next: usize,
    /// Values left.
    left: usize,
}

impl<'a, T, const N: usize> Iterator for NewestFirst<'a, T, N> {
    type Item = &'a T;

    #[inline]
    fn next(&mut self) -> Option<&'a T> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        self.next = if self.next == 0 {
            N.saturating_sub(1)
        } else {
            self.next - 1
        };
        self.buf.get(self.next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ring_built_in_place_is_the_ring_new_builds() {
        for fill in [0u8, 0xA5] {
            let mut slot = core::mem::MaybeUninit::<Ring<(u32, f32), 5>>::uninit();
            // SAFETY: u8 fill bytes; every byte of the slot is overwritten by init_at.
            unsafe {
                slot.as_mut_ptr()
                    .cast::<u8>()
                    .write_bytes(fill, size_of_ring())
            };
            let r = Ring::init_at(&mut slot, (7, 0.5));
            assert_eq!(*r, Ring::new((7, 0.5)));
            r.push((1, 1.0));
            assert_eq!((r.len(), r.newest()), (1, Some(&(1, 1.0))));
        }
        fn size_of_ring() -> usize {
            core::mem::size_of::<Ring<(u32, f32), 5>>()
        }
    }

    #[test]
    fn keeps_the_newest_values_by_age() {
        let mut r = Ring::<u32, 4>::new(0);
        assert!(r.is_empty() && !r.is_full());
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
        assert!(r.is_empty());
        assert_eq!(r.newest(), None);
    }

    #[test]
    fn newest_first_is_back_of_0_1_2_at_every_fill_and_after_a_clear() {
        let mut r = Ring::<u32, 5>::new(99);
        for k in 1..=23u32 {
            if k == 13 {
                r.clear();
                assert_eq!(r.newest_first().count(), 0);
            }
            r.push(k);
            let want: [Option<&u32>; 5] = core::array::from_fn(|i| r.back(i));
            let mut got = [None; 5];
            let mut n = 0;
            for (slot, v) in got.iter_mut().zip(r.newest_first()) {
                *slot = Some(v);
                n += 1;
            }
            assert_eq!(n, r.len(), "push {k}");
            assert_eq!(got, want, "push {k}");
            assert_eq!(r.newest_first().count(), r.len());
        }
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
    fn a_zero_capacity_stores_nothing_and_does_not_panic() {
        let mut z = Ring::<u32, 0>::new(0);
        z.push(1);
        assert_eq!(z.push_in_place(|_, _| ()), None);
        assert!(z.is_empty() && z.is_full());
        assert_eq!((z.len(), z.newest(), z.capacity()), (0, None, 0));
        assert_eq!(z.newest_first().count(), 0);
    }
}
