//! The stateful pipeline [`AttitudeRecovery`]: position samples in, roll and pitch out (fit ->
//! thrust direction -> attitude). Not to be confused with `imuguard_core::recovery`, the
//! flight recovery that builds the controller's feedback on top of this pipeline.

use crate::RecoverError;
use crate::{attitude_from_thrust_sc, AccelEstimate, AccelFit, AccelFitConfig, PushStatus};
use fmath::sin_cos;

/// Standard gravity (m/s^2).
pub const STANDARD_GRAVITY: f32 = 9.806_65;

/// Configuration of [`AttitudeRecovery`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeRecoveryConfig {
    /// The acceleration fit (window length in samples, maximum span in s).
    pub fit: AccelFitConfig,
    /// Magnitude of gravity (m/s^2), acting along world NED +z. Finite and > 0.
    pub gravity: f32,
    /// Smallest specific force `|a - g|` (m/s^2) for which the thrust direction is trusted;
    /// below it (near free fall, thrust close to zero) the result is invalid. Finite and >= 0.
    pub min_specific_force: f32,
}

impl Default for AttitudeRecoveryConfig {
    /// Window 7 samples, max span 0.5 s, gravity 9.80665 m/s^2, min specific force 2 m/s^2.
    fn default() -> Self {
        Self {
            fit: AccelFitConfig::default(),
            gravity: STANDARD_GRAVITY,
            min_specific_force: 2.0,
        }
    }
}

/// Recovered roll and pitch with the time they refer to.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct RecoveredAt {
    /// Roll `phi` (rad), ZYX Euler (NED/FRD), in (-pi/2, pi/2); `0.0` when invalid.
    pub roll: f32,
    /// Pitch `theta` (rad), ZYX Euler (NED/FRD), in (-pi/2, pi/2); `0.0` when invalid.
    pub pitch: f32,
    /// `false` if no acceleration fit is available, the specific force is below
    /// `min_specific_force`, or the thrust geometry is unusable (see
    /// [`crate::attitude_from_thrust`]).
    pub valid: bool,
    /// Time (us, the position sensor's clock) the attitude refers to: the fit's
    /// [`AccelEstimate::t_ref_us`] (about `(window - 1) / 2` sample periods before the newest
    /// sample, plus the sensor's own transport delay). `0` when the fit is invalid.
    pub t_ref_us: u32,
}

/// Roll and pitch from position samples and yaw: [`AccelFit`] followed by
/// [`crate::attitude_from_thrust`] on the thrust direction, the specific force
/// `a - [0, 0, gravity]` (NED), or with [`AttitudeRecovery::with_drag`] `a - g + (c/m) v`
/// (the body drag the paper neglects; the flight recovery of `imuguard_core` uses that).
///
/// `CAP` is the ring-buffer capacity in samples (>= the configured window).
#[derive(Clone, Debug)]
pub struct AttitudeRecovery<const CAP: usize> {
    fit: AccelFit<CAP>,
    gravity: f32,
    min_specific_force: f32,
    /// Linear drag over mass `c/m` (1/s) when the thrust direction includes the drag.
    drag_over_m: Option<f32>,
}

/// [`AttitudeRecovery`] with room for 16 samples (windows up to 16).
pub type DefaultAttitudeRecovery = AttitudeRecovery<16>;

impl<const CAP: usize> AttitudeRecovery<CAP> {
    /// Create the pipeline.
    ///
    /// Errors with [`RecoverError::InvalidConfig`] naming the bad field: `"window"`,
    /// `"max_span_s"` (see [`AccelFit::new`]), `"gravity"` or `"min_specific_force"`.
    pub fn new(cfg: AttitudeRecoveryConfig) -> Result<Self, RecoverError> {
        Self::check(&cfg)?;
        Ok(Self {
            fit: AccelFit::new(cfg.fit)?,
            gravity: cfg.gravity,
            min_specific_force: cfg.min_specific_force,
            drag_over_m: None,
        })
    }

    /// [`AttitudeRecovery::new`] followed by [`AttitudeRecovery::with_drag`] (`Some`) written
    /// into `slot` in place: no copy of the fit's samples on the stack (the firmware's set-up
    /// has a stack budget). On an error `slot` is left as it was.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn init_at<'a>(
        slot: &'a mut core::mem::MaybeUninit<Self>,
        cfg: &AttitudeRecoveryConfig,
        drag_over_m: Option<f32>,
    ) -> Result<&'a mut Self, RecoverError> {
        Self::check(cfg)?;
        let max_span_us = AccelFit::<CAP>::check(&cfg.fit)?;
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is formed (the fit in place).
        unsafe {
            AccelFit::<CAP>::init_at(
                &mut *core::ptr::addr_of_mut!((*p).fit).cast(),
                cfg.fit,
                max_span_us,
            );
            core::ptr::addr_of_mut!((*p).gravity).write(cfg.gravity);
            core::ptr::addr_of_mut!((*p).min_specific_force).write(cfg.min_specific_force);
            core::ptr::addr_of_mut!((*p).drag_over_m).write(drag_over_m);
            Ok(slot.assume_init_mut())
        }
    }

    /// The checks of [`AttitudeRecovery::new`], nothing built.
    pub fn check(cfg: &AttitudeRecoveryConfig) -> Result<(), RecoverError> {
        if !(cfg.gravity.is_finite() && cfg.gravity > 0.0) {
            return Err(RecoverError::InvalidConfig("gravity"));
        }
        if !(cfg.min_specific_force.is_finite() && cfg.min_specific_force >= 0.0) {
            return Err(RecoverError::InvalidConfig("min_specific_force"));
        }
        AccelFit::<CAP>::check(&cfg.fit).map(|_| ())
    }

    /// The same pipeline with the body's linear drag in the thrust direction:
    /// `a - g + (c/m) v`, `drag_over_m = c/m` (1/s, the fit's velocity `v`).
    #[inline]
    pub fn with_drag(self, drag_over_m: f32) -> Self {
        Self {
            drag_over_m: Some(drag_over_m),
            ..self
        }
    }

    /// Add a position sample: `t_us` (us, wrap-around clock), `p_ned` (m, world NED).
    /// See [`AccelFit::push`].
    #[inline]
    pub fn push_position(&mut self, t_us: u32, p_ned: [f32; 3]) -> PushStatus {
        self.fit.push(t_us, p_ned)
    }

    /// A fix with the sensor's velocity, if it has one. See [`AccelFit::push_fix`].
    #[inline]
    pub fn push_fix(&mut self, t_us: u32, p_ned: [f32; 3], v_ned: Option<[f32; 3]>) -> PushStatus {
        self.fit.push_fix(t_us, p_ned, v_ned)
    }

    /// Drop all position samples.
    #[inline]
    pub fn reset(&mut self) {
        self.fit.reset();
    }

    /// The underlying acceleration fitter.
    #[inline]
    pub fn accel_fit(&self) -> &AccelFit<CAP> {
        &self.fit
    }

    /// The current acceleration estimate (see [`AccelFit::fit`]).
    #[inline]
    pub fn estimate(&self) -> AccelEstimate {
        self.fit.fit()
    }

    /// Roll and pitch at [`RecoveredAt::t_ref_us`] given the yaw `yaw` (rad, NED/ZYX, from
    /// north towards east), e.g. from a compass. A non-finite yaw gives an invalid result.
    #[inline]
    pub fn recover(&self, yaw: f32) -> RecoveredAt {
        if !yaw.is_finite() {
            return RecoveredAt::default();
        }
        let (s, c) = sin_cos(yaw);
        self.recover_sc(s, c)
    }

    /// As [`recover`](Self::recover) with `sin(yaw)` and `cos(yaw)` already computed.
    pub fn recover_sc(&self, sin_yaw: f32, cos_yaw: f32) -> RecoveredAt {
        let Some((t_ref_us, t)) = self.thrust() else {
            return RecoveredAt::default();
        };
        if !self.enough_force(&t) {
            return RecoveredAt {
                t_ref_us,
                ..RecoveredAt::default()
            };
        }
        let r = attitude_from_thrust_sc(t, sin_yaw, cos_yaw);
        RecoveredAt {
            roll: r.roll,
            pitch: r.pitch,
            valid: r.valid,
            t_ref_us,
        }
    }

    /// The first half of the pipeline: the time the fit refers to (us) and the thrust
    /// direction (NED m/s^2, see the type docs), or None when the fit is not valid.
    #[inline]
    pub fn thrust(&self) -> Option<(u32, [f32; 3])> {
        let est = self.fit.fit();
        if !est.valid {
            return None;
        }
        let [ax, ay, az] = est.accel_ned;
        let t = match self.drag_over_m {
            None => [ax, ay, az - self.gravity],
            Some(c) => {
                let v = est.vel_ned;
                [ax + c * v[0], ay + c * v[1], az - self.gravity + c * v[2]]
            }
        };
        Some((est.t_ref_us, t))
    }

    /// The second half: roll and pitch (rad) of a thrust direction at the heading given by
    /// its sine and cosine, or None below the minimum specific force or for an unusable
    /// geometry.
    #[inline]
    pub fn attitude_of_thrust(
        &self,
        thrust: [f32; 3],
        sin_yaw: f32,
        cos_yaw: f32,
    ) -> Option<(f32, f32)> {
        if !self.enough_force(&thrust) {
            return None;
        }
        let r = attitude_from_thrust_sc(thrust, sin_yaw, cos_yaw);
        r.valid.then_some((r.roll, r.pitch))
    }

    /// `|thrust| >= min_specific_force` (NaN fails).
    #[inline]
    fn enough_force(&self, t: &[f32; 3]) -> bool {
        let f2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
        !(f2.is_nan() || f2 < self.min_specific_force * self.min_specific_force)
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    extern crate std;
    use super::*;
    use crate::thrust::tests::rot;

    /// Feed 50 Hz samples of p(t) = p0 + v0 t + a t^2 / 2 for `n` samples.
    fn feed_const_accel(r: &mut DefaultAttitudeRecovery, a: [f64; 3], n: u32) {
        let v0 = [1.0, -0.5, 0.2];
        let p0 = [3.0, 4.0, -1.5];
        for i in 0..n {
            let t = i as f64 * 0.02;
            let mut p = [0.0f32; 3];
            for k in 0..3 {
                p[k] = (p0[k] + v0[k] * t + 0.5 * a[k] * t * t) as f32;
            }
            assert!(r.push_position(5_000 + i * 20_000, p).is_accepted());
        }
    }

    /// Check R(roll, pitch, yaw) [0, 0, -1] is parallel to a - g.
    fn check_geometry(out: RecoveredAt, yaw: f64, a: [f64; 3]) {
        let f = [a[0], a[1], a[2] - 9.80665];
        let nf = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        let r = rot(out.roll as f64, out.pitch as f64, yaw);
        for k in 0..3 {
            assert!((-r[k][2] - f[k] / nf).abs() < 1e-3, "k={k} {out:?}");
        }
    }

    #[test]
    fn accelerating_north() {
        let a = [2.0, 0.0, 0.0];
        // Facing north: pure nose-down pitch.
        let mut r = DefaultAttitudeRecovery::new(AttitudeRecoveryConfig::default()).unwrap();
        feed_const_accel(&mut r, a, 10);
        let out = r.recover(0.0);
        assert!(out.valid);
        let want = (-2.0f64).atan2(9.80665);
        assert!((want.to_degrees() + 11.53).abs() < 0.01);
        assert!(((out.pitch as f64) - want).abs() < 1e-3, "{out:?}");
        assert!(out.roll.abs() < 1e-3);
        assert_eq!(out.t_ref_us, 5_000 + 9 * 20_000 - 3 * 20_000);
        check_geometry(out, 0.0, a);
        // Facing 0.3 rad east of north: mostly pitch, some left roll (the acceleration has
        // a component to the vehicle's left).
        let yaw = 0.3f64;
        let out = r.recover(yaw as f32);
        assert!(out.valid);
        let want_pitch = (-2.0 * yaw.cos()).atan2(9.80665);
        let want_roll =
            (-2.0 * yaw.sin()).atan2((4.0 * yaw.cos().powi(2) + 9.80665f64.powi(2)).sqrt());
        assert!(((out.pitch as f64) - want_pitch).abs() < 1e-3, "{out:?}");
        assert!(((out.roll as f64) - want_roll).abs() < 1e-3, "{out:?}");
        assert!(out.roll < 0.0 && out.pitch < 0.0);
        check_geometry(out, yaw, a);
        let (s, c) = fmath::sin_cos(yaw as f32);
        assert_eq!(r.recover_sc(s, c), out);
    }

    #[test]
    fn general_accelerations() {
        for (a, yaw) in [
            ([0.0, 3.0, 0.0], 1.0),
            ([-1.5, 2.5, -4.0], -2.5),
            ([0.5, -0.5, 3.0], 3.0),
        ] {
            let mut r = DefaultAttitudeRecovery::new(AttitudeRecoveryConfig::default()).unwrap();
            feed_const_accel(&mut r, a, 7);
            let out = r.recover(yaw as f32);
            assert!(out.valid);
            check_geometry(out, yaw, a);
        }
    }

    #[test]
    fn hover() {
        let mut r = DefaultAttitudeRecovery::new(AttitudeRecoveryConfig::default()).unwrap();
        feed_const_accel(&mut r, [0.0; 3], 7);
        let out = r.recover(-1.0);
        assert!(out.valid && out.roll.abs() < 1e-3 && out.pitch.abs() < 1e-3);
    }

    #[test]
    fn invalid_cases() {
        let mut r = DefaultAttitudeRecovery::new(AttitudeRecoveryConfig::default()).unwrap();
        // No data.
        assert_eq!(r.recover(0.0), RecoveredAt::default());
        feed_const_accel(&mut r, [0.0, 0.0, 9.0], 7); // near free fall: |a - g| = 0.8
        let out = r.recover(0.0);
        assert!(!out.valid && out.roll == 0.0 && out.pitch == 0.0);
        r.reset();
        assert!(!r.estimate().valid);
        feed_const_accel(&mut r, [0.0, 0.0, 20.0], 7); // pushed down harder than gravity
        assert!(!r.recover(0.0).valid);
        r.reset();
        feed_const_accel(&mut r, [0.0; 3], 7);
        assert_eq!(r.recover(f32::NAN), RecoveredAt::default());
        assert_eq!(r.recover(f32::INFINITY), RecoveredAt::default());
        assert!(!r.recover_sc(0.0, 0.0).valid);
    }

    #[test]
    fn config_validation() {
        let base = AttitudeRecoveryConfig::default();
        assert_eq!(base.fit.window, 7);
        assert_eq!(base.fit.max_span_s, 0.5);
        assert_eq!(base.gravity, 9.80665);
        assert_eq!(base.min_specific_force, 2.0);
        for g in [0.0, -9.8, f32::NAN, f32::INFINITY] {
            let c = AttitudeRecoveryConfig { gravity: g, ..base };
            assert_eq!(
                DefaultAttitudeRecovery::new(c).err(),
                Some(RecoverError::InvalidConfig("gravity"))
            );
        }
        for m in [-1.0, f32::NAN, f32::INFINITY] {
            let c = AttitudeRecoveryConfig {
                min_specific_force: m,
                ..base
            };
            assert_eq!(
                DefaultAttitudeRecovery::new(c).err(),
                Some(RecoverError::InvalidConfig("min_specific_force"))
            );
        }
        let c = AttitudeRecoveryConfig {
            fit: AccelFitConfig {
                window: 17,
                max_span_s: 0.5,
            },
            ..base
        };
        let e = DefaultAttitudeRecovery::new(c).err().unwrap();
        assert_eq!(e, RecoverError::InvalidConfig("window"));
        assert_eq!(
            std::format!("{e}"),
            "invalid configuration: `window` out of range"
        );
    }
}
