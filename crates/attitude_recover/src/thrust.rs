//! Roll and pitch from the thrust direction and yaw (the paper's eq. 7-9, rederived in NED).

use fmath::{all_finite, atan2, sin_cos, sqrt};

/// Smallest accepted thrust-vector norm for [`attitude_from_thrust`] (absolute, in the units
/// of the caller's vector; the functions accept a direction of any magnitude). Shorter
/// vectors give an invalid result. [`crate::AttitudeRecovery`] applies its own physical floor
/// (`min_specific_force`, m/s^2) before calling.
pub const MIN_THRUST_NORM: f32 = 1e-6;

/// Largest accepted tilt (rad): the angle between the body z axis and world down, 89 deg.
///
/// The recovery assumes |roll|, |pitch| < 90 deg, as the paper does; a thrust vector that is
/// horizontal or points down (tilt >= 90 deg) is not representable that way, and close to
/// 90 deg the angles become ill conditioned. Tilts at or beyond this limit give an invalid
/// result.
pub const MAX_TILT: f32 = 1.553_343;

/// `cos(MAX_TILT)` (dimensionless).
pub const COS_MAX_TILT: f32 = 0.017_452_406;

/// Tolerance on `sin_yaw^2 + cos_yaw^2 - 1` accepted by [`attitude_from_thrust_sc`].
pub const YAW_SC_TOLERANCE: f32 = 1e-3;

/// Recovered roll and pitch.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Recovered {
    /// Roll `phi` (rad), ZYX Euler, positive = right side down; in (-pi/2, pi/2).
    /// `0.0` when `valid` is false.
    pub roll: f32,
    /// Pitch `theta` (rad), ZYX Euler, positive = nose up; in (-pi/2, pi/2).
    /// `0.0` when `valid` is false.
    pub pitch: f32,
    /// `false` if the input was unusable (non-finite, too short, or tilt >= [`MAX_TILT`]).
    pub valid: bool,
}

const INVALID: Recovered = Recovered {
    roll: 0.0,
    pitch: 0.0,
    valid: false,
};

/// Roll and pitch (rad) of a multirotor from the direction of its thrust force and its yaw.
///
/// - `thrust_ned`: the thrust force direction in the world NED frame, any positive magnitude
///   (hover is `[0, 0, -1]`). From `m a = T + m g`, pass the specific force `a - g` (m/s^2) with
///   `a` the world acceleration and `g = [0, 0, +9.80665]` m/s^2.
/// - `yaw`: heading `psi` (rad), ZYX Euler, from north towards east.
///
/// Conventions: `R = Rz(yaw) Ry(pitch) Rx(roll)` maps body FRD to world NED and the thrust
/// acts along body `-z`, so the result satisfies `R(roll, pitch, yaw) [0, 0, -1] =
/// thrust_ned / |thrust_ned|`.
///
/// Invalid (`valid == false`, roll = pitch = 0) when any input is non-finite, when
/// `|thrust_ned| < MIN_THRUST_NORM`, or when the tilt is `>= MAX_TILT` (thrust horizontal or
/// pointing down). Never panics, never returns NaN. Costs one [`fmath::sin_cos`], one sqrt and
/// two atan2.
///
/// ```
/// use attitude_recover::attitude_from_thrust;
/// // Hovering: thrust straight up (NED -z), any heading.
/// let r = attitude_from_thrust([0.0, 0.0, -1.0], 1.2);
/// assert!(r.valid);
/// assert!(r.roll.abs() < 1e-6 && r.pitch.abs() < 1e-6);
/// // Accelerating north at 2 m/s^2 while facing north: nose down.
/// let r = attitude_from_thrust([2.0, 0.0, -9.80665], 0.0);
/// assert!(r.valid && r.pitch < -0.19 && r.pitch > -0.21);
/// ```
#[inline]
pub fn attitude_from_thrust(thrust_ned: [f32; 3], yaw: f32) -> Recovered {
    if !yaw.is_finite() {
        return INVALID;
    }
    let (s, c) = sin_cos(yaw);
    attitude_from_thrust_sc(thrust_ned, s, c)
}

/// As [`attitude_from_thrust`], for callers that already have `sin(yaw)` and `cos(yaw)`
/// (dimensionless; yaw in the NED/ZYX convention).
///
/// Additionally invalid if `sin_yaw^2 + cos_yaw^2` differs from 1 by more than
/// [`YAW_SC_TOLERANCE`].
#[inline]
pub fn attitude_from_thrust_sc(thrust_ned: [f32; 3], sin_yaw: f32, cos_yaw: f32) -> Recovered {
    if !(all_finite(&thrust_ned) && sin_yaw.is_finite() && cos_yaw.is_finite()) {
        return INVALID;
    }
    // (Inputs are finite here, so this cannot be NaN.)
    if (sin_yaw * sin_yaw + cos_yaw * cos_yaw - 1.0).abs() > YAW_SC_TOLERANCE {
        return INVALID;
    }
    let [t1, t2, t3] = thrust_ned;
    // Scale by the largest component so that nothing overflows or underflows; every angle
    // below is scale invariant.
    let m = t1.abs().max(t2.abs()).max(t3.abs());
    // |t| <= sqrt(3) m, so m < MIN/2 certainly means |t| < MIN (and keeps 1/m finite).
    if m < 0.5 * MIN_THRUST_NORM {
        return INVALID;
    }
    let inv_m = 1.0 / m;
    let (u1, u2, u3) = (t1 * inv_m, t2 * inv_m, t3 * inv_m);
    // |u|^2 is in [1, 3]; |t|^2 = m^2 |u|^2 (m^2 may overflow to +inf, which correctly passes).
    let nu2 = u1 * u1 + u2 * u2 + u3 * u3;
    if m * m * nu2 < MIN_THRUST_NORM * MIN_THRUST_NORM {
        return INVALID;
    }
    // Body z axis in the world frame, up to the positive factor 1/|u|: d = R e3 = -t/|t|.
    let (d1, d2, d3) = (-u1, -u2, -u3);
    // cos(tilt) = d3 / |d| must exceed cos(MAX_TILT).
    if !(d3 > 0.0 && d3 * d3 > COS_MAX_TILT * COS_MAX_TILT * nu2) {
        return INVALID;
    }
    // Remove the yaw: Rz(-yaw) d = [s_theta c_phi, -s_phi, c_theta c_phi] (times 1/|u|).
    let e1 = cos_yaw * d1 + sin_yaw * d2;
    let e2 = -sin_yaw * d1 + cos_yaw * d2;
    let roll = atan2(-e2, sqrt(e1 * e1 + d3 * d3));
    let pitch = atan2(e1, d3);
    // `+ 0.0` turns a negative zero (from `-0.0` components) into +0.
    Recovered {
        roll: roll + 0.0,
        pitch: pitch + 0.0,
        valid: true,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    extern crate std;
    use super::*;

    /// R = Rz(psi) Ry(theta) Rx(phi), computed in f64, as rows.
    pub(crate) fn rot(phi: f64, theta: f64, psi: f64) -> [[f64; 3]; 3] {
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = psi.sin_cos();
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    }

    /// R [0, 0, -k].
    fn thrust_of(phi: f64, theta: f64, psi: f64, k: f64) -> [f32; 3] {
        let r = rot(phi, theta, psi);
        [
            (-k * r[0][2]) as f32,
            (-k * r[1][2]) as f32,
            (-k * r[2][2]) as f32,
        ]
    }

    #[test]
    fn round_trip_dense_grid() {
        let lim = 80f64.to_radians();
        let n_ang = 41;
        let n_yaw = 73;
        let mut worst = 0.0f64;
        for iy in 0..=n_yaw {
            let psi =
                -core::f64::consts::PI + 2.0 * core::f64::consts::PI * (iy as f64) / (n_yaw as f64);
            for ir in 0..=n_ang {
                let phi = -lim + 2.0 * lim * (ir as f64) / (n_ang as f64);
                for ip in 0..=n_ang {
                    let theta = -lim + 2.0 * lim * (ip as f64) / (n_ang as f64);
                    for k in [1e-3, 1.0, 9.80665, 1e4] {
                        let t = thrust_of(phi, theta, psi, k);
                        let r = attitude_from_thrust(t, psi as f32);
                        assert!(r.valid, "phi={phi} theta={theta} psi={psi}");
                        let e = ((r.roll as f64) - phi)
                            .abs()
                            .max(((r.pitch as f64) - theta).abs());
                        worst = worst.max(e);
                        // The _sc variant agrees exactly with the same sin/cos.
                        let (s, c) = sin_cos(psi as f32);
                        assert_eq!(attitude_from_thrust_sc(t, s, c), r);
                    }
                }
            }
        }
        std::println!("round-trip max error: {worst:.3e} rad");
        assert!(worst < 1e-4, "{worst}");
    }

    #[test]
    fn signs_match_conventions() {
        // Nose up (positive pitch) tilts the thrust backwards (south, -x) when facing north.
        let t = thrust_of(0.0, 0.2, 0.0, 1.0);
        assert!(t[0] < 0.0);
        let r = attitude_from_thrust(t, 0.0);
        assert!((r.pitch - 0.2).abs() < 1e-6 && r.roll.abs() < 1e-6);
        // Right side down (positive roll) tilts the thrust to the right (east, +y).
        let t = thrust_of(0.2, 0.0, 0.0, 1.0);
        assert!(t[1] > 0.0);
        let r = attitude_from_thrust(t, 0.0);
        assert!((r.roll - 0.2).abs() < 1e-6 && r.pitch.abs() < 1e-6);
        // Facing east, an eastward thrust component is nose down.
        let r = attitude_from_thrust([0.0, 1.0, -5.0], core::f32::consts::FRAC_PI_2);
        assert!(r.pitch < -0.19 && r.roll.abs() < 1e-6);
    }

    #[test]
    fn hover_any_yaw() {
        for i in -100..=100 {
            let yaw = (i as f32) * 0.0314159;
            for k in [1e-5f32, 1.0, 9.80665, 1e20] {
                let r = attitude_from_thrust([0.0, 0.0, -k], yaw);
                assert!(r.valid);
                assert_eq!(r.roll, 0.0);
                assert_eq!(r.pitch, 0.0);
            }
        }
    }

    fn assert_invalid(r: Recovered) {
        assert!(!r.valid);
        assert_eq!(r.roll, 0.0);
        assert_eq!(r.pitch, 0.0);
    }

    #[test]
    fn degenerate_inputs() {
        assert_invalid(attitude_from_thrust([0.0, 0.0, 0.0], 0.0));
        assert_invalid(attitude_from_thrust([-0.0, 0.0, -0.0], 0.3));
        assert_invalid(attitude_from_thrust([0.0, 0.0, -1e-7], 0.0));
        assert_invalid(attitude_from_thrust([1e-40, 0.0, -1e-40], 0.0));
        assert_invalid(attitude_from_thrust([0.0, 0.0, -f32::from_bits(1)], 0.0));
        assert_invalid(attitude_from_thrust([0.0, 0.0, 1.0], 0.0));
        assert_invalid(attitude_from_thrust([0.0, 0.0, 9.8], 2.0));
        assert_invalid(attitude_from_thrust([1.0, 0.0, 0.0], 0.0));
        assert_invalid(attitude_from_thrust([0.0, -1.0, 0.0], 1.0));
        assert_invalid(attitude_from_thrust([1.0, 1.0, -0.0], 1.0));
        // Just beyond MAX_TILT; just inside is valid.
        let beyond = 89.2f64.to_radians();
        assert_invalid(attitude_from_thrust(thrust_of(0.0, beyond, 0.0, 1.0), 0.0));
        let inside = 88.8f64.to_radians();
        let r = attitude_from_thrust(thrust_of(inside, 0.0, 0.5, 1.0), 0.5);
        assert!(r.valid && ((r.roll as f64) - inside).abs() < 1e-3);
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_invalid(attitude_from_thrust([bad, 0.0, -1.0], 0.0));
            assert_invalid(attitude_from_thrust([0.0, bad, -1.0], 0.0));
            assert_invalid(attitude_from_thrust([0.0, 0.0, bad], 0.0));
            assert_invalid(attitude_from_thrust([0.0, 0.0, -1.0], bad));
            assert_invalid(attitude_from_thrust_sc([0.0, 0.0, -1.0], bad, 1.0));
            assert_invalid(attitude_from_thrust_sc([0.0, 0.0, -1.0], 0.0, bad));
        }
        // sin/cos that are not a unit pair.
        assert_invalid(attitude_from_thrust_sc([0.1, 0.0, -1.0], 0.0, 0.0));
        assert_invalid(attitude_from_thrust_sc([0.1, 0.0, -1.0], 2.0, 0.0));
        // Huge but finite components work.
        let r = attitude_from_thrust([f32::MAX, 0.0, -f32::MAX], 0.0);
        assert!(r.valid && (r.pitch + core::f32::consts::FRAC_PI_4).abs() < 1e-6);
        let r = attitude_from_thrust([f32::MAX, f32::MAX, -f32::MAX], 0.0);
        assert!(r.valid && r.roll.is_finite() && r.pitch.is_finite());
    }

    #[test]
    fn constants_consistent() {
        let mt = (MAX_TILT as f64).to_degrees();
        assert!((mt - 89.0).abs() < 1e-5);
        assert!(((MAX_TILT as f64).cos() - (COS_MAX_TILT as f64)).abs() < 1e-7);
    }
}
