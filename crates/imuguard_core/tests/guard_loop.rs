//! The guard in the closed loop of the simulator's Rust core: detection, isolation and
//! recovery on the paper vehicle, plus the no-panic / finite-output contract on bad frames.
//! Thresholds: the `[detector]` table of `python/imuguard/vehicles/presets/paper.toml`
//! (calibrated by `imuguard.sim.calibrate_detector`).

mod common;
use common::{params, sensors};

use imuguard_core::guard::fresh;
use imuguard_core::{
    DefaultGuard, DetectionState, DetectorConfig, DetectorKind, FeedbackSource, Frame, GuardConfig,
    Sensor,
};
use quadsim::sim::{Gains, Loop, Override, Readings, Reference};
use quadsim::{Vehicle, VehicleSpec};

const NOMINAL: [f32; 5] = [
    1.52805e-06,
    1.82679e-08,
    0.000199904,
    1.52066e-05,
    0.00324129,
];
const THRESHOLD: [f32; 5] = [13.0108, 19.1908, 26.6157, 3.11936, 13.2076];

fn detector(kind: DetectorKind) -> DetectorConfig {
    DetectorConfig {
        kind,
        nominal: NOMINAL,
        threshold: THRESHOLD,
        chatter_band: [0.00076319, 0.000772066, 0.00238082],
        ..DetectorConfig::default()
    }
}

struct Flight {
    isolated: Sensor,
    isolation_s: Option<f64>,
    survived: bool,
    max_error_after_attack: f64,
    recovering: bool,
}

/// Fly `seconds` hovering at 1 m with the guard in the loop; `attack(t, readings)` edits the
/// readings the flight software sees.
fn fly(cfg: GuardConfig, seconds: f64, seed: u64, attack: impl Fn(f64, &mut Readings)) -> Flight {
    let p = params();
    let spec = VehicleSpec::from(&p);
    let mut l = Loop::new(
        Vehicle::new(&spec).unwrap(),
        Vehicle::new(&spec).unwrap(),
        sensors(),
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
    for k in 1..=(seconds * 1000.0) as u64 {
        let t = k as f64 * 1e-3;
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
        let frame = Frame {
            t_us: (k * 1000) as u32,
            gyro: f32x3(r.gyro),
            accel: f32x3(r.accel),
            attitude: f32x3(last.fused),
            heading: r.heading as f32,
            position: f32x3(r.position),
            position_time_us: (r.position_time * 1e6).round() as u32,
            fresh: fr,
            u_prev: last.u.map(|x| x as f32),
        };
        let out = g.step(&frame);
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
        isolated: g.isolated(),
        isolation_s: g.isolation_us().map(|u| u as f64 * 1e-6),
        survived,
        max_error_after_attack: worst,
        recovering: g.recovering(),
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
fn gyro_bias_isolates_the_imu_and_the_recovery_holds_the_hover() {
    let f = fly(improved(), 15.0, 1, |t, r| {
        if t >= 5.0 {
            r.gyro[1] += 0.5;
        }
    });
    assert_eq!(f.isolated, Sensor::Imu);
    let ti = f.isolation_s.unwrap();
    assert!((5.0..5.05).contains(&ti), "isolated at {ti}");
    assert!(f.survived && f.recovering);
    assert!(
        f.max_error_after_attack < 0.1,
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
            // A 25 Hz resonance of 3 rad/s on the gyro (the acceptance attack).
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
    assert!((5.0..6.0).contains(&f.isolation_s.unwrap()));
    assert!(f.survived && !f.recovering);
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
        u_prev: [params().hover_command(); 4],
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
    f.u_prev = [f32::NAN; 4];
    let out = g.step(&f);
    assert_eq!(out.faults, fresh::GYRO | fresh::HEADING);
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
        assert!(out.feedback.attitude.iter().all(|x| x.is_finite()) || v.abs() > 1e29);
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
        Err(svsf_core::Error::InvalidConfig("threshold"))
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
    assert_eq!(
        read("chatter_band"),
        detector(DetectorKind::Paper).chatter_band.to_vec()
    );
}
