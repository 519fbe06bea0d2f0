//! Small single-precision maths for the `no_std` hot path.
//!
//! Everything here computes in `f32` only: the target (Cortex-M4F) has a single-precision FPU,
//! and any `f64` arithmetic would pull in the software-double `__aeabi_d*` routines. The
//! functions never panic and never return NaN; what they return for non-finite input is stated
//! on each function.
//!
//! | function | documented max abs error (domain) | measured (unit tests, vs `f64` std) |
//! |---|---|---|
//! | [`sin_cos`] | 2e-7 (\|x\| <= 8 pi; also holds to \|x\| <= 1000) | 9.2e-8 |
//! | [`atan2`] | 2.5e-7 rad (all finite inputs) | 1.9e-7 (near +-pi, < 1 ulp there); 1.3e-7 where \|result\| <= pi/2 |
//! | [`atan`] | 1.5e-7 rad | 1.4e-7 |
//! | [`sqrt`] | correctly rounded (hardware or libm) | bit-exact vs `f64` sqrt rounded to `f32` |
//! | [`wrap_pi`] | 1.5e-7 rad (\|a\| <= 1000) | 1.3e-7 |
//!
//! All angles are in radians.
//!
//! Besides the maths, the plumbing the core crates share: [`Ring`], the one fixed-capacity
//! ring buffer, and [`time`], the wrapping-microsecond arithmetic.
#![no_std]
#![deny(missing_docs)]

pub mod ring;
pub mod time;
pub use ring::Ring;

/// Archimedes' constant pi as `f32` (rad).
pub const PI: f32 = core::f32::consts::PI;
/// pi / 2 as `f32` (rad).
pub const FRAC_PI_2: f32 = core::f32::consts::FRAC_PI_2;
/// 2 pi as `f32` (rad).
pub const TAU: f32 = core::f32::consts::TAU;

// Cody-Waite three-part split of pi/2 (Cephes): P1 and P2 have trailing zero bits so that
// k * P1 and k * P2 are exact for |k| < 2^12 (|x| up to about 6400 rad).
const PIO2_P1: f32 = 1.570_312_5;
const PIO2_P2: f32 = 4.837_513e-4;
const PIO2_P3: f32 = 7.549_79e-8;
const FRAC_2_PI: f32 = core::f32::consts::FRAC_2_PI;
/// Beyond this |x| the Cody-Waite reduction is no longer exact; results stay finite and on
/// the unit circle but lose accuracy.
const SIN_COS_EXACT_REDUCTION: f32 = 6000.0;

// k * pi/4 for k = 0..=4 split into an f32 head and an f32 tail (head + tail = k pi/4 to
// about 1e-15).
const QPI_HI: [f32; 5] = [
    0.0,
    core::f32::consts::FRAC_PI_4,
    core::f32::consts::FRAC_PI_2,
    2.356_194_5,
    core::f32::consts::PI,
];
const QPI_LO: [f32; 5] = [
    0.0,
    -2.185_569_4e-8,
    -4.371_139e-8,
    -5.962_440_3e-9,
    -8.742_278e-8,
];
// 2 pi split into head (the f32 TAU) and tail (used by the self-test of the constants).
#[cfg(test)]
const TAU_LO: f32 = -1.748_455_5e-7;
// Cody-Waite three-part split of 2 pi (4 times the pi/2 split, an exact scaling).
const TAU_P1: f32 = 4.0 * PIO2_P1;
const TAU_P2: f32 = 4.0 * PIO2_P2;
const TAU_P3: f32 = 4.0 * PIO2_P3;
/// tan(pi / 8).
const TAN_PI_8: f32 = 0.414_213_57;

/// Sine and cosine of `x` (rad), returned as `(sin x, cos x)`.
///
/// Range reduction by pi/2 (Cody-Waite, three-part pi/2, all in `f32`) followed by minimax
/// polynomials on [-pi/4, pi/4].
///
/// Accuracy: max abs error <= 2e-7 for |x| <= 8 pi (measured 9.2e-8 against `f64` std over a
/// dense grid; 9.2e-8 also for |x| <= 1000, and <= 5e-7 is checked up to |x| = 6000). For |x| > 6000 the reduction is no longer exact and the
/// result, while finite with both components in [-1, 1], is progressively less accurate (an
/// `f32` that large is only known to within about 5e-4 rad anyway).
///
/// Non-finite input (NaN, +-inf) returns `(0.0, 1.0)`.
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    // Fast path for the common small angles (roll, pitch): no reduction needed, and the
    // result is bit-identical to the reduced path, which has k = 0 and r = x there.
    if x.abs() <= core::f32::consts::FRAC_PI_4 {
        return sin_cos_kernel(x);
    }
    if !x.is_finite() {
        return (0.0, 1.0);
    }
    // k = round(x * 2/pi); `as i32` saturates, so huge x cannot misbehave.
    let kf = round_half_away(x * FRAC_2_PI);
    let k = kf as i32;
    let kf = k as f32;
    let mut r = ((x - kf * PIO2_P1) - kf * PIO2_P2) - kf * PIO2_P3;
    if x.abs() > SIN_COS_EXACT_REDUCTION {
        // Keep the polynomials inside their domain whatever the reduction produced.
        r = r.clamp(-core::f32::consts::FRAC_PI_4, core::f32::consts::FRAC_PI_4);
    }
    let (s, c) = sin_cos_kernel(r);
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Round to nearest, ties away from zero, for |v| within i32 range (larger values saturate in
/// the following cast, which is harmless for the callers).
#[inline]
fn round_half_away(v: f32) -> f32 {
    let h = if v >= 0.0 { 0.5 } else { -0.5 };
    ((v + h) as i32) as f32
}

/// sin and cos on [-pi/4, pi/4] (Cephes `sinf`/`cosf` minimax coefficients).
#[inline]
fn sin_cos_kernel(r: f32) -> (f32, f32) {
    let z = r * r;
    let s = r + r * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    (s, c)
}

/// atan on [-tan(pi/8), tan(pi/8)] (Cephes `atanf` minimax coefficients).
#[inline]
fn atan_kernel(t: f32) -> f32 {
    let z = t * t;
    let p = ((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1;
    p * z * t + t
}

/// Core of atan2 for `ay = |y| >= 0`, `ax = |x| >= 0`, not both zero, both finite.
/// Returns the angle in [0, pi] for y >= 0 (`x_neg` selects the left half plane).
#[inline]
fn atan2_abs(ay: f32, ax: f32, x_neg: bool) -> f32 {
    // t in [0, 1]; the angle of (ax, ay) is atan(t) or pi/2 - atan(t).
    let swap = ay > ax;
    let t = if swap { ax / ay } else { ay / ax };
    // atan(t) = q * pi/4 + atan_kernel(u), q in {0, 1}.
    let (q, u) = if t > TAN_PI_8 {
        (1usize, (t - 1.0) / (t + 1.0))
    } else {
        (0usize, t)
    };
    let p = atan_kernel(u);
    // Angle = k * pi/4 + sgn * p with k in 0..=4, assembled with one final rounding.
    //   first quadrant, no swap: q + p
    //   first quadrant, swap:    2 - q - p
    //   second quadrant, no swap: 4 - q - p
    //   second quadrant, swap:    2 + q + p
    let (k, neg) = match (x_neg, swap) {
        (false, false) => (q, false),
        (false, true) => (2 - q, true),
        (true, false) => (4 - q, true),
        (true, true) => (2 + q, false),
    };
    let sp = if neg { -p } else { p };
    let hi = QPI_HI.get(k).copied().unwrap_or(0.0);
    let lo = QPI_LO.get(k).copied().unwrap_or(0.0);
    hi + (lo + sp)
}

/// Four-quadrant arctangent of `y / x` (rad), in [-pi, pi].
///
/// Follows the usual sign conventions: the result has the sign of `y` (including `-0.0`),
/// and `x < 0` or `x = -0.0` gives the left half plane.
///
/// Accuracy: max abs error <= 2.5e-7 rad over all quadrants and magnitudes (measured 1.9e-7
/// next to +-pi, where one `f32` ulp is 2.4e-7; 1.3e-7 where |result| <= pi/2).
///
/// Special cases: `atan2(0, 0)` (any signs) returns `0.0`; any non-finite input (NaN or
/// +-inf) returns `0.0`.
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    if !(y.is_finite() && x.is_finite()) {
        return 0.0;
    }
    let ay = y.abs();
    let ax = x.abs();
    if ay == 0.0 && ax == 0.0 {
        return 0.0;
    }
    let a = atan2_abs(ay, ax, x.is_sign_negative());
    if y.is_sign_negative() {
        -a
    } else {
        a
    }
}

/// Arctangent of `x` (rad), in [-pi/2, pi/2].
///
/// Accuracy: max abs error <= 1.5e-7 rad (measured 1.4e-7 against `f64` std).
///
/// Special cases: `+inf` returns `FRAC_PI_2`, `-inf` returns `-FRAC_PI_2`, NaN returns `0.0`.
#[inline]
pub fn atan(x: f32) -> f32 {
    if x.is_nan() {
        return 0.0;
    }
    if x.is_infinite() {
        return if x > 0.0 { FRAC_PI_2 } else { -FRAC_PI_2 };
    }
    let a = atan2_abs(x.abs(), 1.0, false);
    if x.is_sign_negative() {
        -a
    } else {
        a
    }
}

/// Square root of `x`, correctly rounded (IEEE `sqrt`).
///
/// On 32-bit ARM with the hard-float ABI (`thumbv7em-none-eabihf`, Cortex-M4F) this is the
/// single `vsqrt.f32` instruction; on `x86_64` it is SSE `sqrtss`; elsewhere `libm::sqrtf`
/// (pure `f32`).
///
/// Special cases (so that nothing non-finite leaks out): negative input, `-0.0` and NaN
/// return `0.0`; `+inf` returns `f32::MAX`.
#[inline]
pub fn sqrt(x: f32) -> f32 {
    if x.is_nan() || x <= 0.0 {
        return 0.0;
    }
    if x == f32::INFINITY {
        return f32::MAX;
    }
    sqrt_pos(x)
}

#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
#[inline]
fn sqrt_pos(x: f32) -> f32 {
    // rustc only allows the `sreg` operand class with the (double-precision) `vfp2` feature,
    // which the single-precision Cortex-M4F FPU does not have. So the operands travel in core
    // registers and the asm borrows s0 and restores it before returning, leaving every FP
    // register as it found it.
    let r: u32;
    // SAFETY: pure register arithmetic; s0 is saved to `tmp` and restored, no memory or
    // stack is touched. The hard-float ABI guarantees an FPU with VFP single precision.
    unsafe {
        core::arch::asm!(
            "vmov {tmp}, s0",
            "vmov s0, {x}",
            "vsqrt.f32 s0, s0",
            "vmov {r}, s0",
            "vmov s0, {tmp}",
            x = in(reg) x.to_bits(),
            r = lateout(reg) r,
            tmp = out(reg) _,
            options(pure, nomem, nostack, preserves_flags),
        );
    }
    f32::from_bits(r)
}

#[cfg(target_arch = "x86_64")]
#[inline]
fn sqrt_pos(x: f32) -> f32 {
    use core::arch::x86_64::{_mm_cvtss_f32, _mm_set_ss, _mm_sqrt_ss};
    // SSE is part of the x86_64 baseline. (On recent compilers these intrinsics are safe to
    // call, hence the allow.)
    #[allow(unused_unsafe)]
    // SAFETY: SSE is always available on x86_64.
    unsafe {
        _mm_cvtss_f32(_mm_sqrt_ss(_mm_set_ss(x)))
    }
}

#[cfg(not(any(
    target_arch = "x86_64",
    all(target_arch = "arm", target_abi = "eabihf")
)))]
#[inline]
fn sqrt_pos(x: f32) -> f32 {
    libm::sqrtf(x)
}

/// a - k * 2 pi with the tail of 2 pi folded into one rounding.
#[inline]
fn wrap_reduce(a: f32, k: f32) -> f32 {
    (a - k * TAU_P1) - (k * TAU_P2 + k * TAU_P3)
}

/// Wrap an angle `a` (rad) to [-pi, pi) (with pi = [`PI`], the `f32` nearest to pi).
///
/// O(1): one floor-based reduction by a three-part (Cody-Waite) 2 pi, no loops. Angles already in range are
/// returned unchanged. Max abs error (of the wrapped angle, vs exact arithmetic) <= 1.5e-7 rad
/// for |a| <= 1000 (measured 1.3e-7); for larger |a| the error grows with the `f32` spacing of
/// `a` itself, and beyond |a| ~ 1e7 (where an `f32` no longer resolves an angle) the result is
/// in range but meaningless.
///
/// Non-finite input returns `0.0`. The output is always finite and in [-PI, PI).
#[inline]
pub fn wrap_pi(a: f32) -> f32 {
    // In range (the common case) inline, the reduction out of line: inlined at a dozen sites
    // of the 1 kHz path it was 1.7 KB of the Cortex-M4F flash.
    if (-PI..PI).contains(&a) {
        return a;
    }
    wrap_pi_reduce(a)
}

/// [`wrap_pi`] of an angle out of range, or not finite.
#[cold]
#[inline(never)]
fn wrap_pi_reduce(a: f32) -> f32 {
    if !a.is_finite() {
        return 0.0;
    }
    // floor((a + PI) / TAU) by truncation to an integer (one `vcvt` each way on the Cortex-M4F;
    // `libm::floorf` inlined at each of the dozen call sites cost 1.4 KB of flash). Exact for
    // |q| < 2^31; beyond, the cast saturates and the result falls to the 0.0 below.
    let q = (a + PI) / TAU;
    let t = q as i32 as f32;
    let mut k = if t > q { t - 1.0 } else { t };
    let mut r = wrap_reduce(a, k);
    // The quotient may be off by one next to the boundaries; recompute rather than adding
    // the rounded TAU, which would cost another 1.7e-7 rad.
    if r >= PI {
        k += 1.0;
        r = wrap_reduce(a, k);
    } else if r < -PI {
        k -= 1.0;
        r = wrap_reduce(a, k);
    }
    if (-PI..PI).contains(&r) {
        r
    } else {
        // Only reachable for astronomically large |a|, where the reduction is meaningless.
        0.0
    }
}

/// `a.max(b)` for a `b` that is not NaN (a NaN `a` gives `b`, as `f32::max` does), as one
/// compare and select: `f32::max` handles a NaN on either side, which costs twice the
/// instructions on the Cortex-M4F (no `vmaxnm`).
#[inline(always)]
pub fn max(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// `a.min(b)` for a `b` that is not NaN (a NaN `a` gives `b`); see [`max`].
#[inline(always)]
pub fn min(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

const EXPONENT: u32 = 0x7f80_0000;

/// `true` if `x` is finite (not NaN, not +-inf): its exponent bits are not all ones. The same
/// answer as `f32::is_finite`, in integer instructions (a few fewer on the Cortex-M4).
#[inline(always)]
pub fn finite(x: f32) -> bool {
    x.to_bits() & EXPONENT != EXPONENT
}

/// Bit 31 set exactly when `x` is not finite: its exponent field plus one exponent step
/// carries into the sign bit only from the all-ones exponent (no compare, no flag: an AND
/// and an ADD, which an OR can gather over many values).
#[inline(always)]
const fn nonfinite_bit31(x: f32) -> u32 {
    (x.to_bits() & EXPONENT) + (1 << 23)
}

/// `true` if every element of `v` is finite (branch-free over the slice).
#[inline(always)]
pub fn all_finite(v: &[f32]) -> bool {
    let mut bad = 0u32;
    for x in v {
        bad |= nonfinite_bit31(*x);
    }
    bad >> 31 == 0
}

/// Bit `j` set where `v[j]` is finite (`v.len() <= 16`; later elements are ignored).
#[inline(always)]
pub fn finite_mask(v: &[f32]) -> u16 {
    let mut m = 0u16;
    for (j, x) in v.iter().take(16).enumerate() {
        m |= ((x.to_bits() & EXPONENT != EXPONENT) as u16) << j;
    }
    m
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::println;

    #[test]
    fn finite_agrees_with_std() {
        let specials = [
            0.0f32,
            -0.0,
            1.0,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE,
            f32::MIN_POSITIVE / 2.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            f32::from_bits(0x7f80_0001),
            f32::from_bits(0xff80_0000),
            f32::from_bits(0x7f7f_ffff),
        ];
        for x in specials {
            assert_eq!(finite(x), x.is_finite(), "{x:?}");
        }
        for bits in (0..=u32::MAX).step_by(65_537) {
            let x = f32::from_bits(bits);
            assert_eq!(finite(x), x.is_finite(), "{bits:#x}");
        }
        assert!(all_finite(&[1.0, 2.0, -3.0]));
        assert!(!all_finite(&[1.0, f32::NAN, -3.0]));
        assert_eq!(finite_mask(&[1.0, f32::INFINITY, 2.0]), 0b101);
    }

    #[test]
    fn all_finite_by_the_carry_is_every_is_finite() {
        // The carry of the exponent field into bit 31 against `is_finite`, one value at a
        // time over the specials, every exponent at both signs and a sweep of the bit
        // patterns, then over slices that mix them (the OR of many carries).
        let mut xs: std::vec::Vec<f32> = [
            0.0f32,
            -0.0,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE / 2.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::from_bits(0x7f80_0001),
            f32::from_bits(0xffff_ffff),
            f32::from_bits(0x7f7f_ffff),
            f32::from_bits(0xff7f_ffff),
        ]
        .into();
        for e in 0..=255u32 {
            for sign in [0, 1u32 << 31] {
                xs.push(f32::from_bits(sign | (e << 23) | 0x0040_0001));
                xs.push(f32::from_bits(sign | (e << 23)));
            }
        }
        xs.extend((0..=u32::MAX).step_by(4_099_997).map(f32::from_bits));
        for &x in &xs {
            assert_eq!(all_finite(&[x]), x.is_finite(), "{:#x}", x.to_bits());
        }
        let mut state = 0x9E37_79B9u32;
        for n in 0..=16 {
            for _ in 0..2_000 {
                let v: std::vec::Vec<f32> = (0..n)
                    .map(|_| {
                        state ^= state << 13;
                        state ^= state >> 17;
                        state ^= state << 5;
                        xs[state as usize % xs.len()]
                    })
                    .collect();
                assert_eq!(all_finite(&v), v.iter().all(|x| x.is_finite()), "{v:?}");
            }
        }
    }

    /// Max abs error of `f` against `g` over `n + 1` evenly spaced f32 points in [lo, hi].
    fn grid_err(lo: f64, hi: f64, n: usize, mut err: impl FnMut(f32) -> f64) -> (f64, f32) {
        let mut worst = 0.0f64;
        let mut at = 0.0f32;
        for i in 0..=n {
            let x = (lo + (hi - lo) * (i as f64) / (n as f64)) as f32;
            let e = err(x);
            assert!(e.is_finite(), "non-finite error at {x}");
            if e > worst {
                worst = e;
                at = x;
            }
        }
        (worst, at)
    }

    fn sc_err(x: f32) -> f64 {
        let (s, c) = sin_cos(x);
        let xd = x as f64;
        ((s as f64) - xd.sin())
            .abs()
            .max(((c as f64) - xd.cos()).abs())
    }

    #[test]
    fn sin_cos_error_8pi() {
        let r = 8.0 * core::f64::consts::PI;
        let (e, at) = grid_err(-r, r, 4_000_000, sc_err);
        println!("sin_cos max abs err |x|<=8pi: {e:.3e} at {at}");
        assert!(e <= 2e-7, "{e} at {at}");
    }

    #[test]
    fn sin_cos_error_near_zero_and_quadrants() {
        let (e, _) = grid_err(-1.0, 1.0, 1_000_000, sc_err);
        assert!(e <= 2e-7);
        // Points right at the quadrant boundaries.
        for k in -64..=64 {
            let b = (k as f64) * core::f64::consts::FRAC_PI_4;
            for d in [-1e-6, 0.0, 1e-6] {
                assert!(sc_err((b + d) as f32) <= 2e-7, "k={k}");
            }
        }
    }

    #[test]
    fn sin_cos_error_wide() {
        let (e, at) = grid_err(-1000.0, 1000.0, 4_000_000, sc_err);
        println!("sin_cos max abs err |x|<=1000: {e:.3e} at {at}");
        assert!(e <= 2e-7, "{e} at {at}");
    }

    #[test]
    fn sin_cos_huge_and_nonfinite() {
        for x in [
            1e4f32,
            -1e4,
            1e5,
            1e7,
            -1e9,
            3e9,
            1e20,
            -1e30,
            f32::MAX,
            f32::MIN,
        ] {
            let (s, c) = sin_cos(x);
            assert!(s.is_finite() && c.is_finite());
            assert!(s.abs() <= 1.0 + 1e-6 && c.abs() <= 1.0 + 1e-6);
            assert!((s * s + c * c - 1.0).abs() < 1e-5);
        }
        // Up to the exact-reduction limit the values stay accurate.
        let (e, _) = grid_err(-6000.0, 6000.0, 2_000_000, sc_err);
        assert!(e <= 5e-7, "{e}");
        assert_eq!(sin_cos(f32::NAN), (0.0, 1.0));
        assert_eq!(sin_cos(f32::INFINITY), (0.0, 1.0));
        assert_eq!(sin_cos(f32::NEG_INFINITY), (0.0, 1.0));
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let tiny = f32::from_bits(1);
        assert_eq!(sin_cos(tiny).0, tiny);
    }

    fn a2_err(y: f32, x: f32) -> f64 {
        let r = atan2(y, x) as f64;
        let e = (y as f64).atan2(x as f64);
        (r - e).abs()
    }

    #[test]
    fn atan2_error_all_quadrants() {
        let mut worst = 0.0f64;
        let mut worst_inner = 0.0f64;
        let n = 2_000_000;
        for i in 0..n {
            // Dense in angle, several radii.
            let th = -core::f64::consts::PI + 2.0 * core::f64::consts::PI * (i as f64) / (n as f64);
            for rad in [1e-30f64, 1e-3, 1.0, 7.3, 1e6, 1e30] {
                let y = (rad * th.sin()) as f32;
                let x = (rad * th.cos()) as f32;
                let e = a2_err(y, x);
                worst = worst.max(e);
                if (y as f64).atan2(x as f64).abs() <= core::f64::consts::FRAC_PI_2 {
                    worst_inner = worst_inner.max(e);
                }
            }
        }
        println!("atan2 max abs err: {worst:.3e} (|result|<=pi/2: {worst_inner:.3e})");
        assert!(worst <= 2.5e-7, "{worst}");
    }

    #[test]
    fn atan2_extreme_ratios_and_specials() {
        let vals = [
            0.0f32,
            -0.0,
            f32::from_bits(1),
            -f32::from_bits(1),
            1e-38,
            1e-20,
            1e-7,
            0.5,
            1.0,
            -1.0,
            3.0,
            1e7,
            1e20,
            -1e20,
            f32::MAX,
            f32::MIN,
        ];
        for &y in &vals {
            for &x in &vals {
                let r = atan2(y, x);
                assert!(r.is_finite());
                if y == 0.0 && x == 0.0 {
                    assert_eq!(r, 0.0);
                } else {
                    assert!(a2_err(y, x) <= 2.5e-7, "y={y} x={x} r={r}");
                }
            }
        }
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(atan2(bad, 1.0), 0.0);
            assert_eq!(atan2(1.0, bad), 0.0);
            assert_eq!(atan2(bad, bad), 0.0);
        }
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert_eq!(atan2(-0.0, -0.0), 0.0);
        assert_eq!(atan2(0.0, 1.0), 0.0);
        assert!((atan2(0.0, -1.0) - PI).abs() < 1e-7);
        assert!((atan2(-0.0, -1.0) + PI).abs() < 1e-7);
        assert!((atan2(1.0, 0.0) - FRAC_PI_2).abs() < 1e-7);
        assert!((atan2(-1.0, 0.0) + FRAC_PI_2).abs() < 1e-7);
    }

    #[test]
    fn atan_error() {
        let (e1, _) = grid_err(-4.0, 4.0, 2_000_000, |x| {
            ((atan(x) as f64) - (x as f64).atan()).abs()
        });
        let (e2, _) = grid_err(-1e6, 1e6, 2_000_000, |x| {
            ((atan(x) as f64) - (x as f64).atan()).abs()
        });
        println!("atan max abs err: {:.3e}", e1.max(e2));
        assert!(e1.max(e2) <= 1.5e-7);
        assert_eq!(atan(f32::NAN), 0.0);
        assert_eq!(atan(f32::INFINITY), FRAC_PI_2);
        assert_eq!(atan(f32::NEG_INFINITY), -FRAC_PI_2);
        assert_eq!(atan(0.0), 0.0);
    }

    #[test]
    fn sqrt_matches_correctly_rounded() {
        let mut bits = 1u32;
        // Sweep positive floats geometrically (every 997th bit pattern up to +inf).
        while bits < 0x7f80_0000 {
            let x = f32::from_bits(bits);
            let want = ((x as f64).sqrt()) as f32;
            assert_eq!(sqrt(x), want, "x={x}");
            bits += 997;
        }
        assert_eq!(sqrt(4.0), 2.0);
        assert_eq!(sqrt(0.0), 0.0);
        assert_eq!(sqrt(-0.0), 0.0);
        assert_eq!(sqrt(-1.0), 0.0);
        assert_eq!(sqrt(f32::NAN), 0.0);
        assert_eq!(sqrt(f32::NEG_INFINITY), 0.0);
        assert_eq!(sqrt(f32::INFINITY), f32::MAX);
        assert_eq!(sqrt(f32::MAX), (f32::MAX as f64).sqrt() as f32);
    }

    fn wrap_err(a: f32) -> f64 {
        let w = wrap_pi(a);
        assert!((-PI..PI).contains(&w), "a={a} w={w}");
        let tau = 2.0 * core::f64::consts::PI;
        // Distance between w and a on the circle, computed in f64.
        let d = ((w as f64) - (a as f64)).rem_euclid(tau);
        d.min(tau - d)
    }

    #[test]
    fn wrap_pi_error_and_range() {
        let (e, at) = grid_err(-1000.0, 1000.0, 4_000_000, wrap_err);
        println!("wrap_pi max abs err |a|<=1000: {e:.3e} at {at}");
        assert!(e <= 1.5e-7, "{e} at {at}");
        for a in [
            -PI,
            PI,
            -TAU,
            TAU,
            3.0 * PI,
            -3.0 * PI,
            1e-30,
            -1e-30,
            0.0,
            -0.0,
        ] {
            let _ = wrap_err(a);
        }
        // PI (the f32) is pi + 8.7e-8, so PI - 2 pi rounds to the f32 just above -PI.
        assert_eq!(wrap_pi(PI), -3.141_592_5);
        assert_eq!(wrap_pi(-PI), -PI);
        assert_eq!(wrap_pi(1.0), 1.0);
        assert_eq!(wrap_pi(-3.0), -3.0);
        for a in [1e8f32, -1e8, 1e20, -1e30, f32::MAX, f32::MIN] {
            let w = wrap_pi(a);
            assert!((-PI..PI).contains(&w));
        }
        assert_eq!(wrap_pi(f32::NAN), 0.0);
        assert_eq!(wrap_pi(f32::INFINITY), 0.0);
        assert_eq!(wrap_pi(f32::NEG_INFINITY), 0.0);
    }

    #[test]
    fn max_min_are_f32_max_min_for_a_non_nan_second_operand() {
        let v = [
            -2.5f32,
            -1.0e-30,
            0.0,
            1.0,
            3.0e38,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for &b in &v {
            for &a in v.iter().chain([f32::NAN].iter()) {
                assert_eq!(max(a, b).to_bits(), a.max(b).to_bits(), "max({a}, {b})");
                assert_eq!(min(a, b).to_bits(), a.min(b).to_bits(), "min({a}, {b})");
            }
        }
    }

    #[test]
    fn finite3() {
        // (Formerly of `is_finite3`, which duplicated `all_finite`.)
        assert!(all_finite(&[0.0, -1.0, 1e30]));
        assert!(!all_finite(&[0.0, f32::NAN, 1.0]));
        assert!(!all_finite(&[0.0, 1.0, f32::INFINITY]));
        assert!(!all_finite(&[f32::NEG_INFINITY, 1.0, 1.0]));
    }

    #[test]
    fn constants() {
        assert_eq!(PI, core::f32::consts::PI);
        assert_eq!(TAU, 2.0 * PI);
        assert_eq!(FRAC_PI_2, PI / 2.0);
        for k in 0..5 {
            let exact = (k as f64) * core::f64::consts::FRAC_PI_4;
            let got = (QPI_HI[k] as f64) + (QPI_LO[k] as f64);
            assert!((got - exact).abs() < 1e-14, "k={k}");
        }
        let tau = (TAU as f64) + (TAU_LO as f64);
        assert!((tau - 2.0 * core::f64::consts::PI).abs() < 1e-14);
        let tau3 = (TAU_P1 as f64) + (TAU_P2 as f64) + (TAU_P3 as f64);
        assert!((tau3 - 2.0 * core::f64::consts::PI).abs() < 1e-14);
    }
}
