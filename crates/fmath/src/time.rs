//! Wrapping `u32` microsecond time, the clock of every timestamp in the core: differences are
//! taken modulo 2^32, so a wrap of the clock (every 71.6 minutes) is invisible.

/// Microseconds from `earlier` to `now` (wrapping: a `now` before `earlier` reads as very
/// long, about 2^32 us).
#[inline(always)]
pub fn since_us(now: u32, earlier: u32) -> u32 {
    now.wrapping_sub(earlier)
}

/// Seconds from `earlier` to `now` ([`since_us`] in s, `f32`).
#[inline(always)]
pub fn since_s(now: u32, earlier: u32) -> f32 {
    since_us(now, earlier) as f32 * 1.0e-6
}

/// `true` when `t` is not before `reference`: at most half the clock's range (2^31 us,
/// 35.8 minutes) after it.
#[inline(always)]
pub fn not_before(t: u32, reference: u32) -> bool {
    (since_us(t, reference) as i32) >= 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_wrap() {
        assert_eq!(since_us(5, 3), 2);
        assert_eq!(since_us(2, u32::MAX - 1), 4);
        assert_eq!(since_us(3, 5), u32::MAX - 1);
        assert_eq!(since_s(2_000_500, 500), 2.0);
        assert_eq!(since_s(1_000, u32::MAX - 999), 2.0e-3);
        assert!(not_before(7, 7) && not_before(8, 7) && !not_before(6, 7));
        assert!(not_before(1, u32::MAX) && !not_before(u32::MAX, 1));
        assert!(not_before(0x8000_0000 - 1, 0) && !not_before(0x8000_0000, 0));
    }
}
