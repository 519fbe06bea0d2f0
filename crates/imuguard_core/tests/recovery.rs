//! The recovery's own decisions and bookkeeping: where it starts, which thrust it trusts
//! (drag included, the minimum specific force), and its attitude history (spacing, ring,
//! reach). The closed loop is in `closed_loop.rs`.

mod common;
use common::params;

use imuguard_core::recovery::{
    DefaultRecovery, Recovery, RecoveryConfig, RecoveryMode, HISTORY_SPACING_US,
};

fn recovery(mode: RecoveryMode) -> DefaultRecovery {
    DefaultRecovery::new(params(), RecoveryConfig::default(), mode).unwrap()
}

#[test]
fn it_starts_from_the_trusted_attitude_and_rates() {
    for mode in [RecoveryMode::Observer, RecoveryMode::Paper] {
        let mut r = recovery(mode);
        let hover = params().hover_command();
        r.start(1_000_000, [0.1, -0.2, 0.3], [0.4, -0.5, 0.6], [hover; 4]);
        let fb = r.step(&[hover; 4], 1_001_000, None, None);
        assert!(!fb.valid, "{mode:?}: no recovered attitude yet");
        // One tick later: the start values (propagated by 1 ms in the observer).
        for i in 0..3 {
            assert!(
                (fb.attitude[i] - [0.1, -0.2, 0.3][i]).abs() < 2e-3,
                "{mode:?} {fb:?}"
            );
        }
        if mode == RecoveryMode::Observer {
            for i in 0..3 {
                assert!((fb.rates[i] - [0.4, -0.5, 0.6][i]).abs() < 0.05, "{fb:?}");
            }
        } else {
            // The paper's rates come from differencing recovered values: none yet.
            assert_eq!(fb.rates, [0.0; 3]);
        }
    }
    // A non-finite start is not taken: level, at rest.
    let mut r = recovery(RecoveryMode::Observer);
    let hover = params().hover_command();
    r.start(0, [f32::NAN, 0.1, 0.1], [0.4, 0.5, 0.6], [hover; 4]);
    let fb = r.step(&[hover; 4], 1000, None, None);
    assert!(
        fb.attitude
            .iter()
            .chain(fb.rates.iter())
            .all(|v| v.abs() < 1e-3),
        "{fb:?}"
    );
}

/// Fixes (every 20 ms, 25 ms late) of a vehicle pushed by a constant horizontal and vertical
/// thrust `a` (m/s^2 NED, besides gravity) against its linear drag: velocity
/// (a m/c)(1 - exp(-c t/m)), so `a - g + (c/m) v` is constant whatever the velocity.
fn drag_path(a: [f32; 3], t_us: u32) -> [f32; 3] {
    let c = params().linear_drag / params().mass;
    let t = t_us as f32 * 1e-6;
    let s = t - (1.0 - (-c * t).exp()) / c;
    [a[0] / c * s, a[1] / c * s, -1.0 + a[2] / c * s]
}

#[test]
fn the_thrust_includes_the_drag_on_every_axis() {
    let a = [1.0, -0.6, 0.4];
    let mut r = recovery(RecoveryMode::Observer);
    for k in 0..200u32 {
        assert!(r.feed((k * 20_000, drag_path(a, k * 20_000))));
    }
    let (t_ref, thrust) = r.fit_thrust().expect("a fit");
    let g = params().gravity;
    let want = [a[0], a[1], a[2] - g];
    // By then the velocity is 2.1 m/s north (a m / c (1 - e^-c t/m)): without the drag term
    // the thrust would be 0.76 m/s^2 off in x.
    for i in 0..3 {
        // Measured within 2e-4 m/s^2 (the fit of a smooth path in f32).
        assert!(
            (thrust[i] - want[i]).abs() < 5e-3,
            "axis {i}: {thrust:?} vs {want:?}"
        );
    }
    // The fit refers to the middle of its window: the last 7 fixes, 60 ms back.
    assert_eq!(t_ref, 199 * 20_000 - 60_000);
}

#[test]
fn a_thrust_below_the_minimum_specific_force_gives_no_attitude() {
    // Minimum 3 m/s^2 (not the default 2, where 2 * 2 == 2 + 2).
    let cfg = RecoveryConfig {
        min_specific_force: 3.0,
        ..RecoveryConfig::default()
    };
    let r: DefaultRecovery = Recovery::new(params(), cfg, RecoveryMode::Observer).unwrap();
    for (thrust, some) in [
        ([0.0, 0.0, -3.0], true), // |t| = 3: exactly the minimum is not below it
        ([0.0, 0.0, -2.99], false),
        ([0.3, 0.3, -3.0], true),  // 3.030: every component counts
        ([0.5, 0.5, -2.8], false), // 2.888
        ([1.8, 1.8, -1.5], false), // 2.955
        ([2.0, 1.5, -1.7], true),  // 3.023
        ([f32::NAN, 0.0, -9.8], false),
        ([0.0, f32::INFINITY, -9.8], false),
    ] {
        assert_eq!(r.thrust_attitude(thrust, 0.3).is_some(), some, "{thrust:?}");
    }
    // Above it, the attitude of attitude_recover (here: north tilt at yaw 0 is nose down).
    let (roll, pitch) = r.thrust_attitude([2.0, 0.0, -9.8], 0.0).unwrap();
    assert!(roll.abs() < 1e-6 && (pitch + (2.0f32 / 9.8).atan()).abs() < 1e-5);
}

#[test]
fn the_history_keeps_one_entry_per_spacing_in_a_ring() {
    let mut r = recovery(RecoveryMode::Observer);
    // The first entry is kept whatever its time.
    r.record(1000, [1.0, 0.0]);
    assert_eq!(r.attitude_at(1000), Some([1.0, 0.0]));
    // Closer than the spacing: dropped; at the spacing: kept.
    r.record(1000 + HISTORY_SPACING_US - 1, [2.0, 0.0]);
    assert_eq!(
        r.attitude_at(1000 + HISTORY_SPACING_US - 1),
        Some([1.0, 0.0])
    );
    r.record(1000 + HISTORY_SPACING_US, [3.0, 0.0]);
    assert_eq!(r.attitude_at(1000 + HISTORY_SPACING_US), Some([3.0, 0.0]));
    // The newest entry not after the time asked; before the first: none.
    assert_eq!(
        r.attitude_at(1000 + HISTORY_SPACING_US - 1),
        Some([1.0, 0.0])
    );
    assert_eq!(r.attitude_at(999), None);
    // Around the ring (56 entries) twice: the newest 56 are there, the older ones are not.
    let mut r = recovery(RecoveryMode::Observer);
    let at = |k: u32| 5_000_000 + k * 2000;
    for k in 0..112u32 {
        r.record(at(k), [k as f32, -(k as f32)]);
    }
    for k in 56..112u32 {
        assert_eq!(
            r.attitude_at(at(k)),
            Some([k as f32, -(k as f32)]),
            "entry {k}"
        );
        assert_eq!(r.attitude_at(at(k) + 1999), Some([k as f32, -(k as f32)]));
    }
    assert_eq!(r.attitude_at(at(55)), None);
    assert_eq!(r.attitude_at(at(56) - 1), None);
    // Later than the newest: the newest.
    assert_eq!(r.attitude_at(at(200)), Some([111.0, -111.0]));
    r.clear_history();
    assert_eq!(r.attitude_at(at(111)), None);
}
