//! When a thrust direction gives an attitude at all: the boundaries of `valid` (what the
//! recovery and the guard's cross-check act on), each tried just inside and just outside.

use attitude_recover::{
    attitude_from_thrust, attitude_from_thrust_sc, MAX_TILT, MIN_THRUST_NORM, YAW_SC_TOLERANCE,
};

/// The thrust (NED, magnitude `n`) of a vehicle tilted by `tilt` rad toward north, yaw 0.
fn tilted(tilt: f64, n: f64) -> [f32; 3] {
    [(n * tilt.sin()) as f32, 0.0, (-n * tilt.cos()) as f32]
}

#[test]
fn valid_up_to_the_maximum_tilt_only() {
    let max = MAX_TILT as f64;
    for n in [1e-3, 9.8, 1e6] {
        let r = attitude_from_thrust(tilted(max - 1e-3, n), 0.0);
        assert!(r.valid, "{n}");
        // Nose down to push north: pitch = -tilt.
        assert!(
            (r.pitch as f64 + (max - 1e-3)).abs() < 1e-4,
            "{n}: {}",
            r.pitch
        );
        assert!(r.roll.abs() < 1e-5);
        assert!(
            !attitude_from_thrust(tilted(max + 1e-3, n), 0.0).valid,
            "{n}"
        );
    }
    // Sideways, at any heading: the same boundary.
    for yaw in [0.0f32, 0.7, -2.0, 3.0] {
        let t = tilted(max - 1e-3, 9.8);
        let (s, c) = yaw.sin_cos();
        // Rotate the northward tilt by the yaw: still max - 1e-3 from the vertical.
        let ty = [c * t[0], s * t[0], t[2]];
        let r = attitude_from_thrust(ty, yaw);
        assert!(r.valid, "{yaw}");
        // The same attitude relative to the heading: nose down by the tilt, no roll.
        assert!((r.pitch as f64 + (max - 1e-3)).abs() < 1e-4, "{yaw}: {r:?}");
        assert!(r.roll.abs() < 1e-4, "{yaw}: {r:?}");
        // Tilted to the right of the heading instead: a roll to the right, no pitch.
        let right = [-s * 2.0, c * 2.0, -9.8];
        let r = attitude_from_thrust(right, yaw);
        assert!(
            (r.roll - (2.0f32 / 9.8).atan()).abs() < 1e-5,
            "{yaw}: {r:?}"
        );
        assert!(r.pitch.abs() < 1e-5, "{yaw}: {r:?}");
        let t = tilted(max + 1e-3, 9.8);
        assert!(!attitude_from_thrust([c * t[0], s * t[0], t[2]], yaw).valid);
    }
    // Horizontal and downward thrust: never.
    assert!(!attitude_from_thrust([9.8, 0.0, 0.0], 0.0).valid);
    assert!(!attitude_from_thrust([0.0, 0.0, 9.8], 0.0).valid);
    assert!(!attitude_from_thrust([1.0, 1.0, 0.1], 0.0).valid);
}

#[test]
fn valid_above_the_minimum_thrust_only() {
    let m = MIN_THRUST_NORM;
    for (t, valid) in [
        ([0.0, 0.0, -1.01 * m], true),
        // Exactly the minimum is not below it.
        ([0.0, 0.0, -m], true),
        ([0.0, 0.0, -0.99 * m], false),
        // The norm, not the largest component: |(0.6, 0, 0.79)| = 0.994, |(0.6, 0, 0.81)| = 1.008.
        ([0.6 * m, 0.0, -0.79 * m], false),
        ([0.6 * m, 0.0, -0.81 * m], true),
        ([0.0, 0.0, -0.3 * m], false),
        ([0.0, 0.0, 0.0], false),
        ([0.0, 0.0, -f32::MIN_POSITIVE], false),
        ([0.0, 0.0, -f32::MAX], true),
    ] {
        assert_eq!(attitude_from_thrust(t, 0.0).valid, valid, "{t:?}");
    }
}

#[test]
fn sine_and_cosine_must_be_of_one_angle() {
    let t = [1.0, -0.5, -9.8];
    let tol = YAW_SC_TOLERANCE;
    let (s, c) = 0.3f32.sin_cos();
    assert!(attitude_from_thrust_sc(t, s, c).valid);
    for k in [0.5, 0.9] {
        let f = (1.0 + k * tol).sqrt();
        assert!(attitude_from_thrust_sc(t, s * f, c * f).valid, "{k}");
        let f = (1.0 - k * tol).sqrt();
        assert!(attitude_from_thrust_sc(t, s * f, c * f).valid, "{k}");
    }
    for k in [1.1, 2.0] {
        let f = (1.0 + k * tol).sqrt();
        assert!(!attitude_from_thrust_sc(t, s * f, c * f).valid, "{k}");
        let f = (1.0 - k * tol).sqrt();
        assert!(!attitude_from_thrust_sc(t, s * f, c * f).valid, "{k}");
    }
    assert!(!attitude_from_thrust_sc(t, f32::NAN, c).valid);
    assert!(!attitude_from_thrust(t, f32::INFINITY).valid);
    assert!(!attitude_from_thrust([f32::NAN, 0.0, -9.8], 0.0).valid);
}

#[test]
fn a_level_attitude_is_positive_zero() {
    // Negative-zero components (e.g. -0.0 from a negated zero acceleration) give +0, not -0:
    // downstream sign tests and logs see a level vehicle as level.
    for t in [
        [-0.0, -0.0, -9.8],
        [0.0, -0.0, -9.8],
        [-0.0, 0.0, -1.0],
        [0.0, 0.0, -9.8],
    ] {
        for yaw in [0.0f32, -0.0] {
            let r = attitude_from_thrust(t, yaw);
            assert!(r.valid);
            assert_eq!(r.roll.to_bits(), 0, "{t:?} {yaw}: roll {}", r.roll);
            assert_eq!(r.pitch.to_bits(), 0, "{t:?} {yaw}: pitch {}", r.pitch);
        }
    }
}
