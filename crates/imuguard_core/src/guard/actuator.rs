//! The actuator test: is a rates anomaly a failing motor rather than a compromised IMU?
//!
//! A motor (or its propeller or ESC) delivering a fraction `1 - delta` of its thrust changes
//! the torques by `-delta u_K^2` times its mixer column, whatever the controller commands:
//! the model, driven by the commands, then predicts an angular acceleration that the gyro
//! does not see, by a persistent vector along motor K's column `h_K = [C_L m_1K / Jx,
//! C_L m_2K / Jy, C_D m_3K / Jz]` (rad/s^2 per unit `u^2`), and a thrust the accelerometer does
//! not see, by `delta u_K^2 C_L m_0K / m` (m/s^2, the specific force along body z less
//! negative). A compromised IMU does not do that: a bias is a step of the gyro (one tick of
//! large angular acceleration, then nothing), a resonance or noise has no persistent mean, and
//! neither moves the accelerometer's thrust; an arbitrary direction matches no motor.
//!
//! Per tick, over the current run of rates anomaly, the test sums the angular-acceleration
//! error times dt, `(gyro_k - gyro_{k-1}) - (x_prior - x_post_prev)[p, q, r]` (the gyro's
//! rate change against the model's, independent of the filter's gains) and its square, and the vertical specific-force error against its value before the run. The
//! decision, after `actuator_window` ticks of evidence:
//!
//! - **actuator K**: the mean error lies along one motor's loss direction (cos^2 >=
//!   [`COS2_MIN`]), is persistent (|mean|^2 / mean square >= [`CONSISTENCY_MIN`]), the loss
//!   `delta = -(mean . h_K) / (|h_K|^2 u_K^2)` is physical ([`DELTA_MIN`] to [`DELTA_MAX`]),
//!   and the accelerometer's thrust deficit agrees (within a factor [`THRUST_AGREE`]);
//! - **IMU** otherwise, and at once when one tick's error is beyond what a lost motor can
//!   cause ([`PEAK_FACTOR`] times the largest `|h_K| u_K^2`: a gyro step, a resonance), when
//!   the error points along no motor (cos^2 below [`COS2_REJECT`] for every motor) or when it
//!   needs more than a whole motor ([`DELTA_IMPOSSIBLE`]).
//!
//! Cost: a few dozen multiply-adds per tick during a run, the per-motor dot products only at
//! the decision (at most [`MAX_ROTORS`] of them); outside runs, one multiply-add (the
//! vertical baseline).

use svsf_core::{Model, Motors, MAX_ROTORS};

/// Smallest cos^2 between the mean error and the chosen motor's loss direction.
pub const COS2_MIN: f32 = 0.8;
/// Below this cos^2 for every motor, the error is no motor's: the IMU at once.
pub const COS2_REJECT: f32 = 0.4;
/// Smallest persistence |mean|^2 / mean square of the error over the run.
pub const CONSISTENCY_MIN: f32 = 0.5;
/// Smallest loss fraction called a motor fault.
pub const DELTA_MIN: f32 = 0.05;
/// Largest loss fraction (1 is a lost motor; the margin is for the model's errors).
pub const DELTA_MAX: f32 = 1.6;
/// A loss beyond this is no motor's (the IMU at once).
pub const DELTA_IMPOSSIBLE: f32 = 3.0;
/// One tick's error beyond this many times the largest a lost motor can cause is no motor's
/// (a gyro step or a resonance): the IMU at once.
pub const PEAK_FACTOR: f32 = 1.5;
/// The accelerometer's thrust deficit within this factor of the one the loss predicts.
pub const THRUST_AGREE: f32 = 3.0;
/// Time constant of the vertical specific-force baseline, s.
const BASELINE_S: f32 = 0.5;

/// What the test concluded about the current run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Verdict {
    /// Not enough evidence yet: wait.
    Wait,
    /// Not an actuator: the rates anomaly stands for the IMU.
    Imu,
    /// Motor `0` (index, PX4 order) delivers the fraction `1` of its thrust.
    Motor(usize, f32),
}

/// Motor `k`'s loss direction in the run's units (rate change per tick, rad/s, per unit
/// `u^2`: the torque column over the inertias, times dt, so the reject path divides nothing)
/// and its thrust over mass (m/s^2 per unit `u^2`).
#[inline(always)]
fn column(model: &Model, k: usize) -> [f32; 4] {
    let g = model.groups();
    let dt = model.dt();
    let c = model.mixer().column(k);
    [
        g.cl_over_jx * c[1] * dt,
        g.cl_over_jy * c[2] * dt,
        g.cd_over_jz * c[3] * dt,
        g.cl_over_m * c[0],
    ]
}

/// The test's state: the run's sums (the motors' directions come from the estimator's
/// model at the decision).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ActuatorTest {
    /// Per motor, the squared length of its loss direction `|h_K|^2` (the torque part of
    /// [`column`]; zeros past the rotor count), from the model at construction.
    hh: [f32; MAX_ROTORS],
    last_gyro: [f32; 3],
    have_gyro: bool,
    /// The model's rate change since the last gyro sample (rad/s), and the ticks it spans:
    /// a gyro slower than the loop is compared sample to sample.
    model_dr: [f32; 3],
    gap: u16,
    /// Ticks of the current run (with or without a gyro sample).
    age: u16,
    /// Vertical specific-force error, its slow baseline (m/s^2).
    fz_base: f32,
    fz_init: bool,
    /// The run: ticks, sums of the angular-acceleration error and of its square, and of the
    /// vertical error minus the baseline.
    n: u16,
    sum: [f32; 3],
    sum2: f32,
    /// The largest one-tick squared error of the run.
    peak2: f32,
    sum_fz: f32,
}

impl ActuatorTest {
    pub(super) fn new() -> Self {
        ActuatorTest {
            hh: [0.0; MAX_ROTORS],
            last_gyro: [0.0; 3],
            have_gyro: false,
            model_dr: [0.0; 3],
            gap: 0,
            age: 0,
            fz_base: 0.0,
            fz_init: false,
            n: 0,
            sum: [0.0; 3],
            sum2: 0.0,
            peak2: 0.0,
            sum_fz: 0.0,
        }
    }

    /// Take the motors' loss directions from the estimator's `model` (once, at set-up).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub(super) fn prepare(&mut self, model: &Model) {
        self.hh = [0.0; MAX_ROTORS];
        for (k, v) in self.hh.iter_mut().enumerate().take(model.mixer().count()) {
            let h = column(model, k);
            *v = h[0] * h[0] + h[1] * h[1] + h[2] * h[2];
        }
    }

    /// Forget everything (a new flight).
    pub(super) fn reset(&mut self) {
        self.have_gyro = false;
        self.fz_init = false;
        self.model_dr = [0.0; 3];
        self.gap = 0;
        self.clear();
    }

    /// Whether the run can still be decided: under 4 windows of gyro samples, and under 16
    /// windows of ticks (a run without gyro samples is not waited on for ever).
    #[inline]
    pub(super) fn deciding(&self, window: u16) -> bool {
        (self.n as u32) < 4 * window as u32 && (self.age as u32) < 16 * window as u32
    }

    /// End the run.
    pub(super) fn clear(&mut self) {
        self.n = 0;
        self.age = 0;
        self.sum = [0.0; 3];
        self.sum2 = 0.0;
        self.peak2 = 0.0;
        self.sum_fz = 0.0;
    }

    /// One tick: `gyro` (rad/s) when fresh, the model's rates before (`x_post` of the last
    /// tick) and after the prediction (`x_prior`), `accel_z` the accelerometer's specific
    /// force along body z (m/s^2, None when not fresh), the model's thrust over mass `a_thrust`
    /// (m/s^2, `C_L s_f / m` of the prediction), and whether a run is on (the rates anomaly
    /// being decided).
    #[inline]
    #[allow(clippy::too_many_arguments)] // the tick's values, each in a register
    pub(super) fn update(
        &mut self,
        gyro: Option<&[f32; 3]>,
        rates_before: &[f32; 3],
        rates_after: &[f32; 3],
        accel_z: Option<f32>,
        a_thrust: f32,
        run: bool,
        dt: f32,
    ) {
        if let Some(az) = accel_z {
            // Measured minus modelled specific force along body z (the model's is -a_thrust).
            let fz = az + a_thrust;
            if !self.fz_init {
                self.fz_base = fz;
                self.fz_init = true;
            }
            if run {
                self.sum_fz += fz - self.fz_base;
            } else {
                self.fz_base += (fz - self.fz_base) * (dt * (1.0 / BASELINE_S));
            }
        }
        if run {
            self.age = self.age.saturating_add(1);
        }
        for (d, (a, b)) in self
            .model_dr
            .iter_mut()
            .zip(rates_after.iter().zip(rates_before.iter()))
        {
            *d += a - b;
        }
        self.gap = self.gap.saturating_add(1);
        let Some(g) = gyro else {
            return;
        };
        if run && self.have_gyro {
            // (Per tick: the sums are of the rate change per tick, rad/s, over the ticks
            // since the last sample; the decision's directions and ratios do not depend on
            // the scale, its loss is divided by dt.)
            let per_tick = 1.0 / self.gap.max(1) as f32;
            let mut e2 = 0.0f32;
            #[allow(clippy::needless_range_loop)] // k indexes four arrays of the axis
            for k in 0..3 {
                let e = ((g[k] - self.last_gyro[k]) - self.model_dr[k]) * per_tick;
                self.sum[k] += e;
                e2 += e * e;
            }
            self.sum2 += e2;
            self.peak2 = fmath::max(e2, self.peak2); // (e2 NaN: the old peak)
            self.n = self.n.saturating_add(1);
        }
        self.last_gyro = *g;
        self.have_gyro = true;
        self.model_dr = [0.0; 3];
        self.gap = 0;
    }

    /// The verdict on the run so far, with `window` ticks of evidence required, the
    /// estimator's `model` and its rotor states `rotor` (normalised).
    #[inline]
    pub(super) fn verdict(&self, window: u16, model: &Model, rotor: &Motors) -> Verdict {
        if self.n == 0 {
            return Verdict::Wait;
        }
        // A step or a resonance: one tick beyond what any lost motor can cause, the IMU.
        // (Inline and at full speed: the tick that isolates the IMU is the worst tick.)
        let mut reach2 = 0.0f32;
        for (hh, u) in self.hh.iter().zip(rotor.iter()) {
            let u2 = u * u;
            reach2 = fmath::max(hh * u2 * u2, reach2);
        }
        if self.peak2 > PEAK_FACTOR * PEAK_FACTOR * reach2 {
            return Verdict::Imu;
        }
        self.decide(window, model, rotor)
    }

    /// The rest of [`ActuatorTest::verdict`], past the peak test (out of line: rare ticks).
    #[inline(never)]
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))]
    fn decide(&self, window: u16, model: &Model, rotor: &Motors) -> Verdict {
        let mx = model.mixer();
        let column = |k: usize| column(model, k);
        let inv_n = 1.0 / self.n as f32;
        let m = [
            self.sum[0] * inv_n,
            self.sum[1] * inv_n,
            self.sum[2] * inv_n,
        ];
        let m2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
        let ms = self.sum2 * inv_n;
        if !(m2 > 0.0 && ms > 0.0) {
            return if self.n >= window {
                Verdict::Imu
            } else {
                Verdict::Wait
            };
        }
        // The motor whose loss direction the mean error follows best (largest cos^2, compared
        // without dividing: dot_a^2 hh_b > dot_b^2 hh_a).
        let mut best = (0usize, 0.0f32, 1.0f32); // (motor, dot, hh) of the best so far
        for (k, &hh) in self.hh.iter().enumerate().take(mx.count()) {
            let h = column(k);
            let dot = m[0] * h[0] + m[1] * h[1] + m[2] * h[2];
            // A loss makes the error point against the column (less torque than modelled).
            if dot < 0.0 && hh > 0.0 && dot * dot * best.2 > best.1 * best.1 * hh {
                best = (k, dot, hh);
            }
        }
        let (k, dot, hh) = best;
        if dot >= 0.0 {
            return Verdict::Imu;
        }
        let cos2 = dot * dot / (hh * m2);
        let u2 = fmath::max(rotor.get(k).map_or(1.0, |u| u * u), 1.0e-3);
        let delta = -dot / (hh * u2);
        if cos2 < COS2_REJECT || delta > DELTA_IMPOSSIBLE {
            return Verdict::Imu;
        }
        if self.n < window {
            return Verdict::Wait;
        }
        let consistent = m2 >= CONSISTENCY_MIN * ms;
        // The accelerometer: the thrust deficit the loss implies, m/s^2 (positive).
        let want = delta * u2 * column(k)[3];
        let got = self.sum_fz * inv_n;
        let thrust = want > 0.0 && got * THRUST_AGREE >= want && got <= want * THRUST_AGREE;
        if cos2 >= COS2_MIN && consistent && (DELTA_MIN..=DELTA_MAX).contains(&delta) && thrust {
            Verdict::Motor(k, (1.0 - delta).clamp(0.0, 1.0))
        } else {
            Verdict::Imu
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use svsf_core::VehicleParams;

    const DT: f32 = 1e-3;

    fn model() -> Model {
        Model::new(VehicleParams::example_125g(), DT).unwrap()
    }

    /// Motor `k`'s loss direction (rad/s^2 per unit u^2) and thrust over mass (m/s^2).
    fn column(m: &Model, k: usize) -> [f32; 4] {
        let (g, c) = (m.groups(), m.mixer().column(k));
        [
            g.cl_over_jx * c[1],
            g.cl_over_jy * c[2],
            g.cd_over_jz * c[3],
            g.cl_over_m * c[0],
        ]
    }

    /// `ticks` ticks of a run whose gyro accelerates by `a` (rad/s^2) against a model that
    /// predicts none, the accelerometer `deficit` m/s^2 short of the model's thrust `thrust`,
    /// after `quiet` ticks outside any run (the baseline); `spike` adds to the first tick.
    fn feed(t: &mut ActuatorTest, a: [f32; 3], deficit: f32, ticks: u16, spike: [f32; 3]) {
        let thrust = 9.8;
        let still = [0.0; 3];
        let mut g = [0.0f32; 3];
        for _ in 0..50 {
            t.update(Some(&g), &still, &still, Some(-thrust), thrust, false, DT);
        }
        for k in 0..ticks {
            for i in 0..3 {
                g[i] += a[i] * DT + if k == 0 { spike[i] } else { 0.0 };
            }
            t.update(
                Some(&g),
                &still,
                &still,
                Some(-thrust + deficit),
                thrust,
                true,
                DT,
            );
        }
    }

    fn hover(m: &Model) -> Motors {
        let _ = m;
        [0.6; MAX_ROTORS]
    }

    /// The specific-force baseline's time constant is 0.5 s at every loop rate: a step of
    /// the specific force is 1 - 1/e of the way after 0.5 s.
    #[test]
    fn the_baseline_follows_the_tick() {
        for dt in [1e-3f32, 2.5e-3, 4e-3] {
            let mut t = ActuatorTest::new();
            t.update(None, &[0.0; 3], &[0.0; 3], Some(-9.0), 9.0, false, dt);
            for _ in 0..(0.5 / dt).round() as u32 {
                t.update(None, &[0.0; 3], &[0.0; 3], Some(-8.0), 9.0, false, dt);
            }
            assert!((t.fz_base - 0.632).abs() < 0.01, "{dt}: {}", t.fz_base);
        }
    }

    #[test]
    fn a_weak_motor_is_named_with_its_efficiency() {
        let m = model();
        let u = hover(&m);
        for k in 0..4 {
            let h = column(&m, k);
            let delta = 0.3f32;
            let a = [
                -delta * 0.36 * h[0],
                -delta * 0.36 * h[1],
                -delta * 0.36 * h[2],
            ];
            let mut t = ActuatorTest::new();
            t.prepare(&m);
            feed(&mut t, a, delta * 0.36 * h[3], 19, [0.0; 3]);
            assert_eq!(
                t.verdict(20, &m, &u),
                Verdict::Wait,
                "motor {k}: before the window"
            );
            feed(&mut t, a, delta * 0.36 * h[3], 1, [0.0; 3]);
            match t.verdict(20, &m, &u) {
                Verdict::Motor(j, e) => {
                    assert_eq!(j, k);
                    assert!((e - 0.7).abs() < 1e-3, "motor {k}: {e}");
                }
                v => panic!("motor {k}: {v:?}"),
            }
            // Forgotten once the run is cleared.
            t.clear();
            assert_eq!(t.verdict(20, &m, &u), Verdict::Wait);
        }
    }

    #[test]
    fn without_the_thrust_deficit_or_persistence_it_is_the_imu() {
        let m = model();
        let u = hover(&m);
        let h = column(&m, 0);
        let a = [-0.3 * 0.36 * h[0], -0.3 * 0.36 * h[1], -0.3 * 0.36 * h[2]];
        // The rate signature of motor 1, but the accelerometer sees no deficit.
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        feed(&mut t, a, 0.0, 20, [0.0; 3]);
        assert_eq!(t.verdict(20, &m, &u), Verdict::Imu);
        // A deficit three times too large is no loss of this motor either.
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        feed(&mut t, a, 10.0 * 0.3 * 0.36 * h[3], 20, [0.0; 3]);
        assert_eq!(t.verdict(20, &m, &u), Verdict::Imu);
        // A gain (the error along the column, not against it) is no loss.
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        feed(&mut t, a.map(|v| -v), 0.0, 20, [0.0; 3]);
        assert_eq!(t.verdict(20, &m, &u), Verdict::Imu);
    }

    #[test]
    fn a_step_or_an_odd_direction_is_the_imu_at_once() {
        let m = model();
        let u = hover(&m);
        // One tick beyond any motor's reach (a 0.5 rad/s gyro step on y): the IMU on tick 1.
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        feed(&mut t, [0.0; 3], 0.0, 1, [0.0, 0.5, 0.0]);
        assert_eq!(t.verdict(20, &m, &u), Verdict::Imu);
        // A persistent error about yaw alone matches no motor of the quad X.
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        feed(&mut t, [0.0, 0.0, 30.0], 0.0, 3, [0.0; 3]);
        assert_eq!(t.verdict(20, &m, &u), Verdict::Imu);
        // A small step then nothing: not persistent.
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        let h = column(&m, 0);
        let s = [-0.05 * h[0] * DT, -0.05 * h[1] * DT, -0.05 * h[2] * DT];
        feed(&mut t, [0.0; 3], 0.0, 20, s);
        assert_eq!(t.verdict(20, &m, &u), Verdict::Imu);
    }

    #[test]
    fn the_thrust_baseline_follows_outside_runs_only() {
        // A constant model misfit of the thrust (a wrong mass) is not a deficit: the baseline
        // takes it before the run.
        let m = model();
        let u = hover(&m);
        let h = column(&m, 2);
        let d = 0.3 * 0.36;
        let a = [-d * h[0], -d * h[1], -d * h[2]];
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        let thrust = 9.8;
        let still = [0.0; 3];
        let mut g = [0.0f32; 3];
        for _ in 0..2000 {
            t.update(
                Some(&g),
                &still,
                &still,
                Some(-thrust + 3.0),
                thrust,
                false,
                DT,
            );
        }
        // A brief transient just before the run moves a slow baseline (500 ticks) little.
        for _ in 0..5 {
            t.update(
                Some(&g),
                &still,
                &still,
                Some(-thrust + 6.0),
                thrust,
                false,
                DT,
            );
        }
        for _ in 0..20 {
            for i in 0..3 {
                g[i] += a[i] * DT;
            }
            let az = -thrust + 3.0 + d * h[3];
            t.update(Some(&g), &still, &still, Some(az), thrust, true, DT);
        }
        assert!(matches!(t.verdict(20, &m, &u), Verdict::Motor(2, _)));
        // A new flight forgets the run.
        t.reset();
        assert_eq!(t.verdict(20, &m, &u), Verdict::Wait);
        // The baseline starts at the first sample (a misfit present from the start).
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        let mut g = [0.0f32; 3];
        t.update(
            Some(&g),
            &still,
            &still,
            Some(-thrust + 3.0),
            thrust,
            false,
            DT,
        );
        for _ in 0..20 {
            for i in 0..3 {
                g[i] += a[i] * DT;
            }
            t.update(
                Some(&g),
                &still,
                &still,
                Some(-thrust + 3.0 + d * h[3]),
                thrust,
                true,
                DT,
            );
        }
        assert!(matches!(t.verdict(20, &m, &u), Verdict::Motor(2, _)));
        // The model's thrust changes during the run (the controller's reaction) and the
        // accelerometer follows it: only the motor's own deficit counts.
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        let mut g = [0.0f32; 3];
        for _ in 0..50 {
            t.update(Some(&g), &still, &still, Some(-thrust), thrust, false, DT);
        }
        for k in 0..20 {
            let model_thrust = thrust + 0.2 * k as f32;
            for i in 0..3 {
                g[i] += a[i] * DT;
            }
            let az = -model_thrust + d * h[3];
            t.update(Some(&g), &still, &still, Some(az), model_thrust, true, DT);
        }
        assert!(matches!(t.verdict(20, &m, &u), Verdict::Motor(2, _)));
        // Without a fresh gyro sample the run gathers nothing, and is not waited on for ever.
        let mut t = ActuatorTest::new();
        t.prepare(&m);
        for _ in 0..30 {
            t.update(None, &still, &still, None, thrust, true, DT);
        }
        assert_eq!(t.verdict(20, &m, &u), Verdict::Wait);
        assert!(t.deciding(20));
        for _ in 0..300 {
            t.update(None, &still, &still, None, thrust, true, DT);
        }
        assert!(!t.deciding(20));
    }
}
