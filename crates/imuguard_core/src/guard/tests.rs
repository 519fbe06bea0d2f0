//! The guard's decisions, pinned one by one (white-box: the detector's counters and rules are
//! driven directly where a flight could not set them exactly). Every expected value here is
//! written from the rules as the module docs and docs/fdi.md state them, not read back from
//! the code. The closed-loop behaviour is in `tests/guard_loop.rs`.

extern crate std;

use super::*;
use crate::recovery::RecoveryMode;
use core::mem::MaybeUninit;
use detector::DRIFT_HOLD_S;
use std::boxed::Box;
use std::vec::Vec;
use svsf_core::{Error, Field};
// The paper preset's parameters, shared with the integration tests.
#[path = "../../tests/common/mod.rs"]
mod common;
use common::params;

const P: usize = GROUP_POSITION;
const RP: usize = GROUP_ROLL_PITCH;
const HD: usize = GROUP_HEADING;
const RT: usize = GROUP_RATES;
const CR: usize = GROUP_CROSS;

/// Small, distinct counts so that an off-by-one in any of them shows.
fn detector(kind: DetectorKind) -> DetectorConfig {
    DetectorConfig {
        kind,
        nominal: [1.0; GROUPS],
        threshold: [10.0, 20.0, 30.0, 40.0, 50.0],
        chatter_band: [1.0e30; 3],
        persist: 3,
        release: 5,
        confirm: 4,
        imu_confirm: 0,
        // (The rule's own tests; the actuator test has its own, on flights: guard_loop.rs.)
        actuator_window: 0,
        warmup: 10,
        heading_drift_nominal: 1.0,
        heading_drift_threshold: 60.0,
        // (The cross-check's lead and persistence rules: their own tests, with it set.)
        cross_persist: 0,
        cross_impulse: 0,
        // (The INS step test: its own tests, ins.rs.)
        ..DetectorConfig::default()
    }
}

/// The improved guard with the rule `kind` (the presets set their own rule).
fn guard(kind: DetectorKind) -> DefaultGuard {
    let mut cfg = GuardConfig::improved(1e-3, detector(kind));
    cfg.detector.kind = kind;
    DefaultGuard::new(params(), cfg).unwrap()
}

fn bits(groups: &[usize]) -> u8 {
    groups.iter().fold(0, |a, g| a | (1 << g))
}

/// `isolate` with the anomaly bits of `groups` and the chattering bits `ch`.
fn isolate_with(g: &mut DefaultGuard, groups: &[usize], ch: u8) -> Sensor {
    g.detector.anomaly = bits(groups);
    g.detector.isolate(&g.cfg, &g.ratio, ch)
}

// ---------------------------------------------------------------- the innovation rule

#[test]
fn innovation_rule_names_the_sensor_of_each_group() {
    // docs/fdi.md: rates -> IMU first, then position, then heading; each anomaly alone and
    // with the lower-priority ones beside it.
    let cases: &[(&[usize], Sensor)] = &[
        (&[RT], Sensor::Imu),
        (&[RT, P], Sensor::Imu),
        (&[RT, P, HD, RP, CR], Sensor::Imu),
        (&[P], Sensor::Position),
        (&[P, HD], Sensor::Position),
        (&[P, RP, CR], Sensor::Position),
        (&[HD], Sensor::Compass),
        (&[HD, RP], Sensor::Compass),
        (&[HD, RP, CR], Sensor::Compass),
        (&[RP], Sensor::None),
        (&[CR], Sensor::None),
        (&[], Sensor::None),
    ];
    for (groups, want) in cases {
        let mut g = guard(DetectorKind::Innovation);
        assert_eq!(isolate_with(&mut g, groups, 0), *want, "{groups:?}");
        // The chattering is not read by this rule.
        let mut g = guard(DetectorKind::Innovation);
        assert_eq!(
            isolate_with(&mut g, groups, 0b111),
            *want,
            "{groups:?} chattering"
        );
    }
}

#[test]
fn innovation_rule_needs_roll_pitch_and_cross_check_for_confirm_ticks() {
    let mut g = guard(DetectorKind::Innovation);
    let confirm = g.cfg.detector.confirm;
    for k in 1..confirm {
        assert_eq!(isolate_with(&mut g, &[RP, CR], 0), Sensor::None, "tick {k}");
    }
    assert_eq!(isolate_with(&mut g, &[RP, CR], 0), Sensor::Imu);

    // An interruption (roll/pitch alone, or nothing) starts the count again.
    for interruption in [&[RP][..], &[CR][..], &[][..]] {
        let mut g = guard(DetectorKind::Innovation);
        for _ in 1..confirm {
            assert_eq!(isolate_with(&mut g, &[RP, CR], 0), Sensor::None);
        }
        assert_eq!(isolate_with(&mut g, interruption, 0), Sensor::None);
        for k in 1..confirm {
            assert_eq!(
                isolate_with(&mut g, &[RP, CR], 0),
                Sensor::None,
                "{interruption:?}: tick {k} after the interruption"
            );
        }
        assert_eq!(isolate_with(&mut g, &[RP, CR], 0), Sensor::Imu);
    }
}

/// One detector tick with the groups of `over` at twice their threshold and the rest at
/// zero, then the rule's decision.
fn tick_with(g: &mut DefaultGuard, over: &[usize]) -> Sensor {
    let d = g.cfg.detector;
    let mut ratio = [0.0f32; GROUPS];
    for &k in over {
        ratio[k] = 2.0 * d.threshold[k];
    }
    g.detector.update(&ratio, 0.0, &d);
    g.detector.isolate(&g.cfg, &ratio, 0)
}

/// One detector tick with the groups of `over` at twice their threshold (the rest at zero)
/// and the heading drift at `drift` times its threshold, then the rule's decision.
fn tick_drift(g: &mut DefaultGuard, over: &[usize], drift: f32) -> Sensor {
    let d = g.cfg.detector;
    let mut ratio = [0.0f32; GROUPS];
    for &k in over {
        ratio[k] = 2.0 * d.threshold[k];
    }
    g.detector
        .update(&ratio, drift * d.heading_drift_threshold, &d);
    g.detector.isolate(&g.cfg, &ratio, 0)
}

#[test]
fn the_heading_drift_names_the_compass_under_the_innovation_rule_only() {
    let persist = detector(DetectorKind::Innovation).persist as usize;
    let hold = (DRIFT_HOLD_S / 1e-3).round() as usize; // (1 kHz)
    let mut g = guard(DetectorKind::Innovation);
    for k in 1..persist {
        assert_eq!(tick_drift(&mut g, &[], 2.0), Sensor::None, "tick {k}");
    }
    // The anomaly rises, then stands DRIFT_HOLD ticks (counting the rise) before it names
    // the compass.
    for k in 1..hold {
        assert_eq!(tick_drift(&mut g, &[], 2.0), Sensor::None, "tick {k}");
        assert_eq!(g.detector.anomaly, 1 << ANOMALY_HEADING_DRIFT);
    }
    assert_eq!(tick_drift(&mut g, &[], 2.0), Sensor::Compass);
    // A rates anomaly within the hold is the IMU's (a zeroed gyro lets the vehicle turn:
    // the heading test rose first).
    let mut g = guard(DetectorKind::Innovation);
    for _ in 0..persist + hold / 2 {
        assert_eq!(tick_drift(&mut g, &[], 2.0), Sensor::None);
    }
    for _ in 1..persist {
        tick_drift(&mut g, &[RT], 2.0);
    }
    assert_eq!(tick_drift(&mut g, &[RT], 2.0), Sensor::Imu);
    // The hold restarts when the anomaly clears.
    let mut g = guard(DetectorKind::Innovation);
    let release = detector(DetectorKind::Innovation).release as usize;
    for _ in 0..persist + hold - 2 {
        tick_drift(&mut g, &[], 2.0);
    }
    for _ in 0..release {
        tick_drift(&mut g, &[], 0.0);
    }
    assert_eq!(g.detector.anomaly, 0);
    for k in 0..persist + hold - 2 {
        assert_eq!(tick_drift(&mut g, &[], 2.0), Sensor::None, "tick {k}");
    }
    // At its threshold exactly: not over.
    let mut g = guard(DetectorKind::Innovation);
    for _ in 0..10 {
        assert_eq!(tick_drift(&mut g, &[], 1.0), Sensor::None);
    }
    // A rates anomaly beside it is the IMU's (the gyro is tested first).
    let mut g = guard(DetectorKind::Innovation);
    for _ in 1..persist {
        tick_drift(&mut g, &[RT], 2.0);
    }
    assert_eq!(tick_drift(&mut g, &[RT], 2.0), Sensor::Imu);
    // A roll/pitch anomaly beside it: the fused attitude is bent too, and a gyro that drifts
    // (its q through the roll into the heading rate) would look the same. Not the compass;
    // and with the cross-check also up, the roll/pitch + cross-check rule's IMU.
    let confirm = detector(DetectorKind::Innovation).confirm as usize;
    let mut g = guard(DetectorKind::Innovation);
    for k in 0..persist + confirm + 10 {
        assert_eq!(tick_drift(&mut g, &[RP], 2.0), Sensor::None, "tick {k}");
    }
    assert_eq!(g.detector.anomaly, (1 << ANOMALY_HEADING_DRIFT) | (1 << RP));
    let mut g = guard(DetectorKind::Innovation);
    let named: Vec<Sensor> = (0..persist + confirm + 10)
        .map(|_| tick_drift(&mut g, &[RP, CR], 2.0))
        .collect();
    assert!(!named.contains(&Sensor::Compass), "{named:?}");
    assert_eq!(named.last(), Some(&Sensor::Imu));
    // The baselines read the estimator's residuals only.
    for kind in [DetectorKind::Paper, DetectorKind::ResidualOnly] {
        let mut g = guard(kind);
        for _ in 0..20 {
            assert_eq!(tick_drift(&mut g, &[], 2.0), Sensor::None, "{kind:?}");
        }
    }
}

#[test]
fn a_cross_check_that_leads_and_clears_is_the_position_one_that_lasts_the_imu() {
    // `cross_persist` n over-threshold ticks, `cross_impulse` m ticks of the anomaly.
    let with_both = |n: u16, m: u16| {
        let mut cfg = GuardConfig::improved(1e-3, detector(DetectorKind::Innovation));
        cfg.detector.cross_persist = n;
        cfg.detector.cross_impulse = m;
        DefaultGuard::new(params(), cfg).unwrap()
    };
    let with = |n: u16| with_both(n, 40);
    let d = detector(DetectorKind::Innovation);
    let (persist, release, confirm) = (d.persist as usize, d.release as usize, d.confirm as usize);
    // The cross-check rises first, the roll/pitch joins, both fall: the onset of a spoofed
    // drift. With the lead rule: the position, on the tick the cross-check's bit clears.
    let onset = |g: &mut DefaultGuard| {
        for _ in 0..persist {
            assert_eq!(tick_with(g, &[CR]), Sensor::None);
        }
        for k in 0..2 * confirm {
            assert_eq!(tick_with(g, &[RP, CR]), Sensor::None, "both up, tick {k}");
        }
    };
    let mut g = with(40);
    onset(&mut g);
    for k in 1..release {
        assert_eq!(tick_with(&mut g, &[]), Sensor::None, "falling, tick {k}");
    }
    assert_eq!(tick_with(&mut g, &[]), Sensor::Position);
    // Once: the next quiet tick names nothing (the detector itself does not latch).
    assert_eq!(tick_with(&mut g, &[]), Sensor::None);
    // The onset's anomaly lasted 1 + 2 confirm + release - 1 ticks: with `cross_impulse`
    // exactly that, no impulse (and nothing else: 2 confirm over-threshold ticks are under
    // `cross_persist`); one more and it is one.
    let len = (2 * confirm + release) as u16;
    for (m, want) in [(len, Sensor::None), (len + 1, Sensor::Position)] {
        let mut g = with_both(40, m);
        onset(&mut g);
        for _ in 1..release {
            tick_with(&mut g, &[]);
        }
        assert_eq!(tick_with(&mut g, &[]), want, "cross_impulse {m}");
        assert_eq!(g.detector.anomaly, 0);
    }
    // `cross_persist` 0 turns the impulse rule off with it, whatever `cross_impulse` says.
    // (The cross-check alone, leading, shorter than that: an impulse were the rule on.)
    let mut g = with_both(0, len + 1);
    for k in 0..persist + confirm {
        assert_eq!(
            tick_with(&mut g, &[CR]),
            Sensor::None,
            "rules off, up, tick {k}"
        );
    }
    for k in 0..release + 2 {
        assert_eq!(tick_with(&mut g, &[]), Sensor::None, "rules off, tick {k}");
    }
    // The persistence counts the ticks over the threshold, not the hold: n of them name the
    // IMU, however long the hold that follows fewer.
    let n = 12u16;
    let mut g = with_both(n, 1);
    for _ in 0..persist + n as usize - 2 {
        assert_eq!(tick_with(&mut g, &[CR]), Sensor::None);
    }
    for k in 1..release {
        assert_eq!(tick_with(&mut g, &[]), Sensor::None, "hold, tick {k}");
    }
    let mut g = with_both(n, 1);
    for _ in 0..persist + n as usize - 2 {
        tick_with(&mut g, &[CR]);
    }
    assert_eq!(tick_with(&mut g, &[CR]), Sensor::Imu);
    // At the threshold exactly the bit is held (not below half) but the tick is not over.
    let mut g = with_both(n, 1);
    for _ in 0..persist {
        tick_with(&mut g, &[CR]);
    }
    let gd = g.cfg.detector;
    let mut at = [0.0f32; GROUPS];
    at[CR] = gd.threshold[CR];
    for k in 0..2 * n {
        g.detector.update(&at, 0.0, &gd);
        assert_eq!(
            g.detector.isolate(&g.cfg, &at, 0),
            Sensor::None,
            "at the threshold, tick {k}"
        );
    }
    assert_eq!(g.detector.anomaly, 1 << CR);
    // `first` rises, then the other joins: the roll/pitch + cross-check rule names the IMU
    // `confirm` ticks after the joining bit rose (`persist` ticks after it joined).
    let joins = |g: &mut DefaultGuard, first: usize| {
        for _ in 0..persist {
            tick_with(g, &[first]);
        }
        for _ in 1..persist + confirm - 1 {
            assert_eq!(tick_with(g, &[RP, CR]), Sensor::None);
        }
        assert_eq!(tick_with(g, &[RP, CR]), Sensor::Imu);
    };
    // Without the lead rule (0): the cross-check first, and still the IMU.
    joins(&mut with(0), CR);
    // With it, the roll/pitch first: the fused attitude moved first, the rule stands.
    joins(&mut with(40), RP);
}

#[test]
fn imu_confirm_holds_a_lone_rates_or_heading_anomaly_for_its_ticks() {
    let with = |n: u16| {
        let mut cfg = GuardConfig::improved(1e-3, detector(DetectorKind::Innovation));
        cfg.detector.imu_confirm = n;
        DefaultGuard::new(params(), cfg).unwrap()
    };
    let persist = detector(DetectorKind::Innovation).persist as usize;
    // 0 (the presets): the IMU as soon as the rates bit is up (persist ticks).
    let mut g = with(0);
    for k in 1..persist {
        assert_eq!(tick_with(&mut g, &[RT]), Sensor::None, "tick {k}");
    }
    assert_eq!(tick_with(&mut g, &[RT]), Sensor::Imu);
    // 7: rates alone, 7 ticks after the bit rose (the bit's first tick counts as 1).
    let n = 7u16;
    let mut g = with(n);
    for k in 1..(persist + n as usize - 1) {
        assert_eq!(
            tick_with(&mut g, &[RT]),
            Sensor::None,
            "rates alone, tick {k}"
        );
    }
    assert_eq!(tick_with(&mut g, &[RT]), Sensor::Imu);
    // An interruption (the bit cleared after `release` ticks below half) starts the wait again.
    let mut g = with(n);
    for _ in 0..persist + 2 {
        assert_eq!(tick_with(&mut g, &[RT]), Sensor::None);
    }
    let release = detector(DetectorKind::Innovation).release as usize;
    for _ in 0..release {
        assert_eq!(tick_with(&mut g, &[]), Sensor::None);
    }
    assert_eq!(g.detector.anomaly, 0);
    for k in 1..(persist + n as usize - 1) {
        assert_eq!(
            tick_with(&mut g, &[RT]),
            Sensor::None,
            "after the interruption, tick {k}"
        );
    }
    assert_eq!(tick_with(&mut g, &[RT]), Sensor::Imu);
    // The wait counts while the statistic stays at least half its threshold (the anomaly
    // bit is held then), and starts again when it falls below half (the hysteresis hold).
    let rates_at = |g: &mut DefaultGuard, x: f32| {
        let d = g.cfg.detector;
        let mut ratio = [0.0f32; GROUPS];
        ratio[RT] = x * d.threshold[RT];
        g.detector.update(&ratio, 0.0, &d);
        g.detector.isolate(&g.cfg, &ratio, 0)
    };
    let mut g = with(n);
    for _ in 0..persist {
        assert_eq!(rates_at(&mut g, 2.0), Sensor::None); // the bit rises: 1 tick
    }
    for k in 2..n {
        assert_eq!(
            rates_at(&mut g, 0.75),
            Sensor::None,
            "at 0.75 of the threshold, tick {k}"
        );
    }
    assert_eq!(rates_at(&mut g, 0.75), Sensor::Imu);
    let mut g = with(n);
    for _ in 0..persist + 3 {
        assert_eq!(rates_at(&mut g, 2.0), Sensor::None);
    }
    for _ in 0..2 {
        assert_eq!(rates_at(&mut g, 0.4), Sensor::None); // held bit, count reset
    }
    assert_ne!(g.detector.anomaly & (1 << RT), 0);
    for k in 1..n {
        assert_eq!(
            rates_at(&mut g, 2.0),
            Sensor::None,
            "after the dip, tick {k}"
        );
    }
    assert_eq!(rates_at(&mut g, 2.0), Sensor::Imu);
    // ... at once with roll/pitch or the cross-check beside it.
    for agree in [RP, CR] {
        let mut g = with(n);
        for _ in 1..persist {
            assert_eq!(tick_with(&mut g, &[RT, agree]), Sensor::None);
        }
        assert_eq!(tick_with(&mut g, &[RT, agree]), Sensor::Imu, "{agree}");
    }
    // A lone heading anomaly waits as long, and a rates anomaly rising meanwhile wins: the
    // gyro, not the compass (the estimator's yaw integrates the gyro).
    let mut g = with(n);
    for k in 1..(persist + n as usize - 1) {
        assert_eq!(
            tick_with(&mut g, &[HD]),
            Sensor::None,
            "heading alone, tick {k}"
        );
    }
    assert_eq!(tick_with(&mut g, &[HD]), Sensor::Compass);
    let mut g = with(n);
    for _ in 0..persist + 2 {
        assert_eq!(tick_with(&mut g, &[HD]), Sensor::None);
    }
    for _ in 0..persist {
        assert_eq!(tick_with(&mut g, &[HD, RT, RP]), Sensor::None); // heading still waits
    }
    let mut got = Sensor::None;
    for _ in 0..n {
        got = tick_with(&mut g, &[HD, RT, RP]);
        if got != Sensor::None {
            break;
        }
    }
    assert_eq!(got, Sensor::Imu);
    // A position anomaly does not wait.
    let mut g = with(n);
    for _ in 1..persist {
        assert_eq!(tick_with(&mut g, &[P]), Sensor::None);
    }
    assert_eq!(tick_with(&mut g, &[P]), Sensor::Position);
}

// ---------------------------------------------------------------- the paper's rule

#[test]
fn paper_rule_chattering_names_the_imu_at_once() {
    for ch in [0b001, 0b010, 0b100, 0b111] {
        for groups in [&[P][..], &[HD][..], &[RP][..], &[RT][..]] {
            let mut g = guard(DetectorKind::Paper);
            assert_eq!(
                isolate_with(&mut g, groups, ch),
                Sensor::Imu,
                "{groups:?} {ch}"
            );
        }
    }
    // Chattering without a residual anomaly isolates nothing, nor does the cross-check (the
    // paper's rule reads the estimator's residuals only).
    let mut g = guard(DetectorKind::Paper);
    assert_eq!(isolate_with(&mut g, &[], 0b111), Sensor::None);
    let mut g = guard(DetectorKind::Paper);
    assert_eq!(isolate_with(&mut g, &[CR], 0b111), Sensor::None);
}

#[test]
fn paper_rule_without_chattering_decides_after_confirm_ticks() {
    // Heading alone -> compass; anything else with no chattering -> position sensor.
    let cases: &[(&[usize], Sensor)] = &[
        (&[HD], Sensor::Compass),
        (&[HD, CR], Sensor::Compass),
        (&[HD, RP], Sensor::Compass),
        (&[HD, RT], Sensor::Compass),
        (&[P], Sensor::Position),
        (&[P, HD], Sensor::Position),
        (&[RP], Sensor::Position),
        (&[RT], Sensor::Position),
    ];
    for (groups, want) in cases {
        let mut g = guard(DetectorKind::Paper);
        let confirm = g.cfg.detector.confirm;
        for k in 1..confirm {
            assert_eq!(
                isolate_with(&mut g, groups, 0),
                Sensor::None,
                "{groups:?} tick {k}"
            );
        }
        assert_eq!(isolate_with(&mut g, groups, 0), *want, "{groups:?}");
    }
    // Chattering late in the watch still names the IMU.
    let mut g = guard(DetectorKind::Paper);
    for _ in 1..g.cfg.detector.confirm {
        assert_eq!(isolate_with(&mut g, &[P], 0), Sensor::None);
    }
    assert_eq!(isolate_with(&mut g, &[P], 0b010), Sensor::Imu);
    // The watch restarts when the anomaly clears.
    let mut g = guard(DetectorKind::Paper);
    for _ in 1..g.cfg.detector.confirm {
        isolate_with(&mut g, &[P], 0);
    }
    assert_eq!(isolate_with(&mut g, &[], 0), Sensor::None);
    assert_eq!(isolate_with(&mut g, &[P], 0), Sensor::None);
}

// ---------------------------------------------------------------- the residual-only rule

#[test]
fn residual_only_rule_each_group_names_its_own_sensor() {
    let cases: &[(usize, Sensor)] = &[
        (P, Sensor::Position),
        (RP, Sensor::Imu),
        (HD, Sensor::Compass),
        (RT, Sensor::Imu),
    ];
    for (grp, want) in cases {
        let mut g = guard(DetectorKind::ResidualOnly);
        g.ratio = [0.0; GROUPS];
        g.ratio[*grp] = 100.0;
        assert_eq!(isolate_with(&mut g, &[*grp], 0), *want, "group {grp}");
        // And the chattering changes nothing.
        assert_eq!(isolate_with(&mut g, &[*grp], 0b111), *want, "group {grp}");
    }
    // The cross-check is not one of its groups.
    let mut g = guard(DetectorKind::ResidualOnly);
    g.ratio = [0.0, 0.0, 0.0, 0.0, 1.0e6];
    assert_eq!(isolate_with(&mut g, &[CR], 0), Sensor::None);
    assert_eq!(isolate_with(&mut g, &[], 0), Sensor::None);
}

#[test]
fn residual_only_rule_the_largest_ratio_over_its_threshold_wins() {
    // Thresholds 10, 20, 30, 40: position at 3x its threshold beats heading at 2x although
    // heading's ratio is the larger one.
    let mut g = guard(DetectorKind::ResidualOnly);
    g.ratio = [30.0, 0.0, 60.0, 0.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[P, HD], 0), Sensor::Position);
    g.ratio = [30.0, 0.0, 120.0, 0.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[P, HD], 0), Sensor::Compass);
    // Rates over position, roll/pitch over heading.
    g.ratio = [20.0, 0.0, 0.0, 200.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[P, RT], 0), Sensor::Imu);
    g.ratio = [0.0, 100.0, 90.0, 0.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[RP, HD], 0), Sensor::Imu);
    g.ratio = [0.0, 40.0, 150.0, 0.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[RP, HD], 0), Sensor::Compass);
    // A group whose bit is not set does not compete, however large its ratio.
    g.ratio = [15.0, 0.0, 1.0e6, 0.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[P], 0), Sensor::Position);
    // A tie goes to the first group in order (position, roll/pitch, heading, rates).
    g.ratio = [20.0, 0.0, 60.0, 0.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[P, HD], 0), Sensor::Position);
    // A ratio below its threshold while the (held) bit is still set still competes.
    g.ratio = [5.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[P], 0), Sensor::Position);
}

// ---------------------------------------------------------------- anomaly bits

#[test]
fn anomaly_bit_rises_after_persist_ticks_strictly_over_the_threshold() {
    for grp in 0..GROUPS {
        let mut g = guard(DetectorKind::Innovation);
        let thr = g.cfg.detector.threshold[grp];
        let persist = g.cfg.detector.persist;
        // At the threshold exactly: not over.
        g.ratio[grp] = thr;
        for _ in 0..10 {
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        }
        assert_eq!(g.detector.anomaly, 0, "group {grp} at threshold");
        g.ratio[grp] = thr * 1.01;
        for k in 1..persist {
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
            assert_eq!(g.detector.anomaly, 0, "group {grp} tick {k}");
        }
        g.detector
            .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        assert_eq!(g.detector.anomaly, 1 << grp, "group {grp}");
        // A dip below the threshold restarts the count.
        let mut g = guard(DetectorKind::Innovation);
        g.ratio[grp] = thr * 2.0;
        for _ in 1..persist {
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        }
        g.ratio[grp] = thr * 0.9;
        g.detector
            .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        g.ratio[grp] = thr * 2.0;
        for _ in 1..persist {
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        }
        assert_eq!(g.detector.anomaly, 0, "group {grp}: count restarted");
        g.detector
            .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        assert_eq!(g.detector.anomaly, 1 << grp);
    }
}

#[test]
fn anomaly_bit_clears_after_release_ticks_below_half_the_threshold() {
    for grp in 0..GROUPS {
        let mut g = guard(DetectorKind::Innovation);
        let thr = g.cfg.detector.threshold[grp];
        let (persist, release) = (g.cfg.detector.persist, g.cfg.detector.release);
        g.ratio[grp] = thr * 2.0;
        for _ in 0..persist {
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        }
        assert_eq!(g.detector.anomaly, 1 << grp);
        // Between half and the whole threshold: held however long.
        g.ratio[grp] = thr * 0.75;
        for _ in 0..(3 * release) {
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        }
        assert_eq!(g.detector.anomaly, 1 << grp, "group {grp}: hysteresis");
        // At half exactly: not below.
        g.ratio[grp] = thr * 0.5;
        for _ in 0..(3 * release) {
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        }
        assert_eq!(g.detector.anomaly, 1 << grp, "group {grp}: at half");
        g.ratio[grp] = thr * 0.4;
        for k in 1..release {
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
            assert_eq!(g.detector.anomaly, 1 << grp, "group {grp} release tick {k}");
        }
        // The count restarts on a tick in the hysteresis band, and on one over.
        for back in [0.75, 2.0] {
            g.ratio[grp] = thr * back;
            g.detector
                .update(&g.ratio, g.heading_drift, &g.cfg.detector);
            g.ratio[grp] = thr * 0.4;
            for k in 1..release {
                g.detector
                    .update(&g.ratio, g.heading_drift, &g.cfg.detector);
                assert_eq!(
                    g.detector.anomaly,
                    1 << grp,
                    "group {grp} after {back}: tick {k}"
                );
            }
        }
        g.detector
            .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        assert_eq!(g.detector.anomaly, 0, "group {grp} released");
    }
}

#[test]
fn groups_are_independent_and_the_run_counts_anomalous_ticks() {
    let mut g = guard(DetectorKind::Innovation);
    g.ratio = [0.0, 100.0, 0.0, 100.0, 0.0];
    for k in 1..=3u16 {
        g.detector
            .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        assert_eq!(g.detector.run, k);
    }
    assert_eq!(g.detector.anomaly, bits(&[RP, RT]));
    g.ratio = [0.0; GROUPS];
    // Still anomalous (held) for release - 1 ticks: the run goes on.
    for k in 4..=(3 + g.cfg.detector.release - 1) {
        g.detector
            .update(&g.ratio, g.heading_drift, &g.cfg.detector);
        assert_eq!(g.detector.run, k);
    }
    g.detector
        .update(&g.ratio, g.heading_drift, &g.cfg.detector);
    assert_eq!(g.detector.anomaly, 0);
    assert_eq!(g.detector.run, 0);
    // Over the threshold but not yet persistent counts too.
    g.ratio[P] = 100.0;
    g.detector
        .update(&g.ratio, g.heading_drift, &g.cfg.detector);
    assert_eq!((g.detector.anomaly, g.detector.run), (0, 1));
}

// ---------------------------------------------------------------- the step: warm-up, state, events

fn hover_frame(k: u32) -> Frame {
    Frame {
        t_us: k * 1000,
        gyro: [0.0; 3],
        accel: [0.0, 0.0, -9.80665],
        attitude: [0.0; 3],
        heading: 0.0,
        position: [0.0, 0.0, -1.0],
        position_time_us: (k * 1000).wrapping_sub(20_000),
        velocity: [0.0; 3],
        fresh: fresh::GYRO
            | fresh::ACCEL
            | fresh::ATTITUDE
            | if k.is_multiple_of(10) {
                fresh::HEADING
            } else {
                0
            }
            | if k.is_multiple_of(20) {
                fresh::POSITION
            } else {
                0
            },
        u_prev: [params().hover_command(); 8],
    }
}

/// The paper vehicle's calibrated detector (`paper.toml`), for flights of synthetic frames.
fn calibrated(kind: DetectorKind) -> DetectorConfig {
    DetectorConfig {
        kind,
        nominal: [
            1.52805e-06,
            1.82679e-08,
            0.000199904,
            1.52066e-05,
            0.00324129,
        ],
        threshold: [13.1335, 19.4165, 26.8951, 3.13837, 13.3569],
        chatter_band: [0.00076319, 0.000772066, 0.00238082],
        ..DetectorConfig::default()
    }
}

struct Run {
    guard: DefaultGuard,
    outs: Vec<Output>,
}

/// Fly synthetic hover frames for `ticks`, `edit(k, frame)` attacking them.
fn run(cfg: GuardConfig, ticks: u32, edit: impl Fn(u32, &mut Frame)) -> Run {
    let mut g = DefaultGuard::new(params(), cfg).unwrap();
    let mut outs = Vec::with_capacity(ticks as usize);
    for k in 1..=ticks {
        let mut f = hover_frame(k);
        edit(k, &mut f);
        outs.push(g.step(&f));
    }
    Run { guard: g, outs }
}

fn improved(kind: DetectorKind) -> GuardConfig {
    let mut cfg = GuardConfig::improved(1e-3, calibrated(kind));
    cfg.detector.kind = kind;
    cfg
}

#[test]
fn once_a_motor_is_named_the_heading_test_reads_nothing() {
    // A compass drifting at 0.1 rad/s from 5 s against a still gyro: the long-window heading
    // test's statistic grows. With a motor named at 4.5 s (white-box: as the actuator test's
    // verdict sets it), the test restarts at each compass sample and reads 0 for good.
    for named in [false, true] {
        let mut g = DefaultGuard::new(params(), improved(DetectorKind::Innovation)).unwrap();
        let mut last = 0.0;
        for k in 1..=8000u32 {
            if named && k == 4500 {
                g.motor = 1;
            }
            let mut f = hover_frame(k);
            let t = k as f32 * 1e-3;
            if t > 5.0 {
                f.heading = 0.1 * (t - 5.0);
            }
            last = g.step(&f).heading_drift;
        }
        if named {
            assert_eq!(last, 0.0);
        } else {
            assert!(last > 1e-2, "{last}");
        }
    }
}

#[test]
fn warmup_lasts_exactly_the_configured_ticks() {
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.detector.warmup = 300;
    let r = run(cfg, 400, |_, _| {});
    for (k, o) in r.outs.iter().enumerate() {
        let want = if k < 300 {
            DetectionState::Warmup
        } else {
            DetectionState::Nominal
        };
        assert_eq!(o.state, want, "tick {}", k + 1);
    }
    // An attack 10 ticks before the end of warm-up is not tested until it ends; its windowed
    // statistic is then counted from tick 301 and isolated `persist` (3) ticks later.
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.detector.warmup = 300;
    let r = run(cfg, 400, |k, f| {
        if k > 290 {
            f.gyro[1] = 2.0;
        }
    });
    assert!(r.outs[..300].iter().all(|o| o.isolated == Sensor::None
        && o.anomaly == 0
        && o.state == DetectionState::Warmup));
    assert!(
        r.outs[290].ratio[RT] > 100.0,
        "the statistics run during warm-up"
    );
    assert_eq!(r.guard.first_detection_us(), Some(303_000));
    assert_eq!(r.guard.isolation_us(), Some(303_000));
    assert_eq!(r.outs[301].state, DetectionState::Nominal);
    assert_eq!(r.outs[302].state, DetectionState::Isolated);
}

/// Gyro bias of 2 rad/s on q from tick 1501.
fn gyro_attack(k: u32, f: &mut Frame) {
    if k > 1500 {
        f.gyro[1] = 2.0;
    }
}

#[test]
fn an_imu_isolation_hands_the_feedback_to_the_recovery_at_that_tick() {
    let r = run(improved(DetectorKind::Innovation), 2500, gyro_attack);
    let ti = r.guard.isolation_us().expect("isolated") / 1000;
    let td = r.guard.first_detection_us().unwrap() / 1000;
    assert_eq!(r.guard.isolated(), Sensor::Imu);
    // Measured: detected and isolated on the same tick, 3 ticks after the onset (persist).
    assert_eq!(td, ti);
    assert!((1503..=1510).contains(&ti), "isolated at tick {ti}");
    for (k, o) in r.outs.iter().enumerate() {
        let k = k as u32 + 1;
        if k < ti {
            assert_eq!(o.source, FeedbackSource::Imu, "tick {k}");
            assert_eq!(o.isolated, Sensor::None, "tick {k}");
            assert!(matches!(
                o.state,
                DetectionState::Nominal | DetectionState::Anomaly | DetectionState::Warmup
            ));
        } else {
            assert_eq!(o.source, FeedbackSource::Recovery, "tick {k}");
            assert_eq!(o.isolated, Sensor::Imu, "tick {k}");
            assert_eq!(o.state, DetectionState::Isolated, "tick {k}");
        }
    }
    // The state before the isolation: anomaly raised on the isolation tick only (the rates
    // rule isolates as soon as the bit is up), nominal before it.
    assert_eq!(r.outs[(ti - 2) as usize].state, DetectionState::Nominal);
    assert!(r.guard.recovering());
    // The recovery starts from the trusted attitude (level) with the trusted rates (zero),
    // not from the attacked gyro: its first feedback has no 2 rad/s in it.
    let first = r.outs[(ti - 1) as usize].feedback;
    assert!(first.rates[1].abs() < 0.05, "{first:?}");
    assert!(first.attitude.iter().all(|a| a.abs() < 0.01), "{first:?}");
    // It becomes valid once a fitted fix refers to a time its history covers: fit lag plus
    // the 20 ms delay (measured: 98 ticks after the isolation).
    let valid_from = r.outs[(ti - 1) as usize..]
        .iter()
        .position(|o| o.feedback.valid)
        .expect("never valid");
    assert!(
        (50..=200).contains(&valid_from),
        "valid after {valid_from} ticks"
    );
    assert!(r.outs[(ti - 1) as usize + valid_from..]
        .iter()
        .all(|o| o.feedback.valid));
    // While recovering, the estimator's statistics and the detector hold their values at the
    // isolation (neither runs: the isolation is latched): the attack's anomaly bit stays up
    // and the ratios and chattering outputs do not change, for the rest of the flight.
    let at = &r.outs[(ti - 1) as usize];
    assert_ne!(at.anomaly & (1 << RT), 0);
    for o in &r.outs[ti as usize..] {
        assert_eq!(
            (o.anomaly, o.chattering, o.ratio, o.chatter),
            (at.anomaly, at.chattering, at.ratio, at.chatter)
        );
    }
}

/// Fixes that stay put while their velocity says the vehicle accelerates north at 2 m/s^2
/// from tick `from` on (the fresh bit set when `with_bit`; `bad` makes it NaN).
fn north_velocity(from: u32, with_bit: bool, bad: bool) -> impl Fn(u32, &mut Frame) {
    move |k, f| {
        if k > from && f.fresh & fresh::POSITION != 0 {
            let t = (f.position_time_us as f32 - (from * 1000) as f32) * 1e-6;
            f.velocity = [if bad { f32::NAN } else { 2.0 * t }, 0.0, 0.0];
            if with_bit {
                f.fresh |= fresh::VELOCITY;
            }
        }
    }
}

#[test]
fn the_fixes_velocity_drives_the_recovery_fit_when_its_bit_is_set() {
    // Recovering after a gyro attack, on fixes that stay put but whose velocity shows a
    // 2 m/s^2 north acceleration: the recovered pitch tilts nose down towards
    // -atan(2 / g) = -0.2 rad. Without the bit, or with a NaN velocity (a fault), the fit is
    // the positions' (level).
    let fly = |with_bit: bool, bad: bool| {
        let edit = north_velocity(1600, with_bit, bad);
        run(improved(DetectorKind::Innovation), 3600, move |k, f| {
            gyro_attack(k, f);
            edit(k, f);
        })
    };
    let tilted = fly(true, false);
    assert_eq!(tilted.guard.isolated(), Sensor::Imu);
    let pitch = tilted.outs.last().unwrap().feedback.attitude[1];
    // (Measured -0.34: the drag term of the growing velocity adds to the tilt.)
    assert!(pitch < -0.1, "pitch {pitch}");
    for (with_bit, bad) in [(false, false), (true, true)] {
        let level = fly(with_bit, bad);
        let o = level.outs.last().unwrap();
        assert!(
            o.feedback.attitude[1].abs() < 0.03,
            "{with_bit} {bad}: {:?}",
            o.feedback
        );
        assert!(o.feedback.valid);
        // The NaN velocity is a fault of its channel; no bit, no fault.
        let faulted = level.outs.iter().any(|o| o.faults & fresh::VELOCITY != 0);
        assert_eq!(faulted, bad);
    }
}

#[test]
fn the_fixes_velocity_reaches_the_cross_check_while_the_imu_is_trusted() {
    // No attack: the fused attitude is level, the velocity says 0.2 rad of tilt, so the
    // cross-check (the fit's attitude against the fused one) rises with the bit only.
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.fdi = false;
    let cross = |with_bit: bool| {
        let r = run(cfg, 2600, north_velocity(1500, with_bit, false));
        r.outs.iter().map(|o| o.ratio[CR]).fold(0.0f32, f32::max)
    };
    let (with, without) = (cross(true), cross(false));
    // (Measured: 21.9 with the bit, 0 without.)
    assert!(with > 5.0 && without < 1.0, "{with} {without}");
}

#[test]
fn monitor_only_reports_the_anomaly_and_isolates_nothing() {
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.fdi = false;
    let r = run(cfg, 2500, gyro_attack);
    assert_eq!(r.guard.isolated(), Sensor::None);
    assert_eq!(r.guard.isolation_us(), None);
    let td = r.guard.first_detection_us().expect("detected") / 1000;
    assert!((1503..=1510).contains(&td), "detected at {td}");
    let o = &r.outs[1509];
    assert_eq!(o.state, DetectionState::Anomaly);
    // (The estimator's attitude follows the attacked gyro: roll/pitch rises beside the rates.)
    assert_eq!(o.anomaly, bits(&[RP, RT]));
    assert!(r
        .outs
        .iter()
        .all(|o| o.source == FeedbackSource::Imu && o.isolated == Sensor::None));
    // The IMU's own (attacked) rates go through: the guard is transparent.
    assert_eq!(o.feedback.rates[1], 2.0);
    assert!(o.feedback.valid);
    // Unlatched: once the estimator has followed the step, the rates bit is released (window
    // 20 ticks, then `release` 200 ticks below half the threshold); the estimator's attitude,
    // integrating the attacked gyro against a level fused attitude, keeps roll/pitch up.
    let last = r.outs.last().unwrap();
    assert_eq!(
        (last.state, last.anomaly),
        (DetectionState::Anomaly, bits(&[RP]))
    );
}

#[test]
fn without_recovery_an_imu_isolation_holds_the_trusted_attitude_invalid() {
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.recover = false;
    let r = run(cfg, 2500, |k, f| {
        // Level and steady before the attack, tilted fused attitude after it (the attack
        // bends what the IMU reports): the held attitude is the level one.
        f.attitude = [0.01, -0.02, 0.03];
        if k > 1500 {
            f.gyro[1] = 2.0;
            f.attitude = [0.5, 0.4, 0.3];
        }
    });
    assert_eq!(r.guard.isolated(), Sensor::Imu);
    assert!(!r.guard.recovering());
    let ti = (r.guard.isolation_us().unwrap() / 1000) as usize;
    for o in &r.outs[ti - 1..] {
        assert_eq!(o.source, FeedbackSource::Held);
        assert_eq!(o.state, DetectionState::Isolated);
        assert!(!o.feedback.valid);
        assert_eq!(o.feedback.rates, [0.0; 3]);
        assert_eq!(o.feedback.attitude, [0.01, -0.02, 0.03]);
    }
    assert_eq!(r.outs[ti - 2].source, FeedbackSource::Imu);
    // A reset forgets the held attitude and the events: the IMU's own feedback again.
    let mut g = r.guard;
    assert!(g.first_detection_us().is_some());
    g.reset();
    assert_eq!((g.first_detection_us(), g.isolation_us()), (None, None));
    let mut f = hover_frame(1);
    f.attitude = [0.05, 0.06, 0.07];
    let o = g.step(&f);
    assert_eq!(o.source, FeedbackSource::Imu);
    assert_eq!(o.feedback.attitude, [0.05, 0.06, 0.07]);
}

#[test]
fn a_position_or_compass_isolation_keeps_the_imus_feedback() {
    type Attack = fn(u32, &mut Frame);
    let cases: [(Attack, Sensor); 2] = [
        (
            |k, f| {
                if k > 1500 {
                    f.position[0] += 0.5;
                }
            },
            Sensor::Position,
        ),
        (
            |k, f| {
                if k > 1500 {
                    f.heading += 0.5;
                }
            },
            Sensor::Compass,
        ),
    ];
    for (attack, want) in cases {
        let r = run(improved(DetectorKind::Innovation), 2500, |k, f| {
            f.attitude = [0.01, 0.02, 0.0];
            attack(k, f);
        });
        assert_eq!(r.guard.isolated(), want);
        let ti = r.guard.isolation_us().unwrap() / 1000;
        // Measured: 1521 (position: the first fix after the onset, 1520, plus the fix's
        // tick) and 1531 (compass: 100 Hz); bound 100 ms.
        assert!((1501..1600).contains(&ti), "{want:?} at {ti}");
        assert!(!r.guard.recovering());
        let last = r.outs.last().unwrap();
        assert_eq!(last.source, FeedbackSource::Imu);
        assert_eq!(last.state, DetectionState::Isolated);
        assert_eq!(last.isolated, want);
        assert!(last.feedback.valid);
        assert_eq!(last.feedback.attitude, [0.01, 0.02, 0.0]);
    }
}

/// What an accelerometer attack does to the fused attitude in these frames: it tilts it by
/// 0.25 rad in roll, with a 1 mrad jitter (the attitude filter fighting the attacked
/// accelerometer), while the gyro and the position say the vehicle is level.
fn tilt_attack(k: u32, f: &mut Frame) {
    if k > 1500 {
        let jitter = if k.is_multiple_of(2) { 1.0e-3 } else { -1.0e-3 };
        f.attitude[0] = 0.25 + jitter;
    }
}

#[test]
fn an_accelerometer_attack_is_isolated_through_the_cross_check() {
    // Roll/pitch rises at once, the cross-check once the position fit shows the vehicle is
    // level; the innovation rule isolates the IMU `confirm` ticks after both are up.
    let r = run(improved(DetectorKind::Innovation), 3000, tilt_attack);
    assert_eq!(r.guard.isolated(), Sensor::Imu);
    let ti = r.guard.isolation_us().unwrap() / 1000;
    let td = r.guard.first_detection_us().unwrap() / 1000;
    assert_eq!(td, 1503, "roll/pitch: onset + persist");
    // The cross-check's bit: the first tick it is up, then `confirm` (50) ticks of both.
    let cross_up = r
        .outs
        .iter()
        .position(|o| o.anomaly & (1 << CR) != 0)
        .unwrap() as u32
        + 1;
    assert_eq!(
        ti,
        cross_up + 49,
        "cross-check up at {cross_up}, isolated at {ti}"
    );
    // Measured: the cross-check is up at tick 1711 (fit lag, delay and ~10 smoothed fixes).
    assert!(
        (1600..=1900).contains(&cross_up),
        "cross-check up at {cross_up}"
    );
    for o in &r.outs[cross_up as usize - 1..ti as usize - 1] {
        assert_eq!(o.state, DetectionState::Anomaly);
        assert_eq!(o.anomaly, bits(&[RP, CR]), "{:b}", o.anomaly);
    }
    // The cross-check ratio: (0.25 rad)^2 over its nominal, approached by the smoothing.
    let want = 0.25f32 * 0.25 / 0.00324129;
    let got = r.outs[ti as usize - 2].ratio[CR];
    assert!(
        got > 13.3569 && got < want * 1.02,
        "cross ratio {got}, limit {want}"
    );

    // The residual-only rule names the IMU as soon as roll/pitch is up.
    let r = run(improved(DetectorKind::ResidualOnly), 3000, tilt_attack);
    assert_eq!(r.guard.isolated(), Sensor::Imu);
    assert_eq!(r.guard.isolation_us(), Some(1_503_000));

    // The paper's rule: no chattering (a level gyro), so after `confirm` ticks it blames the
    // position sensor (docs/fdi.md: "accelerometer bias: paper blames the position sensor").
    let mut cfg = GuardConfig::paper(1e-3, calibrated(DetectorKind::Paper));
    cfg.recover = false;
    let r = run(cfg, 3000, tilt_attack);
    assert_eq!(r.guard.isolated(), Sensor::Position);
    assert_eq!(r.guard.first_detection_us(), Some(1_503_000));
    assert_eq!(r.guard.isolation_us(), Some(1_552_000));
}

#[test]
fn a_roll_pitch_anomaly_without_the_cross_check_is_not_isolated() {
    // The same attack with the cross-check made blind (its nominal huge): roll/pitch alone is
    // what a hard manoeuvre also raises, so the innovation rule isolates nothing.
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.detector.nominal[CR] = 1.0e6;
    let r = run(cfg, 3000, tilt_attack);
    assert_eq!(r.guard.isolated(), Sensor::None);
    let last = r.outs.last().unwrap();
    assert_eq!(last.state, DetectionState::Anomaly);
    assert_eq!(last.anomaly, bits(&[RP]));
    assert_eq!(r.guard.first_detection_us(), Some(1_503_000));
}

#[test]
fn isolations_latch_until_reset_and_reset_forgets_everything() {
    let mut g = DefaultGuard::new(params(), improved(DetectorKind::Innovation)).unwrap();
    for k in 1..=2000 {
        let mut f = hover_frame(k);
        gyro_attack(k, &mut f);
        if k > 1600 {
            f.gyro[1] = 0.0; // the attack stops
        }
        g.step(&f);
    }
    assert_eq!(g.isolated(), Sensor::Imu);
    let ti = g.isolation_us().unwrap();
    for k in 2001..=3000 {
        let o = g.step(&hover_frame(k));
        assert_eq!(o.isolated, Sensor::Imu);
        assert_eq!(o.source, FeedbackSource::Recovery);
    }
    assert_eq!(
        g.isolation_us(),
        Some(ti),
        "the isolation time does not move"
    );
    g.reset();
    assert_eq!(g.isolated(), Sensor::None);
    assert_eq!(g.isolation_us(), None);
    assert_eq!(g.first_detection_us(), None);
    assert!(!g.recovering());
    // A new flight: warm-up again, then nominal, from the IMU.
    let warm = g.detector().warmup;
    for k in 1..=warm + 500 {
        let o = g.step(&hover_frame(k));
        let want = if k <= warm {
            DetectionState::Warmup
        } else {
            DetectionState::Nominal
        };
        assert_eq!(o.state, want, "tick {k}");
        assert_eq!(o.source, FeedbackSource::Imu);
        assert_eq!(o.anomaly, 0);
    }
}

/// A first flight that leaves state in every part of the guard: a fused roll 2 mrad off the
/// position-derived one (the cross-check's smoothed difference), a gyro attack that isolates
/// the IMU (the anomaly counters, the latch, the recovery), then a heading of 0.5 rad (the
/// paper mode's last compass sample) and uneven motors (the observer's torque-bias
/// estimate), and no position fix in its last 100 ms (the channel clocks).
fn first_flight(k: u32, f: &mut Frame) {
    if k > 1200 {
        f.attitude[0] = 2.0e-3;
    }
    if k > 2900 {
        f.fresh &= !fresh::POSITION;
    }
    if k > 1500 {
        f.gyro[1] = 2.0;
    }
    if k > 1600 {
        f.attitude[2] = 0.5;
        f.heading = 0.5;
    }
    if k > 2000 {
        f.u_prev[0] += 0.02;
    }
}

/// The second flight: level, and a gyro attack from tick 1101, just after the warm-up.
fn second_flight(k: u32, f: &mut Frame) {
    if k > 1100 {
        f.gyro[1] = 2.0;
    }
}

#[test]
fn a_reset_guard_flies_like_a_new_one() {
    // Every part's reset matters: a guard reset after a flight gives, tick for tick, the
    // outputs of a guard that never flew (both recovery modes).
    for mode in [RecoveryMode::Observer, RecoveryMode::Paper] {
        let cfg = GuardConfig {
            recovery_mode: mode,
            ..improved(DetectorKind::Innovation)
        };
        let mut used = DefaultGuard::new(params(), cfg).unwrap();
        for k in 1..=3000 {
            let mut f = hover_frame(k);
            first_flight(k, &mut f);
            used.step(&f);
        }
        assert_eq!(used.isolated(), Sensor::Imu, "{mode:?}");
        used.reset();
        // (The trust ring refills within the warm-up, so its reset is checked directly.)
        assert_eq!(used.trust.len(), 0);
        let mut new = DefaultGuard::new(params(), cfg).unwrap();
        for k in 1..=1600 {
            let mut f = hover_frame(k);
            second_flight(k, &mut f);
            let (a, b) = (used.step(&f), new.step(&f));
            assert_eq!(a, b, "{mode:?} mode, tick {k}");
        }
        assert_eq!(
            new.isolated(),
            Sensor::Imu,
            "the second flight isolates too"
        );
    }
}

#[test]
fn the_recovery_starts_from_the_sample_before_the_anomalous_run() {
    // Fused attitude and gyro carry a tick counter in the trusted ring: the recovery must start
    // from the entry TRUST_MARGIN + run + 1 ticks back, before the attack lifted the statistic.
    let mut g = guard(DetectorKind::Innovation);
    for k in 0..20u32 {
        let mut f = hover_frame(k + 1);
        f.attitude = [k as f32 * 1e-3, 0.0, 0.0];
        f.gyro = [0.0, 0.0, k as f32 * 1e-3];
        g.trust.push(&f);
    }
    // Newest entry is k = 19. run = 2 -> back = 2 + 1 + 4 = 7 -> k = 13.
    g.detector.run = 2;
    let (att, rates) = g.trusted();
    let v = |k: u32| k as f32 * 1e-3;
    assert_eq!(att, [v(13), 0.0, 0.0]);
    assert_eq!(rates, [0.0, 0.0, v(13)]);
    g.detector.run = 0;
    assert_eq!(g.trusted().0[0], v(15));
    // A run longer than the ring: its oldest entry (k = 12).
    g.detector.run = 100;
    assert_eq!(g.trusted().0[0], v(12));
    // Fewer entries than that: the oldest one.
    let mut g = guard(DetectorKind::Innovation);
    for k in 0..3u32 {
        let mut f = hover_frame(k + 1);
        f.attitude = [(k + 1) as f32, 0.0, 0.0];
        g.trust.push(&f);
    }
    g.detector.run = 0;
    assert_eq!(g.trusted().0[0], 1.0);
    // Nothing trusted (no tick with both a fused attitude and a gyro sample): the
    // estimator's attitude, zero rates.
    let mut g = guard(DetectorKind::Innovation);
    for k in 1..=50 {
        let mut f = hover_frame(k);
        f.fresh = fresh::GYRO;
        f.gyro = [0.5, -0.3, 0.2];
        g.step(&f);
    }
    assert_eq!(g.trust.len(), 0);
    let (att, rates) = g.trusted();
    let x = g.svsf.x_post();
    assert_eq!(att, [x[6], x[7], x[8]]);
    assert!(att[0] > 0.01 && att[1] < -0.01, "{att:?}");
    assert_eq!(rates, [0.0; 3]);
}

// ---------------------------------------------------------------- the statistics

/// A deterministic noise source (xorshift), so every state's innovation is non-zero.
struct Noise(u32);
impl Noise {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        (self.0 as f32 / u32::MAX as f32) - 0.5
    }
}

#[test]
fn each_ratio_is_its_groups_windowed_innovation_over_its_nominal() {
    // Distinct nominals per group, so a group summed over the wrong states or divided by
    // another group's nominal shows. The reference: eq. 5 per state, from a stand-alone
    // estimator with a residual column per state, fed the same measurements; the guard's
    // window stores a tick's group sums instead, so the two agree to f32 rounding.
    use svsf_core::{mask, Measurement, Svsf};
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.detector.nominal = [1.0e-6, 2.0e-8, 3.0e-4, 4.0e-5, 5.0e-3];
    cfg.detector.warmup = 100_000; // statistics only
    let mut g = DefaultGuard::new(params(), cfg).unwrap();
    let mut per_state = Svsf::<20>::new(params(), cfg.svsf).unwrap();
    let mut n = Noise(12345);
    let mut checked = 0;
    for k in 1..=600 {
        let mut f = hover_frame(k);
        f.gyro = [n.next() * 0.02, n.next() * 0.03, n.next() * 0.04];
        f.attitude = [n.next() * 0.01, n.next() * 0.012, n.next() * 0.014];
        f.heading = n.next() * 0.05;
        f.position = [n.next() * 0.01, n.next() * 0.02, -1.0 + n.next() * 0.03];
        // (A velocity sample too: the guard's estimator takes none, nor does its residual.)
        f.velocity = [n.next(), n.next(), n.next()];
        f.fresh |= fresh::VELOCITY;
        let o = g.step(&f);
        let mut m = Measurement::default();
        m.z[0..3].copy_from_slice(&f.position);
        m.z[6] = f.attitude[0];
        m.z[7] = f.attitude[1];
        m.z[8] = f.heading;
        m.z[9..12].copy_from_slice(&f.gyro);
        m.fresh = mask::ROLL_PITCH | mask::RATES;
        if f.fresh & fresh::HEADING != 0 {
            m.fresh |= mask::YAW;
        }
        if f.fresh & fresh::POSITION != 0 {
            m.fresh |= mask::POSITION;
        }
        per_state.step(&f.u_prev, &m);
        if k < 100 {
            continue;
        }
        let r = per_state.residual();
        let s = |i: usize| r.sum(i);
        let c = |i: usize| r.count(i) as f32;
        let nom = cfg.detector.nominal;
        let want = [
            (s(0) + s(1) + s(2)) / ((c(0) + c(1) + c(2)) * nom[0]),
            (s(6) + s(7)) / ((c(6) + c(7)) * nom[1]),
            s(8) / (c(8) * nom[2]),
            (s(9) + s(10) + s(11)) / ((c(9) + c(10) + c(11)) * nom[3]),
        ];
        for (grp, (got, want)) in o.ratio.iter().zip(want).enumerate() {
            let rel = (got - want).abs() / want.abs().max(1e-30);
            assert!(rel < 1e-5, "tick {k} group {grp}: {got} vs {want}");
            assert!(want > 0.0);
        }
        // The guard's own window: a column per group, its count the group's measurements.
        let own = g.svsf().residual();
        assert_eq!(own.counts()[0] as f32, c(0) + c(1) + c(2), "tick {k}");
        assert_eq!(own.counts()[3] as f32, c(9) + c(10) + c(11), "tick {k}");
        assert_eq!(own.count(10), own.counts()[3]);
        assert_eq!(own.count(4), 0, "no velocity column");
        checked += 1;
    }
    assert_eq!(checked, 501);
}

#[test]
fn chattering_bits_follow_the_band_for_one_residual_window() {
    // The paper's rule reads the chattering, so the guard runs its estimator whatever the
    // SVSF setting says (GuardConfig::improved turns it off).
    let mut g = guard(DetectorKind::Paper);
    let w = g.svsf.residual().window() as u32;
    assert_eq!(w, 20);
    // A band of zero on q only (any CH_q beyond it) until tick 100, then a huge one: the q
    // bit stays for the window's remaining ticks, p and r never rise.
    g.cfg.detector.chatter_band = [1.0e30, 0.0, 1.0e30];
    let mut n = Noise(99);
    for k in 1..=200u32 {
        if k == 101 {
            g.cfg.detector.chatter_band = [1.0e30; 3];
        }
        let mut f = hover_frame(k);
        f.gyro = [n.next() * 0.02, n.next() * 0.02, n.next() * 0.02];
        f.attitude = [n.next() * 0.01, n.next() * 0.01, 0.0];
        let o = g.step(&f);
        assert_eq!(o.chattering & 0b101, 0, "tick {k}");
        if k == 100 {
            assert!(o.chatter[1] != 0.0, "the chattering estimator runs");
        }
        if (50..=100).contains(&k) || (101..100 + w).contains(&k) {
            assert_eq!(o.chattering, 0b010, "tick {k}");
        }
        if k >= 100 + w {
            assert_eq!(o.chattering, 0, "tick {k}");
        }
    }
    // Without the paper's rule the estimator is off (improved) and never chatters.
    let mut g = guard(DetectorKind::Innovation);
    g.cfg.detector.chatter_band = [0.0; 3];
    for k in 1..=100u32 {
        let o = g.step(&hover_frame(k));
        assert_eq!(o.chatter, [0.0; 3]);
        assert_eq!(o.chattering, 0);
    }
}

// ---------------------------------------------------------------- configuration

#[test]
fn the_presets_are_what_the_docs_say() {
    let d = detector(DetectorKind::ResidualOnly);
    let p = GuardConfig::paper(2e-3, d);
    assert_eq!(p.detector.kind, DetectorKind::Paper);
    assert_eq!(p.recovery_mode, RecoveryMode::Paper);
    assert!(p.svsf.chattering.enabled);
    assert!(p.fdi && p.recover);
    assert_eq!((p.svsf.dt, p.recovery.dt), (2e-3, 2e-3));
    assert_eq!(p.detector.threshold, d.threshold);
    let i = GuardConfig::improved(2e-3, d);
    assert_eq!(i.detector.kind, DetectorKind::Innovation);
    assert_eq!(i.recovery_mode, RecoveryMode::Observer);
    assert!(!i.svsf.chattering.enabled);
    assert!(i.fdi && i.recover);
    assert_eq!((i.svsf.dt, i.recovery.dt), (2e-3, 2e-3));
    assert_eq!(i.detector.nominal, d.nominal);
    assert_eq!(i.detector.confirm, d.confirm);
    // The guard keeps the mode it was given.
    let g = DefaultGuard::new(params(), GuardConfig::paper(1e-3, d)).unwrap();
    assert_eq!(g.recovery().mode(), RecoveryMode::Paper);
    assert_eq!(*g.detector(), GuardConfig::paper(1e-3, d).detector);
    let g = DefaultGuard::new(params(), GuardConfig::improved(1e-3, d)).unwrap();
    assert_eq!(g.recovery().mode(), RecoveryMode::Observer);
}

#[test]
fn every_bad_detector_field_is_named() {
    type Edit = fn(&mut DetectorConfig);
    let cases: [(Edit, Field); 12] = [
        (|d| d.nominal[4] = 0.0, Field::Nominal),
        (|d| d.nominal[0] = f32::NAN, Field::Nominal),
        (|d| d.nominal[2] = -1.0, Field::Nominal),
        (|d| d.threshold[3] = 0.0, Field::Threshold),
        (|d| d.threshold[0] = f32::INFINITY, Field::Threshold),
        (|d| d.threshold[1] = -2.0, Field::Threshold),
        (|d| d.chatter_band[2] = 0.0, Field::ChatterBand),
        (|d| d.chatter_band[0] = f32::NAN, Field::ChatterBand),
        (|d| d.persist = 0, Field::Persist),
        (|d| d.release = 0, Field::Release),
        (|d| d.confirm = 0, Field::Confirm),
        (|d| d.chatter_band[1] = -1.0, Field::ChatterBand),
    ];
    let good = detector(DetectorKind::Innovation);
    assert_eq!(good.validate(), Ok(()));
    for (edit, name) in cases {
        let mut d = good;
        edit(&mut d);
        assert_eq!(d.validate(), Err(Error::InvalidConfig(name)));
        let cfg = GuardConfig::improved(1e-3, d);
        assert!(matches!(
            DefaultGuard::new(params(), cfg),
            Err(Error::InvalidConfig(n)) if n == name
        ));
    }
    // The smallest legal values are legal.
    let mut d = good;
    d.persist = 1;
    d.release = 1;
    d.confirm = 1;
    d.warmup = 0;
    d.nominal = [f32::MIN_POSITIVE; GROUPS];
    assert_eq!(d.validate(), Ok(()));
    // The estimator's and the recovery's tick must agree.
    let mut cfg = GuardConfig::improved(1e-3, good);
    cfg.recovery.dt = 2e-3;
    assert!(DefaultGuard::new(params(), cfg).is_err());
}

// ---------------------------------------------------------------- inputs: faults, stale, pass-through

#[test]
fn a_non_finite_fresh_channel_is_a_fault_of_that_channel_only() {
    type Edit = fn(&mut Frame);
    let cases: [(Edit, u8); 6] = [
        (|f| f.gyro[2] = f32::NAN, fresh::GYRO),
        (|f| f.accel[0] = f32::INFINITY, fresh::ACCEL),
        (|f| f.attitude[1] = f32::NEG_INFINITY, fresh::ATTITUDE),
        (|f| f.heading = f32::NAN, fresh::HEADING),
        (|f| f.position[2] = f32::NAN, fresh::POSITION),
        (
            |f| {
                f.gyro[0] = f32::NAN;
                f.position[0] = f32::INFINITY;
            },
            fresh::GYRO | fresh::POSITION,
        ),
    ];
    for (edit, want) in cases {
        let mut g = guard(DetectorKind::Innovation);
        // Tick 20: every channel fresh.
        for k in 1..20 {
            g.step(&hover_frame(k));
        }
        let mut f = hover_frame(20);
        assert_eq!(f.fresh, 31);
        edit(&mut f);
        let o = g.step(&f);
        assert_eq!(o.faults, want);
        assert!(o.ratio.iter().all(|r| r.is_finite()));
        // Not fresh: not read, so not a fault.
        let mut f = hover_frame(21);
        edit(&mut f);
        f.fresh = 0;
        assert_eq!(g.step(&f).faults, 0);
    }
}

#[test]
fn the_imu_feedback_passes_through_and_holds_its_last_finite_value() {
    let mut g = guard(DetectorKind::Innovation);
    let mut f = hover_frame(1);
    f.attitude = [0.1, -0.2, 0.3];
    f.gyro = [0.4, -0.5, 0.6];
    let o = g.step(&f);
    assert_eq!(o.source, FeedbackSource::Imu);
    assert_eq!(o.feedback.attitude, [0.1, -0.2, 0.3]);
    assert_eq!(o.feedback.rates, [0.4, -0.5, 0.6]);
    assert!(o.feedback.valid);
    let mut f = hover_frame(2);
    f.attitude = [0.7, f32::NAN, 0.8];
    f.gyro = [f32::INFINITY, 0.9, 1.0];
    let o = g.step(&f);
    assert_eq!(o.feedback.attitude, [0.7, -0.2, 0.8]);
    assert_eq!(o.feedback.rates, [0.4, 0.9, 1.0]);
    // Valid while neither the attitude nor the gyro is stale: a tick without their samples
    // (a slower sensor) is still valid, until the channel's timeout.
    for fr in [fresh::GYRO, fresh::ATTITUDE, fresh::POSITION, 0] {
        let mut f = hover_frame(3);
        f.fresh = fr;
        assert!(g.step(&f).feedback.valid, "fresh {fr:b}");
    }
    // Fresh but non-finite is not a good sample: once the gyro has had none for its timeout
    // (50 ms), the feedback is not valid, and the next good sample makes it valid again.
    let mut k = 4;
    let mut last = true;
    while k < 4 + 60 {
        let mut f = hover_frame(k);
        f.gyro[0] = f32::NAN;
        last = g.step(&f).feedback.valid;
        if !last {
            break;
        }
        k += 1;
    }
    assert!(
        !last && (49..=53).contains(&(k - 4)),
        "stale after {} ticks",
        k - 4
    );
    // (The staleness monitor checks one channel a tick: within 6 ticks of good samples.)
    let back = (1..=8).find(|j| g.step(&hover_frame(k + j)).feedback.valid);
    assert!(
        back.is_some_and(|j| j <= 6),
        "valid again after {back:?} ticks"
    );
}

#[test]
fn a_channel_that_stops_is_stale_after_its_timeout_and_clears_with_the_next_sample() {
    // Channel i stops after tick 1000 and comes back at tick 2000 (position every 20 ticks,
    // heading every 10, the others every tick).
    for (i, bit) in [
        fresh::GYRO,
        fresh::ACCEL,
        fresh::ATTITUDE,
        fresh::HEADING,
        fresh::POSITION,
    ]
    .into_iter()
    .enumerate()
    {
        let limit = STALE_US[i] / 1000;
        let mut g = guard(DetectorKind::Innovation);
        let mut first = None;
        let mut last = None;
        for k in 1..=3000u32 {
            let mut f = hover_frame(k);
            if (1001..2000).contains(&k) {
                f.fresh &= !bit;
            }
            let o = g.step(&f);
            assert_eq!(o.stale & !bit, 0, "channel {i} tick {k}: only that channel");
            if o.stale & bit != 0 {
                first.get_or_insert(k);
                last = Some(k);
            }
        }
        let (first, last) = (first.expect("never stale"), last.unwrap());
        // The last good sample: tick 1000. Stale once it is more than `limit` ms old; late by
        // the 5-tick check rotation twice at most (the sample is timed at its channel's next
        // check, the timeout seen at a later one), plus one per position tick skipped
        // (measured: 1 to 9 ticks late).
        assert!(
            (1000 + limit + 1..=1000 + limit + 10).contains(&first),
            "channel {i}: stale from {first}"
        );
        // Cleared within the rotation after its first sample back (tick 2000).
        assert!(
            (2000..=2006).contains(&last),
            "channel {i}: stale until {last}"
        );
    }
}

// ---------------------------------------------------------------- only fresh samples are read

/// Garbage in every channel that is not fresh this tick (the frame's contract: a channel's
/// value is read only on the ticks its bit is set; the IMU feedback passes the frame's
/// attitude and gyro through as they are, flagged invalid when neither is fresh).
fn garbage_when_stale(f: &mut Frame, k: u32) {
    if f.fresh & fresh::POSITION == 0 {
        f.position = [5.0 + k as f32, -3.0, 7.0];
        f.position_time_us = f.t_us.wrapping_add(123_456);
    }
    if f.fresh & fresh::HEADING == 0 {
        f.heading = 2.0;
    }
    if f.fresh & fresh::ACCEL == 0 {
        f.accel = [50.0; 3];
    }
    if f.fresh & fresh::GYRO == 0 {
        f.gyro = [9.0, -9.0, 9.0];
    }
}

#[test]
fn channels_that_are_not_fresh_are_not_read() {
    // The fused attitude comes at 250 Hz, the gyro every tick; a gyro bias from tick 1501
    // isolates the IMU and the recovery flies on position + heading. The same flight with
    // garbage in the stale channels gives the same decisions, statistics and recovery.
    let frames = |garbage: bool| {
        move |k: u32, f: &mut Frame| {
            if !k.is_multiple_of(4) {
                f.fresh &= !fresh::ATTITUDE;
                if garbage {
                    f.attitude = [0.3, -0.3, 1.0];
                }
            }
            gyro_attack(k, f);
            if k.is_multiple_of(7) {
                f.fresh &= !fresh::GYRO;
            }
            if garbage {
                garbage_when_stale(f, k);
            }
        }
    };
    let clean = run(improved(DetectorKind::Innovation), 2500, frames(false));
    let dirty = run(improved(DetectorKind::Innovation), 2500, frames(true));
    assert_eq!(clean.guard.isolated(), Sensor::Imu);
    for (k, (a, b)) in clean.outs.iter().zip(dirty.outs.iter()).enumerate() {
        let k = k + 1;
        assert_eq!(
            (a.state, a.isolated, a.anomaly, a.source, a.stale, a.faults),
            (b.state, b.isolated, b.anomaly, b.source, b.stale, b.faults),
            "tick {k}"
        );
        assert_eq!(a.ratio, b.ratio, "tick {k}");
        if a.source == FeedbackSource::Recovery {
            assert_eq!(a.feedback, b.feedback, "tick {k}");
        }
    }
    // The recovery started from a trusted (fresh) sample, not from the garbage attitude.
    let ti = dirty.guard.isolation_us().unwrap() / 1000;
    let fb = dirty.outs[ti as usize - 1].feedback;
    assert!(fb.attitude.iter().all(|a| a.abs() < 0.01), "{fb:?}");
}

#[test]
fn the_cross_check_takes_the_heading_from_the_compass_not_the_imu() {
    // The vehicle heads east (yaw pi/2) and is pushed north by a constant horizontal thrust
    // of 1 m/s^2 against its linear drag (velocity (A m/c)(1 - exp(-c t/m))): its thrust
    // direction a - g + (c/m) v is constant and tilted toward north, which at yaw pi/2 is a
    // roll of -asin(1/|thrust|) and no pitch. The fused
    // attitude says exactly that, but its own yaw is wrong (0): the cross-check must read
    // the compass (IMU-independent), and then agrees with the fused roll and pitch.
    let g0 = 9.80665f32;
    let n = (1.0 + g0 * g0).sqrt();
    let roll = -(1.0 / n).asin();
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.detector.warmup = 100_000;
    let flight = |heading: f32, fused_roll: f32, fused_pitch: f32| {
        run(cfg, 3000, move |_, f| {
            let t = f.position_time_us as f32 * 1e-6;
            let c = params().linear_drag / params().mass;
            f.position = [(1.0 / c) * (t - (1.0 - (-c * t).exp()) / c), 0.0, -1.0];
            // The compass at 100 Hz; between its samples the field holds garbage (not read).
            f.heading = if f.fresh & fresh::HEADING != 0 {
                heading
            } else {
                heading + 1.0
            };
            f.attitude = [fused_roll, fused_pitch, 0.0];
        })
    };
    let cross = |r: Run| r.outs.last().unwrap().ratio[CR];
    let east = core::f32::consts::FRAC_PI_2;
    // (roll error)^2 / nominal: the fit is exact on this path (recovered roll -0.10162 rad
    // against -0.10162), measured below 1e-4.
    let c = cross(flight(east, roll, 0.0));
    assert!(c < 1e-3, "agreeing attitude: cross ratio {c}");
    // The same fused roll as a pitch (what yaw 0 would give): 2 (0.1016 rad)^2 / nominal.
    let want = 2.0 * roll * roll / 0.00324129;
    let c = cross(flight(east, 0.0, roll));
    assert!(
        (c / want - 1.0).abs() < 0.05,
        "cross ratio {c}, want {want}"
    );
    // Heading north, the same push is a pitch (nose down) and no roll: agreeing again.
    let c = cross(flight(0.0, 0.0, roll));
    assert!(c < 1e-3, "agreeing attitude heading north: cross ratio {c}");
    // Sign errors show: the opposite roll is (2 x 0.1016 rad)^2 off.
    let c = cross(flight(east, -roll, 0.0));
    let want = 4.0 * roll * roll / 0.00324129;
    assert!(
        (c / want - 1.0).abs() < 0.05,
        "cross ratio {c}, want {want}"
    );
}

#[test]
fn a_channel_is_stale_only_when_older_than_its_limit() {
    // At the check of channel 0 (the gyro): exactly STALE_US old is not stale, 1 us more is.
    let mut g = guard(DetectorKind::Innovation);
    g.step(&hover_frame(1));
    for (age, stale) in [(STALE_US[0], false), (STALE_US[0] + 1, true)] {
        g.stale.last_good_us[0] = 1_000_000;
        g.stale.seen = 0;
        g.stale.next = 0;
        let mut f = hover_frame(2);
        f.t_us = 1_000_000 + age;
        f.fresh = 0;
        assert_eq!(g.step(&f).stale & fresh::GYRO != 0, stale, "age {age}");
    }
    // Wrapping time: a sample just before the wrap and a check just after it is fresh.
    g.stale.last_good_us[0] = u32::MAX - 10;
    g.stale.seen = 0;
    g.stale.next = 0;
    let mut f = hover_frame(2);
    f.t_us = 100;
    f.fresh = 0;
    assert_eq!(g.step(&f).stale & fresh::GYRO, 0);
}

#[test]
fn only_ticks_with_a_fresh_attitude_and_gyro_are_trusted() {
    let mut g = guard(DetectorKind::Innovation);
    for (k, (fr, pushed)) in [
        (fresh::GYRO | fresh::ATTITUDE, true),
        (fresh::GYRO, false),
        (fresh::ATTITUDE, false),
        (fresh::ACCEL | fresh::HEADING, false),
        (fresh::GYRO | fresh::ATTITUDE | fresh::ACCEL, true),
    ]
    .into_iter()
    .enumerate()
    {
        let before = g.trust.len();
        let mut f = hover_frame(k as u32 + 1);
        f.fresh = fr;
        g.step(&f);
        assert_eq!(g.trust.len(), before + pushed as usize, "fresh {fr:b}");
    }
    // A fresh but non-finite gyro sample is not trusted either.
    let before = g.trust.len();
    let mut f = hover_frame(9);
    f.fresh = fresh::GYRO | fresh::ATTITUDE;
    f.gyro[2] = f32::NAN;
    g.step(&f);
    assert_eq!(g.trust.len(), before);
}

/// The paper vehicle's INS step test (`paper.toml`) with thresholds `thr`, under `kind`.
fn with_ins(kind: DetectorKind, thr: [f32; 2]) -> GuardConfig {
    let mut cfg = improved(kind);
    cfg.detector.ins_gain = [0.245496, 1.72466, -3.15965, -2.45683];
    cfg.detector.ins_innovation_var = 3.31344e-07;
    cfg.detector.ins_fix_dt = 0.02;
    cfg.detector.ins_threshold = thr;
    cfg
}

/// A north position drift of `rate` m/s from 22 s (synthetic hover frames).
fn drift(rate: f32) -> impl Fn(u32, &mut Frame) {
    move |k, f| {
        if k > 22_000 {
            f.position[0] += rate * (k - 22_000) as f32 * 1e-3;
        }
    }
}

#[test]
fn the_ins_test_runs_when_either_threshold_is_set_and_not_when_both_are_off() {
    // (Its ratio is its GLR over the threshold: with 1e30 tiny, but not zero, once it runs.)
    let late = |r: &Run, h: usize| {
        r.outs[21_000..]
            .iter()
            .map(|o| o.ins[h])
            .fold(0.0f32, f32::max)
    };
    // (Fixes with a millimetre of deterministic jitter: the innovations are not all zero.)
    let jitter = |k: u32, f: &mut Frame| f.position[0] += ((k * 7919) % 13) as f32 * 1e-4;
    let only_accel = run(
        with_ins(DetectorKind::Innovation, [1.0e30, 40.0]),
        22_000,
        jitter,
    );
    assert!(late(&only_accel, 0) > 0.0 && late(&only_accel, 1) > 0.0);
    let only_vel = run(
        with_ins(DetectorKind::Innovation, [40.0, 1.0e30]),
        22_000,
        jitter,
    );
    assert!(late(&only_vel, 0) > 0.0 && late(&only_vel, 1) > 0.0);
    let off = run(
        with_ins(DetectorKind::Innovation, [1.0e30; 2]),
        22_000,
        jitter,
    );
    assert!(off.outs.iter().all(|o| o.ins == [0.0; 2]));
    // Nominal: no INS anomaly bit.
    assert!(only_vel
        .outs
        .iter()
        .all(|o| o.anomaly & (1 << ANOMALY_INS) == 0));
}

#[test]
fn a_slow_drift_raises_the_ins_bit_then_the_position_is_isolated_and_detected_first() {
    // 0.05 m/s: under every windowed test.
    let r = run(
        with_ins(DetectorKind::Innovation, [95.6, 150.4]),
        26_000,
        drift(0.05),
    );
    assert_eq!(r.guard.isolated(), Sensor::Position);
    let bit = r
        .outs
        .iter()
        .position(|o| o.anomaly & (1 << ANOMALY_INS) != 0)
        .expect("the INS bit rose");
    let first = r.guard.first_detection_us().unwrap();
    assert_eq!(
        first,
        (bit as u32 + 1) * 1000,
        "the first detection is the INS bit's tick"
    );
    let iso = r.guard.isolation_us().unwrap();
    assert!(
        iso > first + 900_000 && iso < first + 1_200_000,
        "{first} {iso}"
    );
    assert_eq!(r.guard.diagnostics().rule, Rule::InsStep);
    // (Only the INS bit: nothing else was anomalous.)
    assert!(r.outs[..(iso / 1000) as usize - 1]
        .iter()
        .all(|o| o.anomaly & !(1 << ANOMALY_INS) == 0));
}

#[test]
fn the_ins_verdict_is_the_innovation_rules_only_and_never_overrides_another_rule() {
    // The paper's rule does not read it.
    let r = run(
        with_ins(DetectorKind::Paper, [95.6, 150.4]),
        26_000,
        drift(0.05),
    );
    assert_eq!(r.guard.isolated(), Sensor::None);
    // The acceleration step's GLR alone raises no bit and names nothing.
    let r = run(
        with_ins(DetectorKind::Innovation, [1.0e20, 40.0]),
        26_000,
        |k, f| {
            if k > 22_000 {
                f.accel[1] += 0.3;
            }
        },
    );
    assert!(r.outs.iter().any(|o| o.ins[1] > 1.0));
    assert_eq!(r.guard.isolated(), Sensor::None);
    assert!(r.outs.iter().all(|o| o.anomaly == 0));
    // A position jump the windowed test names at once stays named (the INS verdict, None
    // then, does not replace it).
    let r = run(
        with_ins(DetectorKind::Innovation, [95.6, 150.4]),
        22_100,
        |k, f| {
            if k > 22_000 {
                f.position[0] += 0.5;
            }
        },
    );
    assert_eq!(r.guard.isolated(), Sensor::Position);
    assert!(r.guard.isolation_us().unwrap() < 22_100_000);
    assert_eq!(r.guard.diagnostics().rule, Rule::Position);
}

#[test]
fn the_ins_settings_are_checked() {
    let ok = with_ins(DetectorKind::Innovation, [95.6, 150.4]).detector;
    assert_eq!(ok.validate(), Ok(()));
    assert_eq!(DetectorConfig::default().validate(), Ok(()));
    let bad = |edit: &dyn Fn(&mut DetectorConfig), field: Field| {
        let mut d = ok;
        edit(&mut d);
        assert_eq!(d.validate(), Err(Error::InvalidConfig(field)));
    };
    bad(&|d| d.ins_gain[2] = f32::NAN, Field::InsGain);
    bad(&|d| d.ins_gain[0] = f32::INFINITY, Field::InsGain);
    bad(&|d| d.ins_innovation_var = 0.0, Field::InsInnovationVar);
    bad(&|d| d.ins_fix_dt = 0.0, Field::InsFixDt);
    bad(&|d| d.ins_fix_dt = 1.5, Field::InsFixDt);
    bad(&|d| d.ins_fix_dt = f32::NAN, Field::InsFixDt);
    bad(&|d| d.ins_threshold[1] = 0.0, Field::InsThreshold);
    bad(&|d| d.ins_threshold[0] = -1.0, Field::InsThreshold);
    let mut d = ok;
    d.ins_fix_dt = 1.0;
    assert_eq!(d.validate(), Ok(()));
    assert_eq!(Field::InsGain.name(), "ins_gain");
    assert_eq!(Field::InsThreshold.name(), "ins_threshold");
}

#[test]
fn with_the_chattering_estimator_off_its_signals_stay_zero() {
    // (The improved guard turns it off; its signals and bits are then the zeroed state's,
    // whatever the gyro does. With the paper rule it runs: the signals move.)
    let attack = |k: u32, f: &mut Frame| {
        if k > 1200 {
            let s = (k % 40) as f32 / 20.0 - 1.0;
            f.gyro[1] = 0.5 * s;
            f.u_prev[0] += 0.05 * s;
            f.u_prev[2] -= 0.05 * s;
        }
    };
    // (Monitoring only: the estimator keeps running after the attack.)
    let mut off = improved(DetectorKind::Innovation);
    off.fdi = false;
    let r = run(off, 2000, attack);
    assert!(r
        .outs
        .iter()
        .all(|o| o.chatter == [0.0; 3] && o.chattering == 0));
    let mut on = off;
    on.svsf.chattering.enabled = true;
    let r = run(on, 2000, attack);
    assert!(r.outs.iter().any(|o| o.chatter != [0.0; 3]));
}

/// The INS step test is asked for by either threshold below `1e30`, or by a NaN one (the
/// M4 build refuses such a config, the host build runs the test): `1e30` itself is off.
#[test]
fn the_ins_test_is_requested_by_either_threshold_below_1e30_or_nan() {
    let with = |t: [f32; 2]| DetectorConfig {
        ins_threshold: t,
        ..DetectorConfig::default()
    };
    assert!(!with([1.0e30, 1.0e30]).ins_requested());
    assert!(!with([f32::INFINITY, 2.0e30]).ins_requested());
    assert!(with([1.0e30, 150.0]).ins_requested());
    assert!(with([95.0, 1.0e30]).ins_requested());
    assert!(with([0.999e30, 1.0e30]).ins_requested());
    assert!(with([f32::NAN, 1.0e30]).ins_requested());
    assert!(with([1.0e30, f32::NAN]).ins_requested());
}

/// `Guard::init_at` writes every field: a guard built over memory filled with one byte
/// pattern equals one built over another, field by field (`Debug` prints every field), and
/// flies the same. A field the constructors forget would show its pattern.
#[test]
fn a_guard_built_in_place_is_whole_whatever_the_memory_held() {
    let cfgs = [
        improved(DetectorKind::Innovation),
        GuardConfig::paper(1e-3, detector(DetectorKind::Paper)),
    ];
    for cfg in cfgs {
        let mut built = Vec::new();
        for fill in [0x00u8, 0x01] {
            let mut slot = Box::new(MaybeUninit::<DefaultGuard>::uninit());
            // SAFETY: bytes of a MaybeUninit (0 and 1 are valid bools, tags and integers).
            #[allow(unsafe_code)]
            unsafe {
                core::ptr::write_bytes(slot.as_mut_ptr(), fill, 1);
            }
            let g = DefaultGuard::init_at(&mut slot, &params(), &cfg).unwrap();
            let mut outs = std::string::String::new();
            for k in 0..300 {
                let mut f = hover_frame(k);
                gyro_attack(k, &mut f);
                outs.push_str(&std::format!("{:?}", g.step(&f)));
            }
            built.push((std::format!("{g:?}"), outs));
        }
        assert_eq!(built[0], built[1]);
        // And `new` is the same guard.
        let g = DefaultGuard::new(params(), cfg).unwrap();
        assert_eq!(
            std::format!("{:?}", DefaultGuard::new(params(), cfg).unwrap()),
            std::format!("{g:?}")
        );
    }
}

/// A failed `init_at` writes nothing, and `validate` agrees with `new` on every error.
#[test]
fn a_failed_init_in_place_leaves_the_slot_as_it_was() {
    let good = improved(DetectorKind::Innovation);
    let mut bad = good;
    bad.recovery.gains[1] = -1.0;
    let mut bad_dt = good;
    bad_dt.recovery.dt = 2e-3;
    let mut bad_window = good;
    bad_window.svsf.residual_window = 0;
    let mut bad_fit = good;
    bad_fit.recovery.fit.window = 99;
    for cfg in [bad, bad_dt, bad_window, bad_fit] {
        let mut slot = Box::new(MaybeUninit::<DefaultGuard>::uninit());
        let g = DefaultGuard::init_at(&mut slot, &params(), &good).unwrap();
        for k in 0..50 {
            g.step(&hover_frame(k));
        }
        let before = std::format!("{g:?}");
        let err = DefaultGuard::init_at(&mut slot, &params(), &cfg).map(|_| ());
        assert!(err.is_err());
        assert_eq!(err, DefaultGuard::validate(&params(), &cfg));
        assert_eq!(
            err.map_err(|e| std::format!("{e:?}")),
            DefaultGuard::new(params(), cfg)
                .map(|_| ())
                .map_err(|e| std::format!("{e:?}"))
        );
        // SAFETY: the first init_at succeeded; the failed one wrote nothing.
        #[allow(unsafe_code)]
        let g = unsafe { slot.assume_init_ref() };
        assert_eq!(std::format!("{g:?}"), before);
    }
    assert_eq!(DefaultGuard::validate(&params(), &good), Ok(()));
}

/// A live update of the thresholds keeps the state (a latched isolation, the recovery) and
/// takes effect from the next tick; a bad one changes nothing.
#[test]
fn the_detector_is_updated_live_without_clearing_the_state() {
    let mut g = guard(DetectorKind::Innovation);
    for k in 0..40 {
        let mut f = hover_frame(k);
        gyro_attack(k, &mut f);
        g.step(&f);
    }
    let before = std::format!("{g:?}");
    let (ticks, isolated, recovering, ratio) = (g.ticks, g.isolated, g.recovering, g.ratio);
    let mut bad = g.cfg.detector;
    bad.persist = 0;
    assert_eq!(
        g.set_detector(&bad, true, true),
        Err(Error::InvalidConfig(Field::Persist))
    );
    assert_eq!(std::format!("{g:?}"), before);
    let mut d = g.cfg.detector;
    d.threshold = [1.0e6; GROUPS];
    assert_eq!(g.set_detector(&d, true, false), Ok(()));
    assert_eq!(
        (g.cfg.detector.threshold, g.cfg.recover),
        ([1.0e6; GROUPS], false)
    );
    // The state is kept: the ticks, the isolation, the recovery and the statistics.
    assert_eq!(
        (g.ticks, g.isolated, g.recovering, g.ratio),
        (ticks, isolated, recovering, ratio)
    );
    assert_eq!(ticks, 40);
}

/// While recovering (the estimator does not run) the motor commands are still checked: a
/// non-finite or out-of-range one sets `FAULT_MOTORS` beside the channel faults, good ones
/// do not.
#[test]
fn while_recovering_a_bad_motor_command_is_still_a_fault() {
    let mut g = DefaultGuard::new(params(), improved(DetectorKind::Innovation)).unwrap();
    let mut k = 0;
    while !g.recovering && k < 3000 {
        let mut f = hover_frame(k);
        gyro_attack(k, &mut f);
        g.step(&f);
        k += 1;
    }
    assert!(g.recovering);
    let f = hover_frame(k);
    assert_eq!(g.step(&f).faults, 0);
    let mut f = hover_frame(k + 1);
    f.u_prev[0] = f32::NAN;
    f.gyro[0] = f32::NAN;
    assert_eq!(g.step(&f).faults, fresh::GYRO | FAULT_MOTORS);
    let mut f = hover_frame(k + 2);
    f.u_prev[3] = 1.5;
    assert_eq!(g.step(&f).faults, FAULT_MOTORS);
}

/// Idle, a fit is judged on the span the history will have once the recovery records every
/// tick: its 55 gaps of the spacing, or of the tick where the tick is longer.
#[test]
fn an_idle_alignment_is_judged_on_the_recoverys_history_span() {
    use crate::recovery::why;
    let t = 1_000_000;
    // 1 kHz, spacing 1,900 us: 55 x 1.9 ms = 104.5 ms. 400 Hz: the tick, 2.5 ms, is the
    // entries' spacing: 137.5 ms. (A fresh guard each: one aligned fit keeps it ready.)
    for (dt, age, ready) in [
        (1.0e-3, 104_500u32, true),
        (1.0e-3, 104_501, false),
        (2.5e-3, 137_500, true),
        (2.5e-3, 137_501, false),
    ] {
        let mut g = guard(DetectorKind::Innovation);
        g.recovery.note_idle_alignment(t, t - age, dt);
        let h = g.recovery.health(t, false);
        assert_eq!(
            (h.ready, h.reason == why::FIT_TOO_OLD),
            (ready, !ready),
            "{dt} {age}"
        );
    }
}

#[test]
fn a_negative_least_specific_force_is_refused() {
    let mut cfg = improved(DetectorKind::Innovation);
    cfg.recovery.min_specific_force = -1.0;
    assert_eq!(
        DefaultGuard::validate(&params(), &cfg),
        Err(Error::InvalidConfig(Field::MinSpecificForce))
    );
}

// ---------------------------------------------------------------- the diagnostics record

#[test]
fn each_rule_is_recorded_with_the_sensor_it_names() {
    // The innovation rule, group by group (as in its own test above).
    let cases: &[(&[usize], Sensor, Rule)] = &[
        (&[RT], Sensor::Imu, Rule::Rates),
        (&[RT, P, HD], Sensor::Imu, Rule::Rates),
        (&[P], Sensor::Position, Rule::Position),
        (&[P, HD], Sensor::Position, Rule::Position),
        (&[HD], Sensor::Compass, Rule::Heading),
        (&[HD, RP, CR], Sensor::Compass, Rule::Heading),
    ];
    for (groups, sensor, rule) in cases {
        let mut g = guard(DetectorKind::Innovation);
        assert_eq!(isolate_with(&mut g, groups, 0), *sensor, "{groups:?}");
        assert_eq!(g.detector.rule, *rule, "{groups:?}");
    }
    // Roll/pitch confirmed by the cross-check.
    let mut g = guard(DetectorKind::Innovation);
    for _ in 1..g.cfg.detector.confirm {
        isolate_with(&mut g, &[RP, CR], 0);
    }
    assert_eq!(g.detector.rule, Rule::None, "nothing named yet");
    assert_eq!(isolate_with(&mut g, &[RP, CR], 0), Sensor::Imu);
    assert_eq!(g.detector.rule, Rule::AttitudeCross);
    // The long-window heading test, once held.
    let d = detector(DetectorKind::Innovation);
    let hold = (DRIFT_HOLD_S / 1e-3).round() as usize;
    let mut g = guard(DetectorKind::Innovation);
    let named: Vec<Sensor> = (0..d.persist as usize + hold)
        .map(|_| tick_drift(&mut g, &[], 2.0))
        .collect();
    assert_eq!(named.last(), Some(&Sensor::Compass));
    assert_eq!(g.detector.rule, Rule::HeadingDrift);
    // The cross-check's lead rule (an impulse) and its persistence rule.
    let with = |n: u16, m: u16| {
        let mut cfg = GuardConfig::improved(1e-3, detector(DetectorKind::Innovation));
        cfg.detector.cross_persist = n;
        cfg.detector.cross_impulse = m;
        DefaultGuard::new(params(), cfg).unwrap()
    };
    let mut g = with(40, 40);
    for _ in 0..d.persist {
        tick_with(&mut g, &[CR]);
    }
    let named: Vec<Sensor> = (0..d.release).map(|_| tick_with(&mut g, &[])).collect();
    assert_eq!(named.last(), Some(&Sensor::Position));
    assert_eq!(g.detector.rule, Rule::CrossImpulse);
    let mut g = with(12, 1);
    let named: Vec<Sensor> = (0..d.persist + 11)
        .map(|_| tick_with(&mut g, &[CR]))
        .collect();
    assert_eq!(named.last(), Some(&Sensor::Imu));
    assert_eq!(g.detector.rule, Rule::CrossPersist);
    // The paper's rule: chattering, the heading alone, anything else.
    let mut g = guard(DetectorKind::Paper);
    assert_eq!(isolate_with(&mut g, &[P], 0b010), Sensor::Imu);
    assert_eq!(g.detector.rule, Rule::PaperChattering);
    for (groups, sensor, rule) in [
        (&[HD][..], Sensor::Compass, Rule::PaperHeading),
        (&[P, HD][..], Sensor::Position, Rule::PaperPosition),
    ] {
        let mut g = guard(DetectorKind::Paper);
        let named: Vec<Sensor> = (0..g.cfg.detector.confirm)
            .map(|_| isolate_with(&mut g, groups, 0))
            .collect();
        assert_eq!(named.last(), Some(&sensor), "{groups:?}");
        assert_eq!(g.detector.rule, rule, "{groups:?}");
    }
    // The residual-only baseline.
    let mut g = guard(DetectorKind::ResidualOnly);
    g.ratio = [30.0, 0.0, 60.0, 0.0, 0.0];
    assert_eq!(isolate_with(&mut g, &[P, HD], 0), Sensor::Position);
    assert_eq!(g.detector.rule, Rule::LargestRatio);
}

/// Every field the record shares with the tick's output is the output's.
fn assert_record_is_the_output(d: &Diagnostics, o: &Output, k: u32) {
    assert_eq!(
        (d.state, d.source, d.isolated, d.isolated_motor),
        (o.state, o.source, o.isolated, o.isolated_motor),
        "tick {k}"
    );
    assert_eq!(
        (d.anomaly, d.chattering, d.faults, d.stale),
        (o.anomaly, o.chattering, o.faults, o.stale),
        "tick {k}"
    );
    assert_eq!(
        (
            d.ratio,
            d.chatter,
            d.heading_drift,
            d.ins,
            d.motor_efficiency
        ),
        (
            o.ratio,
            o.chatter,
            o.heading_drift,
            o.ins,
            o.motor_efficiency
        ),
        "tick {k}"
    );
    let h = &o.recovery;
    assert_eq!(
        (
            d.health & diagnostics_health::USABLE != 0,
            d.health & diagnostics_health::READY != 0,
            d.health_reason,
            d.skipped,
            d.correction_age_us
        ),
        (h.usable, h.ready, h.reason, h.skipped, h.correction_age_us),
        "tick {k}"
    );
}

#[test]
fn the_diagnostics_record_is_the_last_tick_and_names_the_isolating_rule() {
    // Before the first tick.
    let g = guard(DetectorKind::Innovation);
    let d = g.diagnostics();
    assert_eq!((d.ticks, d.t_us, d.events, d.rule), (0, 0, 0, Rule::None));
    assert_eq!((d.state, d.motor_efficiency), (DetectionState::Warmup, 1.0));
    // A gyro attack, with a NaN gyro sample before it and the position stopping after it.
    let mut g = DefaultGuard::new(params(), improved(DetectorKind::Innovation)).unwrap();
    let mut last_report = StepReport::default();
    for k in 1..=2500u32 {
        let mut f = hover_frame(k);
        gyro_attack(k, &mut f);
        if k == 700 {
            f.gyro[2] = f32::NAN;
        }
        if k > 1900 {
            f.fresh &= !fresh::POSITION;
        }
        let o = g.step(&f);
        let d = g.diagnostics();
        assert_record_is_the_output(&d, &o, k);
        assert_eq!((d.t_us, d.ticks), (f.t_us, k));
        // The estimator's report and innovations: this tick's while it runs, held after.
        if !g.recovering() || d.isolation_us == f.t_us {
            last_report = o.report;
        }
        assert_eq!(
            (d.corrected, d.report_flags),
            (last_report.corrected, last_report.flags),
            "tick {k}"
        );
        assert_eq!(
            o.report.rejected, 0,
            "tick {k}: the estimator gets good channels only"
        );
        assert_eq!(&d.innovation, g.svsf().e_prior(), "tick {k}");
        if k == 700 {
            assert_eq!(d.faults, fresh::GYRO);
        }
        if g.isolated() == Sensor::None {
            assert_eq!(
                (d.rule, d.events & diagnostics_event::ISOLATED),
                (Rule::None, 0)
            );
        }
    }
    let d = g.diagnostics();
    assert_eq!((d.isolated, d.rule), (Sensor::Imu, Rule::Rates));
    assert_eq!(
        d.events,
        diagnostics_event::DETECTED | diagnostics_event::ISOLATED
    );
    assert_eq!(Some(d.isolation_us), g.isolation_us());
    assert_eq!(Some(d.detection_us), g.first_detection_us());
    // The fixes stopped 600 ms ago: not usable, and the record says why.
    assert_eq!(d.health & diagnostics_health::USABLE, 0);
    assert_eq!(d.health_reason, crate::recovery::why::NO_FIX);
    // Reset forgets it.
    g.reset();
    let d = g.diagnostics();
    assert_eq!((d.ticks, d.rule, d.events, d.faults), (0, Rule::None, 0, 0));
    assert_eq!((d.corrected, d.t_us), (0, 0));

    // Each rule through the guard's own tick, latched with its isolation.
    let rule_of = |cfg: GuardConfig, ticks: u32, edit: fn(u32, &mut Frame)| {
        let r = run(cfg, ticks, edit);
        let d = r.guard.diagnostics();
        assert_eq!(d.isolated, r.guard.isolated());
        (d.isolated, d.rule)
    };
    assert_eq!(
        rule_of(improved(DetectorKind::Innovation), 3000, tilt_attack),
        (Sensor::Imu, Rule::AttitudeCross)
    );
    assert_eq!(
        rule_of(improved(DetectorKind::ResidualOnly), 3000, tilt_attack),
        (Sensor::Imu, Rule::LargestRatio)
    );
    let mut paper = GuardConfig::paper(1e-3, calibrated(DetectorKind::Paper));
    paper.recover = false;
    assert_eq!(
        rule_of(paper, 3000, tilt_attack),
        (Sensor::Position, Rule::PaperPosition)
    );
    assert_eq!(
        rule_of(improved(DetectorKind::Innovation), 1600, |k, f| {
            if k > 1500 {
                f.position[0] += 0.5
            }
        }),
        (Sensor::Position, Rule::Position)
    );
}

#[test]
fn on_the_isolation_tick_the_feedback_is_the_recoverys_start_and_it_steps_from_the_next() {
    // A slow, consistent yaw (the gyro's r, the fused yaw and the compass agree): the trusted
    // rates are not zero, so a step moves the attitude.
    let yawing = |k: u32, f: &mut Frame| {
        let yaw = 0.002 * k as f32 * 1e-3;
        f.gyro[2] = 0.002;
        f.attitude[2] = yaw;
        f.heading = yaw;
        gyro_attack(k, f);
    };
    let mut g = DefaultGuard::new(params(), improved(DetectorKind::Innovation)).unwrap();
    let mut outs = Vec::new();
    for k in 1..=1600u32 {
        let mut f = hover_frame(k);
        yawing(k, &mut f);
        outs.push(g.step(&f));
    }
    let ti = (g.isolation_us().expect("isolated") / 1000) as usize;
    let (iso, next) = (&outs[ti - 1], &outs[ti]);
    assert_eq!(
        (iso.source, outs[ti - 2].source),
        (FeedbackSource::Recovery, FeedbackSource::Imu)
    );
    // The isolation tick: exactly the trusted attitude and rates the recovery started from.
    let (att, rates) = g.trusted();
    assert_eq!((iso.feedback.attitude, iso.feedback.rates), (att, rates));
    assert!(!iso.feedback.valid);
    assert!(rates[2] > 0.001, "{rates:?}");
    // The next tick is the recovery's first step: the yaw moved on by its rate.
    let step = next.feedback.attitude[2] - iso.feedback.attitude[2];
    assert!((step - rates[2] * 1e-3).abs() < 1e-6, "{step}");
}

#[test]
fn the_tick_is_the_configured_one_at_its_rate_and_the_time_that_passed_otherwise() {
    let mut g = guard(DetectorKind::Innovation);
    let dt = g.svsf.dt();
    // The first tick: the configured one, whatever the clock says.
    assert_eq!(g.tick_dt(123_456).to_bits(), dt.to_bits());
    g.ticks = 5;
    g.t_us = u32::MAX - 400; // (the clock wraps within the next tick)
    let at = |g: &DefaultGuard, us: u32| g.tick_dt(g.t_us.wrapping_add(us));
    // One configured tick later: exactly the configured tick.
    assert_eq!(at(&g, 1000).to_bits(), dt.to_bits());
    // A jitter, a dropped cycle: the time that passed.
    assert_eq!(at(&g, 1250), 1250.0 * 1e-6);
    assert_eq!(at(&g, 2000), 2000.0 * 1e-6);
    // Within a quarter and four ticks: a duplicate time, a clock that jumps on or back.
    assert_eq!((at(&g, 0), at(&g, 100)), (0.25 * dt, 0.25 * dt));
    assert_eq!((at(&g, 4000), at(&g, 1_000_000)), (4.0 * dt, 4.0 * dt));
    assert_eq!(g.tick_dt(g.t_us.wrapping_sub(10)), 4.0 * dt);
    // At 400 Hz, 2,500 us is its tick. At 300 Hz the tick, 3,333.33 us, is 3,333 us rounded:
    // a frame that much later is predicted over the configured tick exactly, not over
    // 3,333 us (another f32), and one a microsecond later over the time that passed.
    for (dt, us) in [(2.5e-3f32, 2500u32), (1.0 / 300.0, 3333)] {
        let cfg = GuardConfig::improved(dt, detector(DetectorKind::Innovation));
        let mut g = DefaultGuard::new(params(), cfg).unwrap();
        g.ticks = 1;
        assert_eq!(at(&g, us).to_bits(), dt.to_bits(), "{dt}");
        assert_eq!(at(&g, us + 1), (us + 1) as f32 * 1e-6, "{dt}");
    }
    assert_ne!((3333.0f32 * 1e-6).to_bits(), (1.0f32 / 300.0).to_bits());
}

#[test]
fn a_dropped_cycle_is_predicted_over_the_time_that_passed() {
    // A slow, consistent yaw; the frame of tick 1200 never comes (the loop dropped a cycle).
    let rate = 0.2f32;
    let yawing = |k: u32, f: &mut Frame| {
        f.gyro[2] = rate;
        f.attitude[2] = rate * k as f32 * 1e-3;
        f.heading = f.attitude[2];
    };
    let mut g = DefaultGuard::new(params(), improved(DetectorKind::Innovation)).unwrap();
    let mut before = 0.0;
    for k in (1..=1201u32).filter(|&k| k != 1200) {
        let mut f = hover_frame(k);
        yawing(k, &mut f);
        if k == 1201 {
            before = g.svsf().x_post()[idx::YAW];
        }
        g.step(&f);
    }
    // The prior of tick 1201 is two ticks of yaw on from tick 1199's estimate: the
    // innovation of its fused yaw is as small as any other tick's, not one tick of yaw.
    let advanced = g.svsf().x_prior()[idx::YAW] - before;
    assert!((advanced - 2.0 * rate * 1e-3).abs() < 2e-5, "{advanced}");
    let e = g.diagnostics().innovation[idx::YAW];
    assert!(e.abs() < 2e-5, "{e}");
    assert_eq!(g.isolated(), Sensor::None);
}
