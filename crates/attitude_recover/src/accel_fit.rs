//! World-frame acceleration from timestamped position samples.

use crate::RecoverError;
use fmath::time::since_us;
use fmath::{all_finite, sqrt, Ring};

/// Largest accepted [`AccelFitConfig::max_span_s`] (s). Below 2^31 us (about 2147 s), so that
/// a `u32` microsecond difference can always be classified as forward or backward.
pub const MAX_SPAN_LIMIT_S: f32 = 2000.0;

/// Smallest accepted determinant of the normalised normal matrix relative to the product of
/// its diagonal (dimensionless). Uniform sampling gives 1/3 (3 samples) up to about 0.4;
/// sample times clustered so tightly that the quadratic is barely determined fall below it.
const MIN_REL_DET: f32 = 1e-5;

/// Configuration of [`AccelFit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelFitConfig {
    /// Number of most recent samples in each fit, `3..=CAP`.
    pub window: usize,
    /// Longest accepted time span (s) of a window, and longest accepted gap between two
    /// consecutive samples: a longer gap restarts the window, a longer window (slow samples)
    /// gives an invalid fit. Finite, in (0, [`MAX_SPAN_LIMIT_S`]].
    pub max_span_s: f32,
}

impl Default for AccelFitConfig {
    /// 7 samples (140 ms at 50 Hz), 0.5 s maximum span.
    fn default() -> Self {
        Self {
            window: 7,
            max_span_s: 0.5,
        }
    }
}

/// What [`AccelFit::push`] did with a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PushStatus {
    /// Appended to the window.
    Accepted,
    /// The gap since the previous sample exceeded `max_span_s`, or the clock jumped back by
    /// more than `max_span_s` (a reset): the old samples were dropped and this one starts a
    /// new window.
    Restarted,
    /// A position component was NaN or infinite; the state is unchanged.
    RejectedNonFinite,
    /// The timestamp did not advance: repeated, or backwards (in wrap-around arithmetic,
    /// `t_us.wrapping_sub(previous) >= 2^31`) by at most `max_span_s`; the state is
    /// unchanged.
    RejectedTimestamp,
}

impl PushStatus {
    /// `true` for [`PushStatus::Accepted`] and [`PushStatus::Restarted`].
    #[inline]
    pub fn is_accepted(self) -> bool {
        matches!(self, PushStatus::Accepted | PushStatus::Restarted)
    }
}

/// Result of [`AccelFit::fit`]. All zeros with `valid == false` when no fit is available.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct AccelEstimate {
    /// Acceleration (m/s^2), world NED, at time `t_ref_us`.
    pub accel_ned: [f32; 3],
    /// Velocity (m/s), world NED, at time `t_ref_us`.
    pub vel_ned: [f32; 3],
    /// Time (us, same clock as the samples) the estimate refers to: the mean sample time of
    /// the window, rounded to the microsecond.
    pub t_ref_us: u32,
    /// `false` if there are fewer than `window` samples, the window spans more than
    /// `max_span_s`, the sample times are degenerate, or anything overflowed.
    pub valid: bool,
    /// Standard deviation of each acceleration component per unit standard deviation of
    /// white position noise, for the current sample times (1/s^2, i.e. (m/s^2) per m):
    /// `2 sqrt([(X^T X)^-1]_22)` with `X` the `[1, tau, tau^2]` design matrix. When
    /// `from_velocity`, per unit of white *velocity* noise instead (1/s: (m/s^2) per m/s),
    /// `sqrt([(X^T X)^-1]_11)` with `X` the `[1, tau]` design matrix.
    pub noise_gain: f32,
    /// The estimate is the straight-line fit of the samples' velocities (every sample of the
    /// window had one): acceleration its slope, velocity its value at `t_ref_us`. Else the
    /// quadratic fit of the positions.
    pub from_velocity: bool,
}

/// Fixed-lag least-squares acceleration from position samples (and velocity samples, when
/// every sample of the window has one: a GNSS receiver's Doppler velocity).
///
/// **With velocities** ([`AccelFit::push_fix`]) the acceleration is the slope of a straight
/// line fitted to the newest `window` velocities, the velocity its value at the same mean
/// time: the lag is the same, the noise is `noise_gain * sigma_v`. For 7 samples at 10 Hz
/// that is 1.89 s^-1: 0.05 m/s of velocity noise gives 0.094 m/s^2, where 0.5 m of position
/// noise gives 10.9 m/s^2 through the quadratic (21.8 s^-2).
///
/// Keeps the last `CAP` position samples (NED, m) with their `u32` microsecond timestamps in
/// a ring buffer and fits, per axis, `p(tau) = c0 + c1 tau + c2 tau^2` over the newest
/// `window` samples, unweighted, with `tau` measured from the window's mean sample time.
/// Acceleration is `2 c2` and velocity `c1`, both at that mean time (reported as
/// [`AccelEstimate::t_ref_us`]). Samples may arrive at any, even irregular, rate.
///
/// **Lag.** For `n` uniformly spaced samples at period `h` the estimate refers to
/// `(n - 1) h / 2` before the newest sample (60 ms for n = 7 at 50 Hz), plus whatever transport
/// delay the position sensor has (about 25 ms for the paper's motion capture).
///
/// **Noise.** White position noise of standard deviation `sigma` (m) gives acceleration noise
/// `noise_gain * sigma` (m/s^2) per axis. At h = 20 ms: n = 5: 1336 s^-2, n = 7: 545.5 s^-2,
/// n = 9: 284.9 s^-2 (0.5 mm of position noise gives 0.67, 0.27, 0.14 m/s^2, i.e. about 3.9,
/// 1.6, 0.8 deg of tilt noise). `n = 7` at 50 Hz is the default: 1.6 deg of tilt noise at
/// 0.5 mm and 60 ms of lag. See `docs/attitude_recovery.md`.
///
/// **Bias.** The fit is exact for quadratic trajectories and, with symmetric (uniform)
/// sampling, also for cubic ones; the leading bias comes from the fourth derivative.
///
/// **Cost.** O(`window`) per [`fit`](Self::fit), O(1) per [`push`](Self::push), no allocation.
/// `f32` throughout: times are differences to the newest sample, normalised by the window
/// span, and positions are taken relative to the newest sample, so the conditioning does not
/// depend on the clock origin or on the distance from the world origin.
///
/// A timestamp a little earlier than the newest (at most `max_span_s`: jitter, a duplicate)
/// is rejected; a jump back by more than `max_span_s` is taken as a reset of the sensor clock
/// and restarts the window ([`PushStatus::Restarted`]).
#[derive(Clone, Debug)]
pub struct AccelFit<const CAP: usize> {
    /// The samples `(t_us, p_ned, v_ned)`; `v_ned` is NaN where the sample had no velocity.
    samples: Ring<(u32, [f32; 3], [f32; 3]), CAP>,
    cfg: AccelFitConfig,
    max_span_us: u32,
    /// How many of the newest `window` samples have no velocity (kept at each push: the fit
    /// reads whether it is 0 without a pass over the window).
    without_v: u16,
}

impl<const CAP: usize> AccelFit<CAP> {
    /// Create an empty fitter.
    ///
    /// Errors with [`RecoverError::InvalidConfig`]`("window")` unless `3 <= window <= CAP`,
    /// and `("max_span_s")` unless `max_span_s` is finite and in (0, [`MAX_SPAN_LIMIT_S`]]
    /// (and at least 1 us).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn new(cfg: AccelFitConfig) -> Result<Self, RecoverError> {
        let max_span_us = Self::check(&cfg)?;
        Ok(Self {
            samples: Ring::new((0, [0.0; 3], [f32::NAN; 3])),
            cfg,
            max_span_us,
            without_v: 0,
        })
    }

    /// [`AccelFit::new`] of a checked configuration ([`AccelFit::check`]'s Ok value as
    /// `max_span_us`) written into `slot` in place: no copy of the samples on the stack.
    pub(crate) fn init_at(
        slot: &mut core::mem::MaybeUninit<Self>,
        cfg: AccelFitConfig,
        max_span_us: u32,
    ) {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written (the ring in place).
        unsafe {
            Ring::<(u32, [f32; 3], [f32; 3]), CAP>::init_at(
                &mut *core::ptr::addr_of_mut!((*p).samples).cast(),
                (0, [0.0; 3], [f32::NAN; 3]),
            );
            core::ptr::addr_of_mut!((*p).cfg).write(cfg);
            core::ptr::addr_of_mut!((*p).max_span_us).write(max_span_us);
            core::ptr::addr_of_mut!((*p).without_v).write(0);
        }
    }

    /// The checks of [`AccelFit::new`], nothing built; Ok holds the span in us.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn check(cfg: &AccelFitConfig) -> Result<u32, RecoverError> {
        if cfg.window < 3 || cfg.window > CAP {
            return Err(RecoverError::InvalidConfig("window"));
        }
        if !(cfg.max_span_s > 0.0 && cfg.max_span_s <= MAX_SPAN_LIMIT_S) {
            return Err(RecoverError::InvalidConfig("max_span_s"));
        }
        // In range by the check above (<= 2e9 < u32::MAX); `as` saturates anyway.
        let max_span_us = (cfg.max_span_s * 1e6) as u32;
        if max_span_us == 0 {
            return Err(RecoverError::InvalidConfig("max_span_s"));
        }
        Ok(max_span_us)
    }

    /// The configuration this fitter was built with.
    #[inline]
    pub fn config(&self) -> AccelFitConfig {
        self.cfg
    }

    /// Number of stored samples (at most `CAP`).
    #[inline]
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// `true` if no sample is stored.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Drop all samples.
    #[inline]
    pub fn reset(&mut self) {
        self.samples.clear();
        self.without_v = 0;
    }

    #[inline]
    fn sample_back(&self, back: usize) -> Option<(u32, [f32; 3])> {
        self.samples.back(back).map(|&(t, p, _)| (t, p))
    }

    /// Timestamp (us) of the newest stored sample, if any.
    #[inline]
    pub fn newest_t_us(&self) -> Option<u32> {
        self.sample_back(0).map(|(t, _)| t)
    }

    /// Add a position sample: `t_us` (us, any origin, wrap-around arithmetic), `p_ned` (m,
    /// world NED).
    ///
    /// Non-finite positions and timestamps that do not advance are rejected with the state
    /// unchanged; a gap longer than `max_span_s` since the previous sample restarts the
    /// window with this sample.
    pub fn push(&mut self, t_us: u32, p_ned: [f32; 3]) -> PushStatus {
        self.push_fix(t_us, p_ned, None)
    }

    /// [`AccelFit::push`] with the sensor's velocity `v_ned` (m/s, world NED, measured at
    /// `t_us`), if it has one; a non-finite velocity counts as none.
    pub fn push_fix(&mut self, t_us: u32, p_ned: [f32; 3], v_ned: Option<[f32; 3]>) -> PushStatus {
        let v = match v_ned {
            Some(v) if all_finite(&v) => v,
            _ => [f32::NAN; 3],
        };
        if !all_finite(&p_ned) {
            return PushStatus::RejectedNonFinite;
        }
        let mut status = PushStatus::Accepted;
        if let Some(last) = self.newest_t_us() {
            let dt = since_us(t_us, last);
            let back = since_us(last, t_us);
            // A repeated or slightly earlier timestamp (jitter, a duplicated sample) is
            // rejected; a jump back by more than the window span is a clock reset and
            // restarts the window, so that a reset sensor clock does not lock out all
            // later samples.
            if dt == 0 || (dt > i32::MAX as u32 && back <= self.max_span_us) {
                return PushStatus::RejectedTimestamp;
            }
            if dt > self.max_span_us {
                self.reset();
                status = PushStatus::Restarted;
            }
        }
        // The sample leaving the newest `window` (none before there are that many).
        if let Some(&(_, _, gone)) = self.samples.back(self.cfg.window.wrapping_sub(1)) {
            self.without_v = self.without_v.saturating_sub((!gone[0].is_finite()) as u16);
        }
        self.without_v = self.without_v.saturating_add((!v[0].is_finite()) as u16);
        self.samples.push((t_us, p_ned, v));
        status
    }

    /// Least-squares fit over the newest `window` samples (see the type docs).
    pub fn fit(&self) -> AccelEstimate {
        self.fit_inner().unwrap_or_default()
    }

    fn fit_inner(&self) -> Option<AccelEstimate> {
        let n = self.cfg.window;
        if self.samples.len() < n {
            return None;
        }
        let (t0, p0) = self.sample_back(0)?;
        let (t_old, _) = self.sample_back(n - 1)?;
        let span_us = since_us(t0, t_old);
        if span_us == 0 || span_us > self.max_span_us {
            return None;
        }
        // Mean lag behind the newest sample, exact in integers (each lag <= span <= 2^31).
        let mut sum_lag: u64 = 0;
        let window = || self.samples.newest_first().take(n);
        for &(t, _, _) in window() {
            sum_lag += u64::from(since_us(t0, t));
        }
        let all_v = self.without_v == 0;
        // Rounded mean; 32-bit hardware division in the usual case (sum < 2^32 us).
        let mean_lag_us = match (u32::try_from(sum_lag), u32::try_from(n)) {
            (Ok(sum32), Ok(n32)) if sum32 <= u32::MAX - n32 / 2 => {
                (sum32 + n32 / 2).checked_div(n32)?
            }
            _ => {
                let n64 = n as u64;
                u32::try_from((sum_lag + n64 / 2).checked_div(n64)?).ok()?
            }
        };
        let t_ref_us = t0.wrapping_sub(mean_lag_us);
        let mean_lag_i = i32::try_from(mean_lag_us).ok()?;
        let inv_span = 1.0 / (span_us as f32);
        let s0 = n as f32;
        let span_s = (span_us as f32) * 1e-6;
        let inv_span_s = 1.0 / span_s;
        // Normalised time s = (t - t_ref) / span in about [-1, 1]; positions relative to p0.
        // (One fit or the other: the sums only it reads.)
        let norm = |t: u32| -> Option<f32> {
            let lag = i32::try_from(since_us(t0, t)).ok()?;
            Some((mean_lag_i.wrapping_sub(lag) as f32) * inv_span)
        };
        let (mut s1, mut s2) = (0.0f32, 0.0f32);
        if all_v {
            let mut bv = [[0.0f32; 2]; 3]; // bv[axis] = [sum v, sum s v]
            for &(t, _, v) in window() {
                let s = norm(t)?;
                s1 += s;
                s2 += s * s;
                for (bk, vk) in bv.iter_mut().zip(v.iter()) {
                    bk[0] += vk;
                    bk[1] += s * vk;
                }
            }
            return Self::line(s0, s1, s2, &bv, inv_span_s, t_ref_us);
        }
        let (mut s3, mut s4) = (0.0f32, 0.0f32);
        let mut b = [[0.0f32; 3]; 3]; // b[axis] = [sum y, sum s y, sum s^2 y]
        for &(t, p, _) in window() {
            let s = norm(t)?;
            let ss = s * s;
            s1 += s;
            s2 += ss;
            s3 += ss * s;
            s4 += ss * ss;
            for (bk, (pk, p0k)) in b.iter_mut().zip(p.iter().zip(p0.iter())) {
                let y = pk - p0k;
                bk[0] += y;
                bk[1] += s * y;
                bk[2] += ss * y;
            }
        }
        // Normal matrix [[s0, s1, s2], [s1, s2, s3], [s2, s3, s4]]: cofactors.
        let a01 = s2 * s3 - s1 * s4;
        let a02 = s1 * s3 - s2 * s2;
        let a11 = s0 * s4 - s2 * s2;
        let a12 = s1 * s2 - s0 * s3;
        let a22 = s0 * s2 - s1 * s1;
        let a00 = s2 * s4 - s3 * s3;
        let det = s0 * a00 + s1 * a01 + s2 * a02;
        if !(det.is_finite() && det > MIN_REL_DET * s0 * s2 * s4) {
            return None;
        }
        let inv_det = 1.0 / det;
        let acc_scale = 2.0 * inv_det * inv_span_s * inv_span_s;
        let vel_scale = inv_det * inv_span_s;
        let mut accel_ned = [0.0f32; 3];
        let mut vel_ned = [0.0f32; 3];
        for ((acc, vel), bk) in accel_ned.iter_mut().zip(vel_ned.iter_mut()).zip(b.iter()) {
            let c1 = a01 * bk[0] + a11 * bk[1] + a12 * bk[2];
            let c2 = a02 * bk[0] + a12 * bk[1] + a22 * bk[2];
            *acc = c2 * acc_scale;
            *vel = c1 * vel_scale;
        }
        let inv22 = a22 * inv_det;
        let noise_gain = 2.0 * sqrt(inv22) * inv_span_s * inv_span_s;
        if !(all_finite(&accel_ned)
            && all_finite(&vel_ned)
            && noise_gain.is_finite()
            && inv22 > 0.0)
        {
            return None;
        }
        Some(AccelEstimate {
            accel_ned,
            vel_ned,
            t_ref_us,
            valid: true,
            noise_gain,
            from_velocity: false,
        })
    }

    /// The straight-line fit of the window's velocities from the sums of `fit_inner`
    /// (`s0 = n`, `s1`, `s2` of the normalised times, `bv` = sum v, sum s v per axis).
    fn line(
        s0: f32,
        s1: f32,
        s2: f32,
        bv: &[[f32; 2]; 3],
        inv_span_s: f32,
        t_ref_us: u32,
    ) -> Option<AccelEstimate> {
        let b = bv;
        let det = s0 * s2 - s1 * s1;
        if !(det.is_finite() && det > MIN_REL_DET * s0 * s2) {
            return None;
        }
        let inv_det = 1.0 / det;
        let mut accel_ned = [0.0f32; 3];
        let mut vel_ned = [0.0f32; 3];
        for ((acc, vel), bk) in accel_ned.iter_mut().zip(vel_ned.iter_mut()).zip(b.iter()) {
            *acc = (s0 * bk[1] - s1 * bk[0]) * inv_det * inv_span_s;
            *vel = (s2 * bk[0] - s1 * bk[1]) * inv_det;
        }
        let noise_gain = sqrt(s0 * inv_det) * inv_span_s;
        if !(all_finite(&accel_ned) && all_finite(&vel_ned) && noise_gain.is_finite()) {
            return None;
        }
        Some(AccelEstimate {
            accel_ned,
            vel_ned,
            t_ref_us,
            valid: true,
            noise_gain,
            from_velocity: true,
        })
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    fn cfg(window: usize) -> AccelFitConfig {
        AccelFitConfig {
            window,
            max_span_s: 0.5,
        }
    }

    /// The kept count of the newest `window` samples without velocity is the count a pass
    /// over them gives, through velocity dropping in and out, rejected samples, gaps that
    /// restart the window and resets; and the fit takes the velocity line exactly when it is
    /// 0.
    #[test]
    fn the_kept_count_of_samples_without_velocity_is_the_windows() {
        for window in [3usize, 5, 7, 16] {
            let mut f = AccelFit::<16>::new(cfg(window)).unwrap();
            let mut seed = 0x1234_5678u32;
            let mut t = 7u32;
            let (mut lines, mut quadratics) = (0, 0);
            for k in 0..3000u32 {
                seed ^= seed << 13;
                seed ^= seed >> 17;
                seed ^= seed << 5;
                // Mostly 20 ms; now and then a repeat (rejected), a long gap (a restart).
                t = t.wrapping_add(match seed % 50 {
                    0 => 0,
                    1 => 600_000,
                    _ => 20_000,
                });
                let x = k as f32 * 1e-3;
                // Velocity in long runs, with single samples without it.
                let with_v = (k / 40).is_multiple_of(2) && !seed.is_multiple_of(13);
                let v = with_v.then_some([0.1, 0.0, -0.2]);
                let bad = seed.is_multiple_of(97);
                let p = if bad { [f32::NAN; 3] } else { [x, 0.0, -1.0] };
                f.push_fix(t, p, v);
                if seed.is_multiple_of(500) {
                    f.reset();
                }
                let direct = f
                    .samples
                    .newest_first()
                    .take(window)
                    .filter(|(_, _, v)| !v[0].is_finite())
                    .count();
                assert_eq!(f.without_v as usize, direct, "window {window} push {k}");
                let e = f.fit();
                if e.valid {
                    assert_eq!(e.from_velocity, direct == 0, "push {k}");
                    lines += e.from_velocity as u32;
                    quadratics += !e.from_velocity as u32;
                }
            }
            assert!(lines > 100 && quadratics > 100, "{lines} {quadratics}");
        }
    }

    /// Position at time t (s) of a trajectory with coefficients per axis (f64).
    fn poly(c: &[[f64; 4]; 3], t: f64) -> [f32; 3] {
        let mut out = [0.0f32; 3];
        for (o, ck) in out.iter_mut().zip(c.iter()) {
            *o = (ck[0] + ck[1] * t + ck[2] * t * t + ck[3] * t * t * t) as f32;
        }
        out
    }

    fn feed(f: &mut AccelFit<16>, t0_us: u32, times_us: &[u32], c: &[[f64; 4]; 3]) {
        for &dt in times_us {
            let t = t0_us.wrapping_add(dt);
            let st = f.push(t, poly(c, dt as f64 * 1e-6));
            assert!(st.is_accepted(), "{st:?}");
        }
    }

    fn uniform(n: usize, h_us: u32) -> Vec<u32> {
        (0..n as u32).map(|i| i * h_us).collect()
    }

    #[test]
    fn config_validation() {
        assert_eq!(
            AccelFit::<16>::new(cfg(2)).err(),
            Some(RecoverError::InvalidConfig("window"))
        );
        assert_eq!(
            AccelFit::<16>::new(cfg(17)).err(),
            Some(RecoverError::InvalidConfig("window"))
        );
        assert!(AccelFit::<2>::new(cfg(2)).is_err());
        assert!(AccelFit::<0>::new(cfg(3)).is_err());
        assert!(AccelFit::<16>::new(cfg(16)).is_ok());
        assert!(AccelFit::<3>::new(cfg(3)).is_ok());
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY, 2001.0, 1e-9] {
            assert_eq!(
                AccelFit::<16>::new(AccelFitConfig {
                    window: 7,
                    max_span_s: bad
                })
                .err(),
                Some(RecoverError::InvalidConfig("max_span_s"))
            );
        }
        assert_eq!(AccelFitConfig::default(), cfg(7));
    }

    #[test]
    fn too_few_samples_invalid() {
        let mut f = AccelFit::<16>::new(cfg(7)).unwrap();
        assert_eq!(f.fit(), AccelEstimate::default());
        for i in 0..6u32 {
            f.push(i * 20_000, [0.0, 0.0, -1.0]);
            assert_eq!(f.fit(), AccelEstimate::default());
        }
        f.push(6 * 20_000, [0.0, 0.0, -1.0]);
        assert!(f.fit().valid);
    }

    #[test]
    fn quadratic_exact_uniform() {
        let c = [
            [1.5, 0.7, 0.5 * 2.0, 0.0],
            [-0.3, -1.1, 0.5 * -0.4, 0.0],
            [-2.0, 0.1, 0.5 * 3.0, 0.0],
        ];
        for n in [3usize, 5, 7, 9, 16] {
            let mut f = AccelFit::<16>::new(cfg(n)).unwrap();
            let times = uniform(20, 20_000);
            feed(&mut f, 1_000, &times, &c);
            let e = f.fit();
            assert!(e.valid);
            // Window covers samples 20-n .. 19; centre lag (n-1)/2 samples.
            let t_last = 1_000 + 19 * 20_000;
            let lag = (n as u32 - 1) * 10_000;
            assert_eq!(e.t_ref_us, t_last - lag);
            let tr = (19 * 20_000 - lag) as f64 * 1e-6;
            let tol_a = 1e-6 * e.noise_gain as f64 + 1e-3;
            for k in 0..3 {
                let a = 2.0 * c[k][2];
                let v = c[k][1] + 2.0 * c[k][2] * tr;
                assert!(
                    ((e.accel_ned[k] as f64) - a).abs() < tol_a,
                    "n={n} k={k} {e:?}"
                );
                assert!(
                    ((e.vel_ned[k] as f64) - v).abs() < 1e-3,
                    "n={n} k={k} {e:?}"
                );
            }
        }
    }

    #[test]
    fn quadratic_far_from_origin() {
        // 1 km away: positions are relative to the newest sample, so f32 still suffices
        // (the residual error is the f32 quantisation of the inputs, ~6e-5 m).
        let c = [
            [1000.0, 3.0, 0.5, 0.0],
            [-800.0, 0.0, 0.0, 0.0],
            [-50.0, -0.5, -0.5, 0.0],
        ];
        let mut f = AccelFit::<16>::new(cfg(9)).unwrap();
        feed(&mut f, 0, &uniform(9, 20_000), &c);
        let e = f.fit();
        assert!(e.valid);
        for (k, want) in [1.0f32, 0.0, -1.0].iter().enumerate() {
            assert!((e.accel_ned[k] - want).abs() < 0.05, "{e:?}");
        }
    }

    #[test]
    fn cubic_at_centre() {
        // p = j t^3 / 6: a(t) = j t. Symmetric sampling makes the quadratic fit exact at the
        // window centre (the cubic term is odd about it).
        let j = 5.0;
        let c = [
            [0.0, 0.0, 0.0, j / 6.0],
            [0.0; 4],
            [0.0, 0.0, 0.0, -j / 6.0],
        ];
        let mut f = AccelFit::<16>::new(cfg(7)).unwrap();
        feed(&mut f, 0, &uniform(12, 20_000), &c);
        let e = f.fit();
        let tr = e.t_ref_us as f64 * 1e-6;
        assert!(((e.accel_ned[0] as f64) - j * tr).abs() < 5e-3, "{e:?}");
        assert!(((e.accel_ned[2] as f64) + j * tr).abs() < 5e-3, "{e:?}");
        // Velocity c1 at the centre is biased by the cubic: E[s^3 s] / E[s^2] j/6 term.
        let v = 0.5 * j * tr * tr;
        let h = 0.02f64;
        let m2: f64 = (-3..=3).map(|i| (i as f64 * h).powi(2)).sum::<f64>() / 7.0;
        let m4: f64 = (-3..=3).map(|i| (i as f64 * h).powi(4)).sum::<f64>() / 7.0;
        let v_bias = j / 6.0 * m4 / m2;
        assert!(((e.vel_ned[0] as f64) - (v + v_bias)).abs() < 1e-3, "{e:?}");
    }

    #[test]
    fn non_uniform_timestamps() {
        let c = [
            [0.2, 1.0, 0.5 * 4.0, 0.0],
            [0.0, 0.0, 0.5 * -2.0, 0.0],
            [-1.0, 0.0, 0.5 * 0.5, 0.0],
        ];
        let jitter = [
            0u32, 17_300, 41_000, 58_900, 83_100, 99_000, 121_700, 139_900, 163_000,
        ];
        let mut f = AccelFit::<16>::new(cfg(7)).unwrap();
        feed(&mut f, 12_345, &jitter, &c);
        let e = f.fit();
        assert!(e.valid);
        for (k, want) in [4.0f32, -2.0, 0.5].iter().enumerate() {
            assert!((e.accel_ned[k] - want).abs() < 5e-3, "{e:?}");
        }
        // t_ref is the mean of the last 7 sample times.
        let mean = jitter[2..].iter().map(|&t| t as u64).sum::<u64>() as f64 / 7.0;
        assert!((e.t_ref_us as f64 - (12_345.0 + mean)).abs() <= 0.5);
        let tr = (e.t_ref_us - 12_345) as f64 * 1e-6;
        assert!(((e.vel_ned[0] as f64) - (1.0 + 4.0 * tr)).abs() < 1e-3);
    }

    #[test]
    fn wrap_around() {
        let c = [
            [0.0, 1.0, 0.5 * 2.0, 0.0],
            [0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.5 * -3.0, 0.0],
        ];
        let times = uniform(9, 20_000);
        let mut a = AccelFit::<16>::new(cfg(7)).unwrap();
        let mut b = AccelFit::<16>::new(cfg(7)).unwrap();
        feed(&mut a, 5_000, &times, &c);
        let start = u32::MAX - 60_000; // wraps between samples 3 and 4
        feed(&mut b, start, &times, &c);
        let (ea, eb) = (a.fit(), b.fit());
        assert!(ea.valid && eb.valid);
        assert_eq!(ea.accel_ned, eb.accel_ned);
        assert_eq!(ea.vel_ned, eb.vel_ned);
        assert_eq!(ea.noise_gain, eb.noise_gain);
        assert_eq!(
            eb.t_ref_us,
            start.wrapping_add(ea.t_ref_us.wrapping_sub(5_000))
        );
        assert!((eb.accel_ned[0] - 2.0).abs() < 5e-3);
    }

    #[test]
    fn clock_reset_restarts_instead_of_locking_out() {
        let mut f = AccelFit::<16>::new(cfg(3)).unwrap();
        for i in 0..5u32 {
            f.push(10_000_000 + i * 20_000, [i as f32, 0.0, 0.0]);
        }
        // The sensor clock restarts near zero: a jump back of ~10 s.
        assert_eq!(f.push(1_000, [0.0; 3]), PushStatus::Restarted);
        assert_eq!(f.len(), 1);
        assert_eq!(f.push(21_000, [0.0; 3]), PushStatus::Accepted);
        // Half the u32 range ahead is also a discontinuity, not a sample 35 minutes later.
        let last = f.newest_t_us().unwrap();
        assert_eq!(
            f.push(last.wrapping_add(0x8000_0000), [0.0; 3]),
            PushStatus::Restarted
        );
    }

    #[test]
    fn rejects_bad_samples_without_state_change() {
        let mut f = AccelFit::<16>::new(cfg(3)).unwrap();
        for i in 0..5u32 {
            f.push(1_000 + i * 20_000, [i as f32, 0.0, 0.0]);
        }
        let before = f.fit();
        let len = f.len();
        let last = f.newest_t_us().unwrap();
        assert_eq!(f.push(last, [9.0, 9.0, 9.0]), PushStatus::RejectedTimestamp);
        assert_eq!(
            f.push(last - 1, [9.0, 9.0, 9.0]),
            PushStatus::RejectedTimestamp
        );
        assert_eq!(f.push(0, [9.0, 9.0, 9.0]), PushStatus::RejectedTimestamp);
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(
                f.push(last + 20_000, [0.0, bad, 0.0]),
                PushStatus::RejectedNonFinite
            );
        }
        assert_eq!(f.fit(), before);
        assert_eq!(f.len(), len);
        assert_eq!(f.newest_t_us(), Some(last));
        assert_eq!(f.push(last + 20_000, [5.0, 0.0, 0.0]), PushStatus::Accepted);
    }

    #[test]
    fn gap_restarts_window() {
        let mut f = AccelFit::<16>::new(cfg(5)).unwrap();
        for i in 0..8u32 {
            assert_eq!(f.push(i * 20_000, [0.0; 3]), PushStatus::Accepted);
        }
        assert!(f.fit().valid);
        let t = 7 * 20_000 + 500_001; // just over max_span_s
        assert_eq!(f.push(t, [0.0; 3]), PushStatus::Restarted);
        assert_eq!(f.len(), 1);
        assert!(!f.fit().valid);
        for i in 1..5u32 {
            assert_eq!(f.push(t + i * 20_000, [0.0; 3]), PushStatus::Accepted);
        }
        assert!(f.fit().valid);
        // A gap of exactly max_span_s is not a restart.
        let t2 = f.newest_t_us().unwrap() + 500_000;
        assert_eq!(f.push(t2, [0.0; 3]), PushStatus::Accepted);
        // ...but the window now spans more than max_span_s, so the fit is invalid.
        assert!(!f.fit().valid);
        f.reset();
        assert!(f.is_empty() && !f.fit().valid);
    }

    #[test]
    fn slow_samples_make_window_too_long() {
        let mut f = AccelFit::<16>::new(cfg(7)).unwrap();
        for i in 0..7u32 {
            f.push(i * 100_000, [0.0; 3]); // 0.6 s span > 0.5 s
        }
        assert_eq!(f.fit(), AccelEstimate::default());
    }

    #[test]
    fn ring_buffer_wraps() {
        // Far more samples than CAP: the fit uses only the newest `window`.
        let mut f = AccelFit::<8>::new(cfg(5)).unwrap();
        for i in 0..1000u32 {
            let t = i as f64 * 0.01;
            let p = (0.5 * 3.0 * t * t) as f32;
            f.push(i * 10_000, [p, 0.0, 0.0]);
        }
        let e = f.fit();
        assert!(e.valid && (e.accel_ned[0] - 3.0).abs() < 0.1, "{e:?}");
        assert_eq!(f.len(), 8);
    }

    #[test]
    fn degenerate_times_and_huge_positions_stay_finite() {
        let mut f = AccelFit::<16>::new(cfg(3)).unwrap();
        f.push(0, [0.0; 3]);
        f.push(1, [1.0; 3]);
        f.push(20_000, [0.0; 3]);
        let e = f.fit();
        assert!(e.accel_ned.iter().all(|v| v.is_finite()) && e.noise_gain.is_finite());
        let mut f = AccelFit::<16>::new(cfg(3)).unwrap();
        f.push(0, [f32::MAX; 3]);
        f.push(20_000, [f32::MIN; 3]);
        f.push(40_000, [f32::MAX; 3]);
        let e = f.fit();
        assert!(!e.valid && e == AccelEstimate::default());
        // Tiny span: well conditioned after normalisation, enormous noise gain.
        let mut f = AccelFit::<16>::new(cfg(3)).unwrap();
        for i in 0..3u32 {
            f.push(i, [0.0; 3]);
        }
        let e = f.fit();
        assert!(e.valid && e.noise_gain > 1e12 && e.noise_gain.is_finite());
    }

    fn gain_uniform(n: usize, h_us: u32) -> f32 {
        let mut f = AccelFit::<16>::new(cfg(n)).unwrap();
        for i in 0..n as u32 {
            f.push(i * h_us, [0.0; 3]);
        }
        f.fit().noise_gain
    }

    #[test]
    fn noise_gain_table() {
        // Reference values from the closed form 2 sqrt([(X^T X)^-1]_22) in f64.
        for (n, want) in [
            (3usize, 6123.724),
            (5, 1336.306),
            (7, 545.5447),
            (9, 284.9014),
            (11, 170.6972),
        ] {
            let g = gain_uniform(n, 20_000);
            let sigma = 0.5e-3;
            let tilt_deg = (g * sigma / 9.80665).to_degrees();
            std::println!(
                "n={n:2} h=20ms: noise_gain={g:.1} s^-2, 0.5 mm -> {:.3} m/s^2 ~ {tilt_deg:.2} deg, lag {} ms",
                g * sigma,
                (n - 1) * 10
            );
            assert!((g as f64 / want - 1.0).abs() < 1e-4, "n={n} g={g}");
        }
    }

    /// xorshift64* uniform in (0, 1).
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let r = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
            ((r >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let (u1, u2) = (self.uniform(), self.uniform());
            (-2.0 * u1.ln()).sqrt() * (2.0 * core::f64::consts::PI * u2).cos()
        }
    }

    #[test]
    fn noise_gain_matches_monte_carlo() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let sigma = 1e-3f64;
        for (n, times) in [
            (
                7usize,
                std::vec![0u32, 20_000, 40_000, 60_000, 80_000, 100_000, 120_000],
            ),
            (5, std::vec![0, 13_000, 40_000, 51_000, 80_000]),
        ] {
            let trials = 4000;
            let mut gain = 0.0f32;
            let mut sum2 = [0.0f64; 3];
            for _ in 0..trials {
                let mut f = AccelFit::<16>::new(cfg(n)).unwrap();
                for &t in &times {
                    let p = [
                        (sigma * rng.normal()) as f32,
                        (sigma * rng.normal()) as f32,
                        (-1.0 + sigma * rng.normal()) as f32,
                    ];
                    f.push(t + 77, p);
                }
                let e = f.fit();
                assert!(e.valid);
                gain = e.noise_gain;
                for k in 0..3 {
                    sum2[k] += (e.accel_ned[k] as f64).powi(2);
                }
            }
            for s2 in sum2 {
                let mc = (s2 / trials as f64).sqrt() / sigma;
                std::println!("n={n}: noise_gain {gain:.1}, Monte Carlo {mc:.1}");
                assert!((mc / gain as f64 - 1.0).abs() < 0.1, "mc={mc} gain={gain}");
            }
        }
    }

    #[test]
    fn with_velocities_the_line_through_them_gives_the_acceleration() {
        // Constant acceleration (0.3, -0.2, 0.1) m/s^2 from v0 = (1, 0, -0.5), 10 Hz: exact
        // slope and mean-time velocity; the position samples are 1 m off (they are not read).
        let mut f: AccelFit<16> = AccelFit::new(AccelFitConfig {
            window: 7,
            max_span_s: 0.8,
        })
        .unwrap();
        let a = [0.3f32, -0.2, 0.1];
        let v0 = [1.0f32, 0.0, -0.5];
        for k in 0..7u32 {
            let t = k as f32 * 0.1;
            let v = [v0[0] + a[0] * t, v0[1] + a[1] * t, v0[2] + a[2] * t];
            assert!(f
                .push_fix(1_000 + k * 100_000, [k as f32, 1.0, -1.0], Some(v))
                .is_accepted());
        }
        let e = f.fit();
        assert!(e.valid && e.from_velocity);
        for i in 0..3 {
            assert!((e.accel_ned[i] - a[i]).abs() < 1e-4, "{e:?}");
            // The mean time is 0.3 s after the first sample.
            assert!((e.vel_ned[i] - (v0[i] + a[i] * 0.3)).abs() < 1e-4, "{e:?}");
        }
        assert_eq!(e.t_ref_us, 1_000 + 300_000);
        // 1 / (sqrt(sum s^2) * span): 1.89 s^-1 for 7 samples over 0.6 s.
        assert!((e.noise_gain - 1.8898).abs() < 1e-3, "{}", e.noise_gain);
    }

    #[test]
    fn one_sample_without_velocity_in_the_window_means_the_positions_quadratic() {
        let mut f: AccelFit<16> = AccelFit::new(AccelFitConfig {
            window: 5,
            max_span_s: 0.8,
        })
        .unwrap();
        let p = |t: f32| [0.5 * 2.0 * t * t, 0.0, 0.0]; // 2 m/s^2 along north
        for k in 0..5u32 {
            let t = k as f32 * 0.1;
            // A velocity that would say 0 acceleration, but the third's is not finite (a NaN
            // in any component makes it none).
            let v = if k == 2 {
                Some([5.0, f32::NAN, 0.0])
            } else {
                Some([5.0, 0.0, 0.0])
            };
            f.push_fix(k * 100_000, p(t), v);
        }
        let e = f.fit();
        assert!(e.valid && !e.from_velocity);
        assert!((e.accel_ned[0] - 2.0).abs() < 1e-3, "{e:?}");
        // Pushed out of the window, the velocity fit takes over: slope 0.
        for k in 5..10u32 {
            let t = k as f32 * 0.1;
            f.push_fix(k * 100_000, p(t), Some([5.0, 0.0, 0.0]));
        }
        let e = f.fit();
        assert!(
            e.valid && e.from_velocity && e.accel_ned[0].abs() < 1e-5,
            "{e:?}"
        );
        // push() is a fix without velocity.
        f.push(10 * 100_000, p(1.0));
        assert!(!f.fit().from_velocity);
    }
}
