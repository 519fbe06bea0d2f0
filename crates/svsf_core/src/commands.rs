//! The motor commands the model takes: one rule for the estimator (`Svsf::step_dt`) and the
//! recovery's observer (`imuguard_core::RecoveryCore`).
//!
//! Commands are normalised, in `[0, 1]`, PX4 order. A finite command outside the range is
//! clamped, a non-finite one holds the rotor state it would have driven, and either is
//! reported. (The range test first, NaN failing it: two comparisons a motor in the usual
//! case; a clamp of every entry cost the recovering tick 90 instructions more on the M4.)

use crate::Motors;

/// The first `count` commands of `u_prev` as the model takes them, the others (never read)
/// and the non-finite ones holding `held`'s entries; and whether any was out of range or not
/// finite.
#[inline]
pub fn accept(held: &Motors, u_prev: &Motors, count: usize) -> (Motors, bool) {
    let mut u = *held;
    let mut faulted = false;
    for (ui, &v) in u.iter_mut().zip(u_prev.iter()).take(count) {
        if in_unit_range(v) {
            *ui = v;
        } else {
            faulted = true;
            if v.is_finite() {
                *ui = v.clamp(0.0, 1.0);
            }
        }
    }
    (u, faulted)
}

/// `0 <= v <= 1` (NaN is not), on the bits: a positive float's bits order as its value
/// (+0.0 is 0, 1.0 is `0x3F80_0000`), and of the negative ones only -0.0 is in the range.
/// (Integer compares: no float compare and status move per motor on the Cortex-M4F.)
#[inline(always)]
fn in_unit_range(v: f32) -> bool {
    let b = v.to_bits();
    b <= 0x3F80_0000 || b == 0x8000_0000
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_range_test_on_the_bits_is_the_float_comparison() {
        let edges = [
            0.0f32,
            -0.0,
            1.0,
            f32::from_bits(0x3F80_0001),
            f32::from_bits(0x3F7F_FFFF),
            f32::MIN_POSITIVE,
            f32::from_bits(1),
            -f32::from_bits(1),
            -1.0,
            2.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            f32::MAX,
            f32::MIN,
        ];
        for v in edges {
            assert_eq!(in_unit_range(v), (0.0..=1.0).contains(&v), "{v:e}");
        }
        // And over a sweep of bit patterns of every sign and exponent.
        let mut b = 0u32;
        for _ in 0..200_000 {
            b = b.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let v = f32::from_bits(b);
            assert_eq!(in_unit_range(v), (0.0..=1.0).contains(&v), "{b:#x}");
        }
    }

    #[test]
    fn commands_are_clamped_held_when_not_finite_and_reported() {
        let held = [0.5, 0.5, 0.5, 0.5, 0.7, 0.7, 0.7, 0.7];
        let ok = [0.0, 1.0, 0.25, -0.0, 9.0, 9.0, 9.0, 9.0];
        assert_eq!(
            accept(&held, &ok, 4),
            ([0.0, 1.0, 0.25, -0.0, 0.7, 0.7, 0.7, 0.7], false)
        );
        let bad = [1.5, -0.5, f32::NAN, f32::INFINITY, 0.1, 0.1, 0.1, 0.1];
        assert_eq!(
            accept(&held, &bad, 4),
            ([1.0, 0.0, 0.5, 0.5, 0.7, 0.7, 0.7, 0.7], true)
        );
        for (k, v) in [
            (0, 1.5f32),
            (1, -0.1),
            (2, f32::NAN),
            (3, f32::NEG_INFINITY),
        ] {
            let mut u = [0.5; 8];
            u[k] = v;
            assert!(accept(&held, &u, 4).1, "entry {k} = {v} is reported");
            assert!(!accept(&held, &u, k).1, "past the count it is not read");
        }
    }
}
