//! The guard in the closed loop of the simulator's Rust core: detection, isolation and
//! recovery on the paper vehicle, plus the no-panic / finite-output contract on bad frames.
//! Thresholds: the `[detector]` table of `python/imuguard/vehicles/presets/paper.toml`
//! (calibrated by `imuguard.sim.calibrate_detector`).

mod common;
use common::{params, sensors};

use imuguard_core::guard::fresh;
use imuguard_core::{
    DefaultGuard, DetectionState, DetectorConfig, DetectorKind, FeedbackSource, Frame, GuardConfig,
    Rule, Sensor,
};
use quadsim::sim::{Gains, Loop, Override, Readings, Reference};
use quadsim::{Vehicle, VehicleSpec};

const NOMINAL: [f32; 5] = [
    1.52686e-06,
    1.85322e-08,
    0.000199609,
    1.52065e-05,
    0.00324451,
];
const THRESHOLD: [f32; 5] = [14.2584, 21.2437, 27.5525, 3.28315, 15.3045];
/// The long-window heading test (nominal rad^2, threshold) and the cross-check persistence.
const HEADING_DRIFT: [f32; 2] = [1.9904e-05, 43.2309];
const CROSS_PERSIST: u16 = 700;
const CROSS_IMPULSE: u16 = 480;
/// The INS step test: gain, innovation variance (m^2), fix interval (s), thresholds.
const INS_GAIN: [f32; 4] = [0.245496, 1.72466, -3.15965, -2.45683];
const INS_VAR: f32 = 3.31344e-07;
const INS_FIX_DT: f32 = 0.02;
const INS_THRESHOLD: [f32; 2] = [75.1793, 160.641];

fn detector(kind: DetectorKind) -> DetectorConfig {
    DetectorConfig {
        kind,
        nominal: NOMINAL,
        threshold: THRESHOLD,
        chatter_band: [0.000855664, 0.000871524, 0.00257458],
        heading_drift_nominal: HEADING_DRIFT[0],
        heading_drift_threshold: HEADING_DRIFT[1],
        cross_persist: CROSS_PERSIST,
        cross_impulse: CROSS_IMPULSE,
        ins_gain: INS_GAIN,
        ins_innovation_var: INS_VAR,
        ins_fix_dt: INS_FIX_DT,
        ins_threshold: INS_THRESHOLD,
        ..DetectorConfig::default()
    }
}

struct Flight {
    isolated: Sensor,
    /// The rule of the isolation (the diagnostics record's).
    rule: Rule,
    /// The failing motor the guard named (index) and its estimated efficiency.
    motor: Option<(usize, f32)>,
    isolation_s: Option<f64>,
    survived: bool,
    max_error_after_attack: f64,
    recovering: bool,
    /// Per group, the mean and the largest ratio over the ticks after 2 s.
    ratio_mean: [f64; 5],
    ratio_max: [f64; 5],
    /// While the recovery fed back: ticks its feedback was valid, ticks it was not, and ticks
    /// it was not with no reason given (`out.recovery.reason` READY); the reasons seen (bits).
    valid_ticks: usize,
    invalid_ticks: usize,
    unexplained: usize,
    reasons: u8,
    /// The health half a second before the attack (the IMU still trusted).
    health_before: imuguard_core::recovery::Health,
}

/// Fly `seconds` hovering at 1 m with the guard in the loop; `attack(t, readings)` edits the
/// readings the flight software sees.
fn fly(cfg: GuardConfig, seconds: f64, seed: u64, attack: impl Fn(f64, &mut Readings)) -> Flight {
    fly_with(cfg, seconds, seed, attack, &[], |_| {})
}

/// As [`fly`], with physical motor faults `(motor index, efficiency, onset s)`: from its
/// onset, the truth's motor delivers that fraction of its thrust and torque (faults of one
/// motor multiply); `edit` changes each frame before the guard sees it.
fn fly_with(
    cfg: GuardConfig,
    seconds: f64,
    seed: u64,
    attack: impl Fn(f64, &mut Readings),
    faults: &[(usize, f64, f64)],
    edit: impl Fn(&mut Frame),
) -> Flight {
    fly_sensors(cfg, sensors(), seconds, seed, attack, faults, edit)
}

/// As [`fly_with`] with the sensors `suite`.
fn fly_sensors(
    cfg: GuardConfig,
    suite: quadsim::sim::SensorSpec,
    seconds: f64,
    seed: u64,
    attack: impl Fn(f64, &mut Readings),
    faults: &[(usize, f64, f64)],
    edit: impl Fn(&mut Frame),
) -> Flight {
    let p = params();
    let spec = VehicleSpec::from(&p);
    let mut l = Loop::new(
        Vehicle::new(&spec).unwrap(),
        Vehicle::new(&spec).unwrap(),
        suite,
        Gains::default(),
        1e-3,
        [0.0, 0.0, -1.0],
        0.0,
        seed,
    )
    .unwrap();
    let mut g = DefaultGuard::new(p, cfg).unwrap();
    let rf = Reference {
        p: [0.0, 0.0, -1.0],
        ..Default::default()
    };
    let mut last = quadsim::sim::ControlOut::default();
    let mut worst: f64 = 0.0;
    let mut survived = true;
    let (mut ratio_sum, mut ratio_max, mut n_ratio) = ([0.0f64; 5], [0.0f64; 5], 0usize);
    let (mut valid_ticks, mut invalid_ticks, mut unexplained, mut reasons) = (0, 0, 0, 0u8);
    let mut health_before = Default::default();
    for k in 1..=(seconds * 1000.0) as u64 {
        let t = k as f64 * 1e-3;
        if faults.iter().any(|f| (t - f.2).abs() < 0.5e-3) {
            let mut eff = [1.0; 8];
            for &(m, e, onset) in faults {
                if onset <= t + 0.5e-3 {
                    eff[m] *= e;
                }
            }
            l.set_efficiency(&eff);
        }
        let mut r = l.physics(&[0.0; 3]);
        attack(t, &mut r);
        let f32x3 = |v: [f64; 3]| v.map(|x| x as f32);
        let mut fr = fresh::GYRO | fresh::ACCEL;
        // The fusion runs at 400 Hz.
        if (t * 400.0 + 1e-9).floor() != ((t - 1e-3) * 400.0 + 1e-9).floor() {
            fr |= fresh::ATTITUDE;
        }
        if r.heading_fresh {
            fr |= fresh::HEADING;
        }
        if r.position_fresh {
            fr |= fresh::POSITION;
        }
        if r.velocity_fresh {
            fr |= fresh::VELOCITY;
        }
        let frame = Frame {
            t_us: (k * 1000) as u32,
            gyro: f32x3(r.gyro),
            accel: f32x3(r.accel),
            attitude: f32x3(last.fused),
            heading: r.heading as f32,
            position: f32x3(r.position),
            position_time_us: (r.position_time * 1e6).round() as u32,
            velocity: f32x3(r.velocity),
            fresh: fr,
            u_prev: last.u.map(|x| x as f32),
        };
        let mut frame = frame;
        edit(&mut frame);
        let out = g.step(&frame);
        if (t - 4.5).abs() < 0.5e-3 {
            health_before = out.recovery;
        }
        if out.source == FeedbackSource::Recovery {
            if out.feedback.valid {
                valid_ticks += 1;
            } else {
                invalid_ticks += 1;
                reasons |= 1 << out.recovery.reason;
                if out.recovery.reason == imuguard_core::recovery::why::READY {
                    unexplained += 1;
                }
            }
            assert_eq!(out.feedback.valid, out.recovery.usable);
        }
        if t > 2.0 {
            for (i, r) in out.ratio.iter().enumerate() {
                ratio_sum[i] += *r as f64;
                ratio_max[i] = ratio_max[i].max(*r as f64);
            }
            n_ratio += 1;
        }
        assert!(out
            .feedback
            .attitude
            .iter()
            .chain(out.feedback.rates.iter())
            .chain(out.ratio.iter())
            .all(|v| v.is_finite()));
        let over = (out.source == FeedbackSource::Recovery).then(|| Override {
            attitude: out.feedback.attitude.map(|v| v as f64),
            rates: out.feedback.rates.map(|v| v as f64),
        });
        last = l.control(&r, &rf, over.as_ref());
        let x = l.truth();
        let tilt_cos = 1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8]);
        if tilt_cos < 0.0 || x[2] >= 0.0 {
            survived = false;
            break;
        }
        if t > 5.5 {
            let e = (x[0].powi(2) + x[1].powi(2) + (x[2] + 1.0).powi(2)).sqrt();
            worst = worst.max(e);
        }
    }
    Flight {
        rule: g.diagnostics().rule,
        motor: g.isolated_motor(),
        isolated: g.isolated(),
        isolation_s: g.isolation_us().map(|u| u as f64 * 1e-6),
        survived,
        max_error_after_attack: worst,
        recovering: g.recovering(),
        ratio_mean: ratio_sum.map(|v| v / n_ratio.max(1) as f64),
        ratio_max,
        valid_ticks,
        invalid_ticks,
        unexplained,
        reasons,
        health_before,
    }
}

fn improved() -> GuardConfig {
    GuardConfig::improved(1e-3, detector(DetectorKind::Innovation))
}

#[test]
fn nominal_flight_isolates_nothing() {
    for seed in [11, 12, 13] {
        let f = fly(improved(), 20.0, seed, |_, _| {});
        assert_eq!(f.isolated, Sensor::None, "seed {seed}");
        assert!(f.survived && !f.recovering);
    }
}

#[test]
fn the_nominal_statistics_are_what_the_calibration_found() {
    // The thresholds were calibrated (docs/fdi.md) so that each group's ratio averages 1 in
    // nominal flight and its peak stays under the threshold. On fixed flights (seeds 11-13,
    // 20 s) the statistics themselves are pinned: a bug that shifts them (a wrong window,
    // count, group or nominal) moves the mean off 1 or the peak out of its band.
    // The hover is gentler than the calibration suite (its figure-eights and waypoints bend
    // the fused attitude more): roll/pitch and the cross-check average below 1 here.
    // Measured means 0.98-1.04, 0.26-0.30, 0.98-1.02, 1.00, 0.46-0.48; peaks 4.8-6.2,
    // 0.74-0.90, 8.9-9.8, 1.9-2.2, 1.36-1.40.
    let mean_band = [(0.7, 1.4), (0.15, 0.5), (0.7, 1.4), (0.8, 1.25), (0.3, 0.7)];
    let peak_low = [2.0, 0.3, 4.0, 1.3, 0.7];
    for seed in [11, 12, 13] {
        let f = fly(improved(), 20.0, seed, |_, _| {});
        for g in 0..5 {
            let (m, p) = (f.ratio_mean[g], f.ratio_max[g]);
            let (lo, hi) = mean_band[g];
            assert!((lo..=hi).contains(&m), "seed {seed} group {g}: mean {m}");
            // Under the threshold (no false alarm), and not collapsed.
            let thr = THRESHOLD[g] as f64;
            assert!(
                p >= peak_low[g] && p < thr,
                "seed {seed} group {g}: peak {p} (threshold {thr})"
            );
        }
        assert_eq!(f.isolated, Sensor::None);
    }
}

#[test]
fn gyro_bias_isolates_the_imu_and_the_recovery_holds_the_hover() {
    let f = fly(improved(), 15.0, 1, |t, r| {
        if t >= 5.0 {
            r.gyro[1] += 0.5;
        }
    });
    assert_eq!(f.isolated, Sensor::Imu);
    let ti = f.isolation_s.unwrap();
    // Measured 5.002 s (persist: 3 ticks) and 5.1 mm over the 10 s after it.
    assert!((5.001..5.006).contains(&ti), "isolated at {ti}");
    assert!(f.survived && f.recovering);
    assert!(
        f.max_error_after_attack < 0.015,
        "{}",
        f.max_error_after_attack
    );
}

#[test]
fn without_recovery_the_isolated_imu_attack_is_only_reported() {
    let mut cfg = improved();
    cfg.recover = false;
    let f = fly(cfg, 8.0, 1, |t, r| {
        if t >= 5.0 {
            // A 25 Hz resonance of 3 rad/s on the gyro (the README's acceptance attack).
            let s = (2.0 * core::f64::consts::PI * 25.0 * t).sin();
            for v in r.gyro.iter_mut() {
                *v += 3.0 * s;
            }
        }
    });
    assert_eq!(f.isolated, Sensor::Imu);
    assert!(!f.recovering);
}

#[test]
fn position_bias_isolates_the_position_sensor() {
    let f = fly(improved(), 10.0, 2, |t, r| {
        if t >= 5.0 && r.position_fresh {
            r.position[0] += 0.5;
        }
    });
    assert_eq!(f.isolated, Sensor::Position);
    // Measured 5.007 s: the first fix after the onset, delivered 7 ms later.
    let ti = f.isolation_s.unwrap();
    assert!((5.004..5.020).contains(&ti), "isolated at {ti}");
    assert!(f.survived && !f.recovering);
}

/// The slow attacks (docs/fdi.md, "Slow attacks"): each new rule, and the same flight with
/// it off, so that a reversal of the decision fails here. Flies `attack` for `seconds` (seed
/// `seed`): with the rule, `with` isolated at a time within `at`; with `off` applied to the
/// guard, `without`.
fn flips(
    attack: impl Fn(f64, &mut Readings) + Copy,
    seconds: f64,
    seed: u64,
    (with, at): (Sensor, core::ops::Range<f64>),
    off: impl Fn(&mut GuardConfig),
    without: Sensor,
) {
    let f = fly(improved(), seconds, seed, attack);
    assert_eq!(f.isolated, with);
    let ti = f.isolation_s.unwrap();
    assert!(at.contains(&ti), "isolated at {ti}");
    let mut cfg = improved();
    off(&mut cfg);
    assert_eq!(fly(cfg, seconds, seed, attack).isolated, without);
}

#[test]
fn a_heading_drift_is_the_compass_through_the_long_window_test() {
    // Measured 6.13 s: 0.11 rad of spoofed heading. Without the test: not the compass
    // (nothing within 12 s).
    let drift = |t: f64, r: &mut Readings| {
        if t >= 5.0 {
            r.heading += 0.1 * (t - 5.0);
        }
    };
    let off = |c: &mut GuardConfig| c.detector.heading_drift_threshold = 1.0e30;
    flips(
        drift,
        12.0,
        3,
        (Sensor::Compass, 5.5..9.0),
        off,
        Sensor::None,
    );
}

#[test]
fn a_slow_heading_drift_is_the_compass_once_the_bias_is_learned_over_seconds() {
    // 0.01 rad/s from 5 s: within 1 s of bias learning it hid in the learning's error (the
    // roll/pitch + cross-check rule blamed the IMU after 36-40 s in the slow-attack grid);
    // learned over HEADING_DRIFT_LEARN_S, and the threshold calibrated for that, it is
    // named. Measured 9.5 s (seed 3); with the 1 s learning's calibration: nothing.
    let drift = |t: f64, r: &mut Readings| {
        if t >= 5.0 {
            r.heading += 0.01 * (t - 5.0);
        }
    };
    let f = fly(improved(), 25.0, 3, drift);
    assert_eq!(f.isolated, Sensor::Compass);
    let ti = f.isolation_s.unwrap();
    assert!((6.0..20.0).contains(&ti), "isolated at {ti}");
}

#[test]
fn a_position_drift_onset_is_the_position_not_the_imu() {
    // The spoofed position steps into a 0.3 m/s drift: the position-derived attitude jumps
    // before the fused attitude moves (the cross-check leads), then the vehicle's reaction
    // bends the fused attitude. Without the lead rule the roll/pitch + cross-check rule blamed
    // the IMU. Measured 5.41 s: the cross-check's anomaly cleared, the impulse over.
    let drift = |t: f64, r: &mut Readings| {
        if t >= 5.0 {
            r.position[0] += 0.3 * (t - 5.0);
        }
    };
    let off = |c: &mut GuardConfig| c.detector.cross_persist = 0;
    flips(
        drift,
        7.0,
        4,
        (Sensor::Position, 5.1..6.0),
        off,
        Sensor::Imu,
    );
}

#[test]
fn a_slow_accelerometer_ramp_is_the_imu_through_the_persistent_cross_check() {
    // The fused attitude bends with the ramp too slowly for the roll/pitch test; the
    // cross-check alone stays up. Measured 6.29 s (1 m/s^2 at 4.0 s; the cross-check alone
    // over its threshold for the 0.7 s before).
    let ramp = |t: f64, r: &mut Readings| {
        if t >= 3.0 {
            r.accel[0] += 1.0 * (t - 3.0);
        }
    };
    let off = |c: &mut GuardConfig| c.detector.cross_persist = 0;
    flips(ramp, 10.0, 5, (Sensor::Imu, 4.5..8.0), off, Sensor::None);
}

#[test]
fn monitor_only_never_isolates() {
    let mut cfg = improved();
    cfg.fdi = false;
    let f = fly(cfg, 8.0, 3, |t, r| {
        if t >= 5.0 {
            r.gyro[1] += 0.5;
        }
    });
    assert_eq!(f.isolated, Sensor::None);
}

fn frame(k: u32) -> Frame {
    Frame {
        t_us: k * 1000,
        attitude: [0.0; 3],
        fresh: fresh::GYRO | fresh::ACCEL | fresh::ATTITUDE,
        u_prev: [params().hover_command(); 8],
        ..Frame::default()
    }
}

#[test]
fn warmup_then_nominal_then_bad_samples_are_faults_not_nan() {
    let mut g = DefaultGuard::new(params(), improved()).unwrap();
    let warm = improved().detector.warmup;
    for k in 1..=warm {
        assert_eq!(g.step(&frame(k)).state, DetectionState::Warmup);
    }
    let mut f = frame(warm + 1);
    f.gyro = [f32::NAN, 0.0, 0.0];
    f.heading = f32::INFINITY;
    f.fresh |= fresh::HEADING;
    f.u_prev = [f32::NAN; 8];
    let out = g.step(&f);
    assert_eq!(
        out.faults,
        fresh::GYRO | fresh::HEADING | imuguard_core::guard::FAULT_MOTORS
    );
    assert!(out.ratio.iter().all(|v| v.is_finite()));
    // A stale (not fresh) non-finite channel is not a fault: it was not read.
    let mut f = frame(warm + 2);
    f.position = [f32::NAN; 3];
    assert_eq!(g.step(&f).faults, 0);
    for v in [f32::MAX, -f32::MAX, f32::MIN_POSITIVE / 2.0, 1e30] {
        let mut f = frame(warm + 3);
        f.gyro = [v; 3];
        f.attitude = [v; 3];
        f.position = [v; 3];
        f.fresh |= fresh::POSITION;
        let out = g.step(&f);
        assert!(out.ratio.iter().all(|x| x.is_finite()));
        assert!(out.feedback.attitude.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn isolation_latches_until_reset() {
    let mut g = DefaultGuard::new(params(), improved()).unwrap();
    for k in 1..=1500 {
        g.step(&frame(k));
    }
    assert_eq!(g.isolated(), Sensor::None);
    for k in 1501..=1520 {
        let mut f = frame(k);
        f.gyro = [0.0, 2.0, 0.0];
        g.step(&f);
    }
    assert_eq!(g.isolated(), Sensor::Imu);
    // Back to consistent readings: still isolated (latched), feedback from the recovery.
    for k in 1521..=3000 {
        let out = g.step(&frame(k));
        assert_eq!(out.state, DetectionState::Isolated);
        assert_eq!(out.source, FeedbackSource::Recovery);
    }
    g.reset();
    assert_eq!(g.isolated(), Sensor::None);
    assert_eq!(g.step(&frame(1)).state, DetectionState::Warmup);
}

#[test]
fn bad_configuration_is_an_error_naming_the_field() {
    let mut cfg = improved();
    cfg.detector.threshold[2] = f32::NAN;
    assert!(matches!(
        DefaultGuard::new(params(), cfg),
        Err(svsf_core::Error::InvalidConfig(svsf_core::Field::Threshold))
    ));
    let mut cfg = improved();
    cfg.detector.persist = 0;
    assert!(DefaultGuard::new(params(), cfg).is_err());
    let mut cfg = improved();
    cfg.recovery.dt = 2e-3;
    assert!(DefaultGuard::new(params(), cfg).is_err());
}

#[test]
fn thresholds_here_are_the_presets() {
    let toml = include_str!("../../../python/imuguard/vehicles/presets/paper.toml");
    let read = |name: &str| -> Vec<f32> {
        let line = toml
            .lines()
            .find(|l| l.starts_with(&format!("{name} = [")))
            .unwrap_or_else(|| panic!("{name} missing in paper.toml"));
        let inner = &line[line.find('[').unwrap() + 1..line.find(']').unwrap()];
        inner
            .split(',')
            .map(|v| v.trim().parse().unwrap())
            .collect()
    };
    assert_eq!(read("nominal"), NOMINAL.to_vec());
    assert_eq!(read("threshold"), THRESHOLD.to_vec());
    let one = |name: &str| -> f32 {
        let line = toml
            .lines()
            .find(|l| l.starts_with(&format!("{name} = ")))
            .unwrap_or_else(|| panic!("{name} missing in paper.toml"));
        let v = line.split('=').nth(1).unwrap().split('#').next().unwrap();
        v.trim().parse().unwrap()
    };
    assert_eq!(one("heading_drift_nominal"), HEADING_DRIFT[0]);
    assert_eq!(one("heading_drift_threshold"), HEADING_DRIFT[1]);
    assert_eq!(one("cross_persist"), CROSS_PERSIST as f32);
    assert_eq!(one("cross_impulse"), CROSS_IMPULSE as f32);
    assert_eq!(read("ins_gain"), INS_GAIN.to_vec());
    assert_eq!(one("ins_innovation_var"), INS_VAR);
    assert_eq!(one("ins_fix_dt"), INS_FIX_DT);
    assert_eq!(read("ins_threshold"), INS_THRESHOLD.to_vec());
    assert_eq!(
        read("chatter_band"),
        detector(DetectorKind::Paper).chatter_band.to_vec()
    );
}

/// What each detector preset isolates for the README's attacks (onset 5 s), how fast, and
/// what the vehicle does then: the decision table of README and docs/fdi.md, in the closed
/// loop with the simulator's own attitude filter (an accelerometer attack bends the fused
/// attitude). Bounds: 2-3x the values measured on seeds 1 and 2 (in the comments).
#[test]
fn each_preset_isolates_what_the_docs_say() {
    let residual_only = {
        let mut c = improved();
        c.detector.kind = DetectorKind::ResidualOnly;
        c
    };
    let paper = GuardConfig::paper(1e-3, detector(DetectorKind::Paper));
    type Attack = fn(f64, &mut Readings);
    let gyro: Attack = |t, r| {
        if t >= 5.0 {
            r.gyro[1] += 0.5
        }
    };
    let position: Attack = |t, r| {
        if t >= 5.0 && r.position_fresh {
            r.position[0] += 0.5
        }
    };
    let accel: Attack = |t, r| {
        if t >= 5.0 {
            r.accel[0] += 5.0
        }
    };
    let heading: Attack = |t, r| {
        if t >= 5.0 && r.heading_fresh {
            r.heading += 0.5
        }
    };
    // (preset, attack, isolated, isolation after onset s (lo, hi), survives, error max m (lo, hi))
    type Row = (&'static str, Attack, Sensor, (f64, f64), bool, (f64, f64));
    let ro = residual_only;
    #[rustfmt::skip]
    let rows: [(GuardConfig, Row); 12] = [
        // default: gyro 2 ms, 5-12 mm; position 7 ms (the first fix after the onset), the
        // vehicle follows the spoofed fix (no second position source): 0.54-0.55 m;
        // accelerometer through the cross-check 478 ms (it needs the fit and `confirm` ticks:
        // never under 50 ms), 0.25-0.26 m moved before it; heading 2 ms, 8-11 mm.
        (improved(), ("gyro", gyro, Sensor::Imu, (0.001, 0.006), true, (0.0, 0.035))),
        (improved(), ("position", position, Sensor::Position, (0.004, 0.020), true, (0.4, 1.1))),
        (improved(), ("accel", accel, Sensor::Imu, (0.05, 1.0), true, (0.05, 0.6))),
        (improved(), ("heading", heading, Sensor::Compass, (0.001, 0.006), true, (0.0, 0.035))),
        // residual-only: as default, but the accelerometer attack at once through roll/pitch
        // (7 ms, 6-12 mm).
        (ro, ("gyro", gyro, Sensor::Imu, (0.001, 0.006), true, (0.0, 0.035))),
        (ro, ("position", position, Sensor::Position, (0.004, 0.020), true, (0.4, 1.1))),
        (ro, ("accel", accel, Sensor::Imu, (0.004, 0.020), true, (0.0, 0.035))),
        (ro, ("heading", heading, Sensor::Compass, (0.001, 0.006), true, (0.0, 0.035))),
        // paper: chattering names the IMU for the gyro bias (7 ms), but also for the position
        // (8-9 ms) and heading (12-14 ms) biases; the accelerometer attack shows no
        // chattering and is put on the position sensor after `confirm` (56 ms), the vehicle
        // pushed 0.84-0.85 m. Its plain recovery loses the vehicle every time.
        (paper, ("gyro", gyro, Sensor::Imu, (0.003, 0.020), false, (0.0, 1.0e9))),
        (paper, ("position", position, Sensor::Imu, (0.004, 0.025), false, (0.0, 1.0e9))),
        (paper, ("accel", accel, Sensor::Position, (0.050, 0.150), true, (0.5, 2.0))),
        (paper, ("heading", heading, Sensor::Imu, (0.005, 0.040), false, (0.0, 1.0e9))),
    ];
    for (cfg, (name, attack, sensor, (t_lo, t_hi), survives, (e_lo, e_hi))) in rows {
        let kind = cfg.detector.kind;
        let f = fly(cfg, 8.0, 1, attack);
        let what = format!("{kind:?} {name}");
        assert_eq!(f.isolated, sensor, "{what}");
        let after = f.isolation_s.unwrap() - 5.0;
        assert!(
            (t_lo..=t_hi).contains(&after),
            "{what}: isolated {after} s after the onset"
        );
        assert_eq!(f.survived, survives, "{what}");
        assert_eq!(f.recovering, sensor == Sensor::Imu, "{what}");
        if survives {
            let e = f.max_error_after_attack;
            assert!((e_lo..=e_hi).contains(&e), "{what}: error max {e} m");
        }
    }
}

#[test]
fn a_weak_motor_is_an_actuator_fault_not_the_imu() {
    // Each motor of the quad X at 70 % from 5 s (after the heading test's learning):
    // "actuator", that motor, its efficiency estimated within 0.05, within 0.1 s, and the
    // vehicle keeps its IMU feedback and flies. Still "actuator" 5 s later: the fault's
    // aftermath bends the fused attitude, and the slow-attack rules that read it over seconds
    // (the heading drift, the cross-check's timing) are held until it ends, the heading test
    // for good once a motor is named; without that the compass was named after ~1 s.
    for m in 0..4 {
        let f = fly_with(
            GuardConfig::improved(1e-3, detector(DetectorKind::Innovation)),
            10.0,
            11 + m as u64,
            |_, _| {},
            &[(m, 0.7, 5.0)],
            |_| {},
        );
        assert_eq!(f.isolated, Sensor::Actuator, "motor {m}");
        assert_eq!(f.rule, Rule::Motor, "motor {m}");
        let (k, e) = f.motor.expect("a motor named");
        assert_eq!(k, m);
        assert!((e - 0.7).abs() < 0.05, "motor {m}: efficiency {e}");
        let dt = f.isolation_s.unwrap() - 5.0;
        assert!((0.0..0.1).contains(&dt), "motor {m}: {dt} s");
        assert!(f.survived && !f.recovering, "motor {m}");
    }
}

#[test]
fn without_the_actuator_test_a_weak_motor_is_blamed_on_the_imu() {
    // The decision the actuator test changes (and the reason for it): the same fault with the
    // test off isolates the IMU at once and hands the controller the IMU-free recovery.
    let d = DetectorConfig {
        actuator_window: 0,
        ..detector(DetectorKind::Innovation)
    };
    let f = fly_with(
        GuardConfig::improved(1e-3, d),
        4.0,
        11,
        |_, _| {},
        &[(0, 0.7, 3.0)],
        |_| {},
    );
    assert_eq!(f.isolated, Sensor::Imu);
    assert!(f.motor.is_none() && f.recovering);
}

#[test]
fn a_gyro_ramp_that_mimics_a_motor_is_still_the_imu() {
    // A gyro attack shaped as motor 1's loss (the rate changing along its column by what a
    // 30 % loss gives at hover, 74 rad/s^2): direction and persistence match a motor, but the
    // accelerometer shows no thrust deficit, so it is the IMU's.
    let p = params();
    let mx = p.mixer().unwrap();
    let c = mx.column(0);
    let u2 = p.hover_command().powi(2);
    let a = [
        -0.3 * u2 * p.thrust_coeff * c[1] / p.jx,
        -0.3 * u2 * p.thrust_coeff * c[2] / p.jy,
        -0.3 * u2 * p.drag_torque_coeff * c[3] / p.jz,
    ];
    let f = fly(
        GuardConfig::improved(1e-3, detector(DetectorKind::Innovation)),
        4.0,
        5,
        move |t, r| {
            if t >= 3.0 {
                for (g, ak) in r.gyro.iter_mut().zip(a.iter()) {
                    *g += *ak as f64 * (t - 3.0);
                }
            }
        },
    );
    assert_eq!(f.isolated, Sensor::Imu);
    assert!(f.motor.is_none());
}

#[test]
fn without_the_accelerometer_a_weak_motor_cannot_be_confirmed() {
    // The same fault with the accelerometer's samples not fresh (their values still in the
    // frame): the thrust deficit is not evidence, so the rates anomaly is the IMU's. With
    // the gyro not fresh while the fault starts, there is no rate evidence either.
    let cfg = || GuardConfig::improved(1e-3, detector(DetectorKind::Innovation));
    let stale_accel = |f: &mut Frame| {
        if f.t_us >= 2_900_000 {
            f.fresh &= !fresh::ACCEL;
        }
    };
    let f = fly_with(cfg(), 4.0, 11, |_, _| {}, &[(0, 0.7, 3.0)], stale_accel);
    assert_eq!(f.isolated, Sensor::Imu);
    assert!(f.motor.is_none());
    // With both fresh (the same seed): the actuator.
    let f = fly_with(cfg(), 4.0, 11, |_, _| {}, &[(0, 0.7, 3.0)], |_| {});
    assert_eq!(f.motor.map(|m| m.0), Some(0));
}

#[test]
fn the_same_motor_weakening_again_is_refined_and_another_motor_is_not_modelled() {
    let cfg = || GuardConfig::improved(1e-3, detector(DetectorKind::Innovation));
    // Motor 1 at 70 % from 3 s, then at 70 % of that (49 %) from 4 s: still "actuator",
    // motor 1, its efficiency refined to about 0.49.
    let f = fly_with(
        cfg(),
        5.0,
        11,
        |_, _| {},
        &[(0, 0.7, 3.0), (0, 0.7, 4.0)],
        |_| {},
    );
    assert_eq!(f.isolated, Sensor::Actuator);
    let (k, e) = f.motor.unwrap();
    assert_eq!(k, 0);
    assert!((e - 0.49).abs() < 0.05, "refined efficiency {e}");
    // A second motor failing (motor 3 from 4 s): one weak motor is modelled at a time, so
    // its rates anomaly is the IMU's rule, and motor 1 stays the one named.
    let f = fly_with(
        cfg(),
        5.0,
        11,
        |_, _| {},
        &[(0, 0.7, 3.0), (2, 0.5, 4.0)],
        |_| {},
    );
    assert_eq!(f.isolated, Sensor::Imu);
    assert_eq!(f.motor.map(|m| m.0), Some(0));
}

#[test]
fn after_a_motor_is_named_the_sensors_are_tested_again() {
    let cfg = || GuardConfig::improved(1e-3, detector(DetectorKind::Innovation));
    // A position bias once the rates anomaly of a motor fault (at 3 s) has cleared: the
    // position sensor, at once (the wait after the actuator isolation has ended).
    let f = fly_with(
        cfg(),
        4.0,
        11,
        |t, r| {
            if t >= 3.38 && r.position_fresh {
                r.position[0] += 0.5;
            }
        },
        &[(0, 0.7, 3.0)],
        |_| {},
    );
    assert_eq!(f.isolated, Sensor::Position);
    let dt = f.isolation_s.unwrap() - 3.38;
    assert!((0.0..0.03).contains(&dt), "{dt} s");
    assert_eq!(f.motor.map(|m| m.0), Some(0));
    // A gyro resonance right after the fault, while its rates anomaly is still held: the
    // IMU, once the wait (twice the release count) is over.
    let f = fly_with(
        cfg(),
        4.5,
        11,
        |t, r| {
            if t >= 3.1 {
                let a = 3.0 * (2.0 * std::f64::consts::PI * 25.0 * (t - 3.1)).sin();
                for g in r.gyro.iter_mut() {
                    *g += a;
                }
            }
        },
        &[(0, 0.7, 3.0)],
        |_| {},
    );
    assert_eq!(f.isolated, Sensor::Imu);
    let t = f.isolation_s.unwrap();
    assert!(t > 3.1 && t < 3.6, "{t} s");
}

#[test]
fn a_weak_motor_is_named_with_a_slower_gyro() {
    // A gyro sample every other tick (500 Hz in the 1 kHz loop): the actuator test compares
    // the gyro sample to sample and needs 40 ticks for its 20 samples, within its bounds, and
    // names the motor. (A later IMU isolation follows on this loop: the thresholds were
    // calibrated with a gyro every tick. Known limit, docs/fdi.md.)
    let f = fly_with(
        GuardConfig::improved(1e-3, detector(DetectorKind::Innovation)),
        4.0,
        11,
        |_, _| {},
        &[(0, 0.7, 3.0)],
        |f| {
            if f.t_us >= 2_500_000 && (f.t_us / 1000) % 2 == 1 {
                f.fresh &= !fresh::GYRO;
                f.gyro = [0.0; 3]; // not fresh: not to be read
            }
        },
    );
    assert_eq!(f.motor.map(|m| m.0), Some(0));
}

/// The two cases, with the C library's default recovery (its history covers 106 ms):
/// 25 Hz position (the fit's lag 120 ms) and 50 ms of delay at 50 Hz. Either the recovery
/// works, or its health says why it does not, before the attack (the IMU still trusted) and
/// on every tick its feedback is not valid; never `valid = false` with no reason. With the
/// history spaced for the sensor (`RecoveryConfig::history_spacing_us`, what
/// `imuguard.RecoveryConfig.for_position_sensor` sets), both fly.
#[test]
fn at_25_hz_or_50_ms_late_the_recovery_works_or_says_why_not() {
    use imuguard_core::recovery::why;
    let resonance = |t: f64, r: &mut Readings| {
        if t >= 5.0 {
            let s = (2.0 * std::f64::consts::PI * 25.0 * (t - 5.0)).sin();
            r.gyro[0] += 3.0 * s;
            r.gyro[1] += 3.0 * s;
            r.accel[0] += 5.0 * s;
        }
    };
    // (rate, delay, the fit's lag)
    for (rate, delay, lag) in [(25.0, 0.025, 0.120), (50.0, 0.050, 0.060)] {
        let mut suite = sensors();
        suite.position_rate_hz = rate;
        suite.position_delay_s = delay;
        let f = fly_sensors(improved(), suite, 8.0, 3, resonance, &[], |_| {});
        assert_eq!(f.isolated, Sensor::Imu, "{rate} Hz");
        assert_eq!(f.unexplained, 0, "{rate} Hz: not valid with no reason");
        // The default history (56 entries, one per 2 ms tick once recovering: 110 ms) does
        // not reach back over the lag and the delay (145 and 110 ms): said before the attack
        // (the IMU trusted), and after it, on every tick the feedback is not valid.
        let h = f.health_before;
        assert!(
            !h.ready && h.reason == why::FIT_TOO_OLD && h.skipped > 10,
            "{rate} Hz: {h:?}"
        );
        assert!(
            f.invalid_ticks > 0 && f.reasons & (1 << why::FIT_TOO_OLD) != 0,
            "{rate} Hz"
        );
        // Spaced for the sensor (1.25 x (lag + delay) over the 56 entries): it flies.
        let mut cfg = improved();
        cfg.recovery.history_spacing_us = (1.25e6 * (lag + delay) / 56.0) as u32;
        let f = fly_sensors(cfg, suite, 8.0, 3, resonance, &[], |_| {});
        let h = f.health_before;
        assert!(h.ready && h.reason == why::READY, "{rate} Hz spaced: {h:?}");
        assert!(f.survived && f.recovering, "{rate} Hz spaced");
        assert_eq!(f.unexplained, 0);
        // Valid from the first correction on: within the fit's window of the isolation.
        assert!(
            f.valid_ticks as f64 > 0.9 * 3000.0,
            "{rate} Hz: {} valid",
            f.valid_ticks
        );
        assert!(
            f.max_error_after_attack < 0.3,
            "{rate} Hz: {}",
            f.max_error_after_attack
        );
    }
}
