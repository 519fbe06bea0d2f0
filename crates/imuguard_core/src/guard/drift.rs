//! The long-window heading test: the compass against the heading the gyro integrates.
//!
//! The estimator corrects its yaw with every compass sample, so its innovation only sees how
//! far the compass moved in one sample: a heading that drifts slowly is followed, never
//! tested. This test integrates the gyro's heading rate (through the estimator's roll and
//! pitch, which follow the fused attitude: ZYX Euler, FRD body; their sines and cosines are
//! the ones the estimator's model computed this tick), pulls that heading towards the compass with a time constant of
//! [`TAU_S`], and low-passes the compass-minus-gyro difference over [`SMOOTH_S`].
//!
//! - A heading drift of `rate` rad/s rises towards `rate * TAU_S` (0.85 of it at its peak,
//!   14 s after the onset; then the bias tracking absorbs it): the spoofed compass turns the
//!   vehicle, the gyro sees the true rotation, and the compass denies it.
//! - A heading step decays over `TAU_S`, so the short-window heading test stays the one that
//!   names a step at once.
//! - The gyro's own bias `b` would settle at `b * TAU_S`. The test estimates it during the
//!   guard's warm-up and at least [`LEARN_S`] from the first compass sample, as the slope of
//!   the compass-minus-gyro heading (least squares), removes it, and then follows its random
//!   walk over [`BIAS_TRACK_S`]; what is left of it (the estimate's error, then the bias's random walk) is
//!   what the calibrated threshold covers. A heading drift slower than that residual cannot
//!   be told from a gyro bias (docs/fdi.md, "Slow attacks").
//!
//! The statistic is the smoothed difference squared (rad^2) over its nominal value. It is
//! updated at the compass's rate; the per-tick work is a few multiply-adds.

use super::{fresh, Frame};
use svsf_core::Trig;

/// Time constant of the pull of the gyro-integrated heading towards the compass, s.
pub(super) const TAU_S: f32 = 5.0;
/// Time constant of the low-pass of the compass-minus-gyro difference, s.
pub(super) const SMOOTH_S: f32 = 0.5;
/// The shortest time over which the gyro's heading bias is learned, from the first compass
/// sample, s. The slope's error falls as `T^-1.5`: with the paper vehicle's compass (0.01 rad
/// at 100 Hz) it is 0.0035 rad/s (1 sigma) after 1 s and 0.0004 rad/s after 4 s. The guard
/// should be started before take-off; a heading drift that begins within this time is
/// learned as bias.
pub const LEARN_S: f32 = 4.0;
/// After the learning the bias follows its random walk with this time constant, s. The
/// paper vehicle's gyro wanders 1.75e-4 rad/s per sqrt(s): a bias learned once and held
/// is 0.0074 rad/s off after 30 min, which settles at 0.037 rad, over the threshold (two
/// false compass isolations in an hour of figure-8). Tracked over 60 s, the walk leaves about
/// `TAU_S * 1.75e-4 * sqrt(30 s)` = 0.005 rad, the learning's share of the statistic. A
/// heading drift is absorbed over it too, after it has been seen: the test peaks at 0.85 of
/// `rate * TAU_S`, 14 s after the drift's onset.
pub const BIAS_TRACK_S: f32 = 60.0;

/// The gyro-integrated heading, the smoothed difference and the rate factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct HeadingDrift {
    /// Gyro-integrated heading, rad (wrapped).
    psi: f32,
    /// Low-passed `compass - psi`, rad.
    smooth: f32,
    /// Time since the last compass sample, s.
    since: f32,
    started: bool,
    /// The gyro's heading-rate bias, rad/s (estimated during the warm-up).
    bias: f32,
    /// The warm-up's least-squares sums of `(t, e)`: n, t, e, t t, t e (t from the first
    /// compass sample, s; `e = compass - psi`, psi integrated without correction).
    fit: [f32; 5],
    /// Time since the first compass sample, s (read while learning).
    t: f32,
}

impl HeadingDrift {
    pub(super) fn new() -> Self {
        HeadingDrift {
            psi: 0.0,
            smooth: 0.0,
            since: 0.0,
            started: false,
            bias: 0.0,
            fit: [0.0; 5],
            t: 0.0,
        }
    }

    /// Forget everything.
    pub(super) fn reset(&mut self) {
        *self = HeadingDrift::new();
    }

    /// One tick of `dt` s (`ok`: the frame's good channels, bits of [`fresh`]; `trig`: the
    /// estimator's roll and pitch of this tick; `learning`: the guard's warm-up (the gyro's
    /// bias is estimated during it and for at least [`LEARN_S`]); `anchor`: restart the heading at each compass sample, the
    /// statistic 0). Returns the squared smoothed difference (rad^2) on a compass sample
    /// after the warm-up.
    #[inline]
    pub(super) fn update(
        &mut self,
        f: &Frame,
        ok: u8,
        trig: &Trig,
        dt: f32,
        learning: bool,
        anchor: bool,
    ) -> Option<f32> {
        if ok & fresh::GYRO != 0 {
            // psi_dot = (q sin(roll) + r cos(roll)) / cos(pitch) (the secant clamped near
            // +-90 deg of pitch, where the Euler heading rate is undefined)
            let rate = (trig.s_phi * f.gyro[1] + trig.c_phi * f.gyro[2]) * trig.sec_theta;
            self.psi += dt * (rate - self.bias);
        }
        self.since += dt;
        self.t += dt;
        if ok & fresh::HEADING == 0 {
            return None;
        }
        let learning = learning || self.t < LEARN_S;
        self.compass(f.heading, learning, anchor)
    }

    /// A compass sample `h` (rad): at 100 Hz, out of the 1 kHz path.
    #[inline(never)]
    fn compass(&mut self, h: f32, learning: bool, anchor: bool) -> Option<f32> {
        if !self.started {
            self.psi = h;
            self.smooth = 0.0;
            self.since = 0.0;
            self.t = 0.0;
            self.started = true;
            return None;
        }
        let e = fmath::wrap_pi(h - self.psi);
        if learning {
            // Uncorrected: e = -bias t + noise; accumulate its line.
            let t = self.t;
            let s = &mut self.fit;
            s[0] += 1.0;
            s[1] += t;
            s[2] += e;
            s[3] += t * t;
            s[4] += t * e;
            self.since = 0.0;
            return None;
        }
        if self.fit[0] > 0.0 {
            self.learned(h);
            return None;
        }
        if anchor {
            self.psi = h;
            self.smooth = 0.0;
            self.since = 0.0;
            return Some(0.0);
        }
        let step = fmath::min(self.since, 1.0);
        self.psi = fmath::wrap_pi(self.psi + e * fmath::min(step * (1.0 / TAU_S), 1.0));
        // (A bias error `d` settles at e = -d TAU_S: the bias follows over BIAS_TRACK_S.)
        self.bias -= e * step * (1.0 / (TAU_S * BIAS_TRACK_S));
        self.smooth += (e - self.smooth) * fmath::min(step * (1.0 / SMOOTH_S), 1.0);
        self.since = 0.0;
        let s2 = self.smooth * self.smooth;
        s2.is_finite().then_some(s2)
    }

    /// The end of the warm-up: the bias from the slope of the line, the heading restarted on
    /// the line (its value now: the mean of the learning's samples, not the one compass
    /// sample `h`, whose noise would otherwise start the test at up to 2.5 sigma and decay
    /// only over [`TAU_S`]).
    #[cold]
    fn learned(&mut self, h: f32) {
        let [n, st, se, stt, ste] = self.fit;
        let slope = (n * ste - st * se) / (n * stt - st * st);
        // (One sample gives 0 / 0, a non-finite sum no number either: no estimate. The line's
        // value is finite only with a finite slope.)
        let on_line = (se - slope * st) / n + slope * self.t;
        if on_line.is_finite() {
            self.bias = -slope;
            self.psi = fmath::wrap_pi(self.psi + on_line);
        } else {
            self.psi = h;
        }
        self.fit = [0.0; 5];
        self.smooth = 0.0;
        self.since = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Roll `phi` and pitch `theta`, as the estimator's model gives them.
    fn tilted(phi: f32, theta: f32) -> Trig {
        let (s, c) = (theta.sin(), theta.cos());
        Trig {
            s_phi: phi.sin(),
            c_phi: phi.cos(),
            s_theta: s,
            c_theta: c,
            c_psi: 1.0,
            sec_theta: 1.0 / c,
            ..Trig::default()
        }
    }

    fn pitched(theta: f32) -> Trig {
        tilted(0.0, theta)
    }

    /// `seconds` of 1 kHz ticks at `trig`, the compass at `heading(t)` at 100 Hz (NaN: no
    /// sample), the gyro's r at `r` (fresh unless `stale_gyro`); the guard's warm-up for the
    /// first `learn` s. The last statistic.
    fn run_with(
        seconds: f32,
        r: impl Into<Rates>,
        heading: impl Fn(f32) -> f32,
        learn: f32,
        trig: &Trig,
        stale_gyro: bool,
    ) -> f32 {
        let mut h = HeadingDrift::new();
        let mut last = 0.0;
        let gyro = r.into().0;
        for k in 0..(seconds * 1000.0) as u32 {
            let t = k as f32 * 1e-3;
            let compass = k % 10 == 0 && heading(t).is_finite();
            let bit = if stale_gyro { 0 } else { fresh::GYRO };
            let f = Frame {
                gyro,
                heading: heading(t),
                fresh: bit | fresh::ATTITUDE | if compass { fresh::HEADING } else { 0 },
                ..Frame::default()
            };
            if let Some(s) = h.update(&f, f.fresh, trig, 1e-3, t < learn, false) {
                last = s;
            }
        }
        last
    }

    /// Body rates p, q, r (rad/s); a number is r alone.
    struct Rates([f32; 3]);
    impl From<f32> for Rates {
        fn from(r: f32) -> Self {
            Rates([0.0, 0.0, r])
        }
    }
    impl From<[f32; 3]> for Rates {
        fn from(w: [f32; 3]) -> Self {
            Rates(w)
        }
    }

    fn run(seconds: f32, r: f32, heading: impl Fn(f32) -> f32, learn: f32) -> f32 {
        run_with(seconds, r, heading, learn, &pitched(0.0), false)
    }

    /// The difference `t` s into an unmodelled heading rate `rate` (a compass drift, or a bias
    /// the learning missed): the pull and the bias tracking make it
    /// `rate (e^(r1 t) - e^(r2 t)) / (r1 - r2)`, r1 and r2 the roots of
    /// `s^2 + s / TAU_S + 1 / (TAU_S BIAS_TRACK_S)` (the smoothing left out).
    fn ramp_error(rate: f32, t: f32) -> f32 {
        let (b, c) = (1.0 / TAU_S, 1.0 / (TAU_S * BIAS_TRACK_S));
        let d = (b * b - 4.0 * c).sqrt();
        let (r1, r2) = ((-b + d) / 2.0, (-b - d) / 2.0);
        rate * ((r1 * t).exp() - (r2 * t).exp()) / (r1 - r2)
    }

    /// The largest statistic of 20 s at `trig`: still until the learning is over (so that
    /// it cannot learn an error of the heading rate as a bias), then turning at `rho` rad/s
    /// with the body rates `w` and the compass agreeing.
    fn turn_after_learning(rho: f32, w: [f32; 3], trig: &Trig) -> f32 {
        let t0 = LEARN_S + 1.0;
        let mut h = HeadingDrift::new();
        let mut worst = 0.0f32;
        for k in 0..20_000u32 {
            let t = k as f32 * 1e-3;
            let turning = t >= t0;
            let f = Frame {
                gyro: if turning { w } else { [0.0; 3] },
                heading: if turning { rho * (t - t0) } else { 0.0 },
                fresh: fresh::GYRO | if k % 10 == 0 { fresh::HEADING } else { 0 },
                ..Frame::default()
            };
            if let Some(s) = h.update(&f, f.fresh, trig, 1e-3, false, false) {
                worst = worst.max(s);
            }
        }
        worst.sqrt()
    }

    #[test]
    fn the_heading_rate_goes_through_the_pitch_and_a_stale_gyro_is_not_integrated() {
        // Turning at 0.1 rad/s pitched 0.5 rad: the body r is 0.1 cos(0.5); the compass
        // agrees, and so does the gyro's heading through the secant (a cosine instead would
        // leave 0.023 rad/s: 0.2 rad).
        let (rho, theta) = (0.1f32, 0.5f32);
        let s = turn_after_learning(rho, [0.0, 0.0, rho * theta.cos()], &pitched(theta));
        assert!(s < 0.01 * rho * TAU_S, "{s}");
        // Turning at 0.1 rad/s rolled 0.5 rad: q = 0.1 sin(0.5), r = 0.1 cos(0.5).
        let phi = 0.5f32;
        let w = [0.0, rho * phi.sin(), rho * phi.cos()];
        let s = turn_after_learning(rho, w, &tilted(phi, 0.0));
        assert!(s < 0.01 * rho * TAU_S, "{s}");
        // (Through a wrong pitch the same turn shows: the test can fail.)
        let s = turn_after_learning(rho, [0.0, 0.0, rho * theta.cos()], &pitched(0.0));
        assert!(s > 0.1 * rho * TAU_S, "{s}");
        // The first compass sample starts the heading: a constant 2 rad is no difference.
        let s = run(LEARN_S + 1.0, 0.0, |_| 2.0, 0.0).sqrt();
        assert!(s < 1e-6, "{s}");
        // A gyro sample that is not fresh (its value garbage) is not integrated.
        let s = run_with(20.0, 5.0, |_| 0.0, 0.0, &pitched(0.0), true).sqrt();
        assert!(s < 1e-6, "{s}");
    }

    #[test]
    fn the_test_starts_on_the_learned_line_not_on_one_compass_sample() {
        // The compass still at 0, but its samples around the end of the learning 0.05 rad
        // off (5 sigma of the presets' compass): 1 s later the statistic is the learning's
        // error, not the sample's (measured: 0.0004 rad; restarted on that sample, 0.038).
        let odd = |t: f32| {
            if (LEARN_S - 0.005..LEARN_S + 0.025).contains(&t) {
                0.05
            } else {
                0.0
            }
        };
        let s = run(LEARN_S + 1.0, 0.0, odd, 0.0).sqrt();
        assert!(s < 0.005, "{s}");
        // The line's value, not its intercept: a 0.01 rad/s bias learned, the compass still,
        // the test starts near 0 (the uncorrected heading is 0.04 rad off by then).
        let s = run(LEARN_S + 1.0, 0.01, |_| 0.0, 0.0).sqrt();
        assert!(s < 0.002, "{s}");
    }

    #[test]
    fn a_statistic_comes_only_with_a_compass_sample_and_a_reset_forgets_everything() {
        let mut h = HeadingDrift::new();
        let tick = |h: &mut HeadingDrift, k: u32| {
            let f = Frame {
                gyro: [0.0, 0.0, 0.01],
                heading: 0.002 * k as f32 * 1e-3,
                fresh: fresh::GYRO
                    | if k.is_multiple_of(10) {
                        fresh::HEADING
                    } else {
                        0
                    },
                ..Frame::default()
            };
            h.update(&f, f.fresh, &pitched(0.0), 1e-3, false, false)
        };
        let n = (2.0 * LEARN_S * 1000.0) as u32;
        let mut count = 0;
        for k in 0..n {
            let s = tick(&mut h, k);
            assert!(
                s.is_none() || k % 10 == 0,
                "a statistic without a sample, tick {k}"
            );
            count += s.is_some() as u32;
        }
        // One per sample after the learning (the first sample only starts the heading).
        let samples = (n - (LEARN_S * 1000.0) as u32) / 10;
        assert!(
            count + 2 >= samples && count <= samples,
            "{count} of {samples}"
        );
        assert!(h.bias != 0.0 && h.started);
        // After a reset: learning again from the next sample, as a new one.
        h.reset();
        let mut fresh_one = HeadingDrift::new();
        for k in 0..n {
            assert_eq!(tick(&mut h, k), tick(&mut fresh_one, k), "tick {k}");
        }
    }

    #[test]
    fn a_gyro_bias_is_learned_in_the_warm_up_and_a_drift_settles_at_rate_times_tau() {
        // A 0.01 rad/s bias on r, the compass still: learned over LEARN_S even with no
        // warm-up, and over a longer warm-up: (nearly) nothing left.
        let b = 0.01f32;
        for warm_up in [0.0, 1.0, 2.0 * LEARN_S] {
            let learned = run(30.0, b, |_| 0.0, warm_up).sqrt();
            assert!(learned < 0.01 * b * TAU_S, "{warm_up}: {learned}");
        }
        // No statistic while learning (LEARN_S after the first compass sample, at 0).
        let mut seen = None;
        let mut h = HeadingDrift::new();
        for k in 0..(2.0 * LEARN_S * 1000.0) as u32 {
            let f = Frame {
                fresh: fresh::GYRO | if k % 10 == 0 { fresh::HEADING } else { 0 },
                ..Frame::default()
            };
            if h.update(&f, f.fresh, &pitched(0.0), 1e-3, false, false)
                .is_some()
                && seen.is_none()
            {
                seen = Some(k as f32 * 1e-3);
            }
        }
        let first = seen.unwrap();
        assert!((LEARN_S..LEARN_S + 0.03).contains(&first), "{first}");
        // Exactly: with a 0.5 s tick (sums exact in f32) the sample at LEARN_S ends the
        // learning, and the next one gives the first statistic.
        let mut h = HeadingDrift::new();
        let f = Frame {
            fresh: fresh::GYRO | fresh::HEADING,
            ..Frame::default()
        };
        let first = (0..40u32).find(|_| {
            h.update(&f, f.fresh, &pitched(0.0), 0.5, false, false)
                .is_some()
        });
        assert_eq!(first, Some((LEARN_S / 0.5) as u32 + 1));
        // A learning with one compass sample to learn from (the first only starts the
        // heading): no estimate, so the bias settles at b tau.
        let sparse = |t: f32| {
            if !(0.015..=LEARN_S).contains(&t) {
                0.0
            } else {
                f32::NAN
            }
        };
        // (26 s of tracking: 0.75 of b tau.)
        let one = run(30.0, b, sparse, 0.0).sqrt();
        let want = ramp_error(b, 30.0 - LEARN_S);
        assert!((one - want).abs() < 0.05 * want, "{one} {want}");
        // A compass drifting at 0.02 rad/s from 5 s, the gyro still: after 25 s, 0.76 of
        // 0.02 tau (past its peak, 0.85 at 14 s); absorbed after 5 minutes.
        let rho = 0.02f32;
        let drift = |t: f32| if t > 5.0 { rho * (t - 5.0) } else { 0.0 };
        let s = run(30.0, 0.0, drift, 1.0).sqrt();
        let want = ramp_error(rho, 25.0);
        assert!((s - want).abs() < 0.05 * want, "{s} {want}");
        let peak = ramp_error(rho, 14.0);
        assert!((0.84..0.86).contains(&(peak / (rho * TAU_S))), "{peak}");
        let s = run(305.0, 0.0, drift, 1.0).sqrt();
        assert!(s < 0.05 * rho * TAU_S, "{s}");
        // The smoothing: 50 ms after a 0.3 rad step, a tenth of it shows (0.3 (1 - e^-0.1)).
        let step = |t: f32| if t > 5.0 { 0.3 } else { 0.0 };
        let s = run(5.05, 0.0, step, 1.0).sqrt();
        assert!((0.02..0.04).contains(&s), "{s}");
        // A heading step decays over tau, then what it did to the bias over BIAS_TRACK_S:
        // 0.3 rad at 5 s, 20 s later under 6 % of it, 200 s later under 1 %.
        let s = run(25.0, 0.0, step, 1.0).sqrt();
        assert!(s < 0.3 * 0.06, "{s}");
        let s = run(205.0, 0.0, step, 1.0).sqrt();
        assert!(s < 0.3 * 0.01, "{s}");
    }
}
