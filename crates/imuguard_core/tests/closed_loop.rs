//! The recovery in the closed loop of the simulator's Rust core: the controller's attitude and
//! rate feedback come from the recovery, the IMU is ignored from 2 s on.

mod common;
use common::{params, sensors};
use svsf_core::VehicleParams;

use imuguard_core::recovery::{DefaultRecovery, RecoveryConfig, RecoveryMode};
use quadsim::sim::{Gains, Loop, Override, Reference};
use quadsim::{Vehicle, VehicleSpec};

fn truth(p: &VehicleParams, mass_scale: f64) -> Vehicle {
    let mut spec = VehicleSpec::from(p);
    spec.mass *= mass_scale;
    Vehicle::new(&spec).unwrap()
}

/// Max position error after the switch, or None when the vehicle was lost.
fn fly(mode: RecoveryMode, seconds: f64, mass_scale: f64) -> Option<f64> {
    let p = params();
    let gains = Gains {
        att_kp: [300.0, 40.0],
        att_kd: [30.0, 8.0],
        ..Gains::default()
    };
    let mut l = Loop::new(
        truth(&p, mass_scale),
        truth(&p, 1.0),
        sensors(),
        gains,
        1e-3,
        [0.0, 0.0, -1.0],
        0.0,
        1,
    )
    .unwrap();
    let mut rec = DefaultRecovery::new(p, RecoveryConfig::default(), mode).unwrap();
    let rf = Reference {
        p: [0.0, 0.0, -1.0],
        ..Default::default()
    };
    let mut last = quadsim::sim::ControlOut::default();
    let mut last_gyro = [0.0f32; 3];
    let mut worst: f64 = 0.0;
    let switch = 2000u64;
    for k in 1..=(seconds * 1000.0) as u64 {
        let r = l.physics(&[0.0; 3]);
        let t_us = (k * 1000) as u32;
        let pos = r.position_fresh.then(|| {
            (
                (r.position_time * 1e6).round() as u32,
                [
                    r.position[0] as f32,
                    r.position[1] as f32,
                    r.position[2] as f32,
                ],
            )
        });
        let head = r.heading_fresh.then_some(r.heading as f32);
        let u = last.u.map(|v| v as f32);
        let over = if k < switch {
            if let Some(pf) = pos {
                rec.feed(pf);
            }
            last_gyro = [r.gyro[0] as f32, r.gyro[1] as f32, r.gyro[2] as f32];
            None
        } else {
            if k == switch {
                let f = last.fused;
                rec.start(t_us, [f[0] as f32, f[1] as f32, f[2] as f32], last_gyro, u);
            }
            let fb = rec.step(&u, t_us, pos, head);
            assert!(fb
                .attitude
                .iter()
                .chain(fb.rates.iter())
                .all(|v| v.is_finite()));
            Some(Override {
                attitude: fb.attitude.map(|v| v as f64),
                rates: fb.rates.map(|v| v as f64),
            })
        };
        last = l.control(&r, &rf, over.as_ref());
        let x = l.truth();
        let tilt_cos = 1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8]);
        if tilt_cos < 0.0 || x[2] >= 0.0 {
            return None;
        }
        if k > switch + 500 {
            let e = (x[0].powi(2) + x[1].powi(2) + (x[2] + 1.0).powi(2)).sqrt();
            worst = worst.max(e);
        }
    }
    Some(worst)
}

#[test]
fn observer_holds_hover_without_the_imu() {
    let worst = fly(RecoveryMode::Observer, 20.0, 1.0).expect("lost with the observer");
    // Measured 6.6 mm.
    assert!(worst < 0.015, "max position error {worst}");
}

#[test]
fn observer_tolerates_a_ten_percent_mass_error() {
    let worst = fly(RecoveryMode::Observer, 15.0, 1.1).expect("lost with a 10 % mass error");
    // Measured 12.3 cm (the thrust model is 10 % off: a transient in height).
    assert!(worst < 0.2, "max position error {worst}");
    assert!(worst > 0.03, "a 10 % mass error must show: {worst}");
}

#[test]
fn papers_plain_recovery_loses_this_vehicle() {
    // Recorded, not arranged: 50 Hz delayed attitude and differenced rates fed to the
    // unchanged PD controller do not hold this vehicle (the paper notes gain tuning may be
    // needed when the recovered feedback is slow).
    assert_eq!(fly(RecoveryMode::Paper, 10.0, 1.0), None);
}

#[test]
fn garbage_in_stays_finite() {
    let mut rec =
        DefaultRecovery::new(params(), RecoveryConfig::default(), RecoveryMode::Observer).unwrap();
    rec.start(0, [f32::NAN, 0.0, 0.0], [0.0; 3], [0.6; 8]);
    let specials = [f32::NAN, f32::INFINITY, -1e30, 1e30, 0.0];
    for k in 0..3000u32 {
        let v = specials[(k % 5) as usize];
        let pos = (k % 20 == 0).then_some((k.wrapping_mul(997), [v, 1.0, -v]));
        let fb = rec.step(
            &[v, 0.6, 0.6, 0.6, 0.0, 0.0, 0.0, 0.0],
            k * 1000,
            pos,
            Some(v),
        );
        assert!(
            fb.attitude
                .iter()
                .chain(fb.rates.iter())
                .all(|x| x.is_finite()),
            "tick {k}"
        );
    }
}
