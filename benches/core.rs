//! Criterion benchmarks of the 1 kHz hot path, each reported as a share of the 1 ms budget.
//!
//! Run: `cargo bench -p imuguard_benches` (add `-- --quick` for a fast look). After criterion
//! has run, the medians it measured are read back from `target/criterion/*/new/estimates.json`
//! and printed against the budget of a 1 kHz loop.

use std::hint::black_box;

use attitude_recover::{attitude_from_thrust, DefaultAttitudeRecovery};
use criterion::{criterion_group, Criterion};
use imuguard_benches::{guard_frame, guard_measurement};
use svsf_core::chattering::Chattering;
use svsf_core::{mask, DefaultSvsf, Measurement, SvsfConfig, VehicleParams};

fn measurements() -> Vec<(Measurement, svsf_core::Motors)> {
    let p = VehicleParams::example_125g();
    let h = p.hover_command();
    (0..1000)
        .map(|k| {
            let t = k as f32 * 1e-3;
            let s = (t * 7.0).sin();
            let mut z = [0.0f32; 12];
            z[2] = -1.0 + 0.01 * s;
            z[6] = 0.05 * s;
            z[7] = -0.04 * s;
            z[8] = 0.3;
            z[9] = 0.3 * s;
            z[10] = -0.2 * s;
            z[11] = 0.05;
            (
                Measurement {
                    z,
                    fresh: mask::table1(k as u32),
                },
                [h + 0.01 * s, h - 0.01 * s, h, h, 0.0, 0.0, 0.0, 0.0],
            )
        })
        .collect()
}

fn bench_svsf(c: &mut Criterion) {
    let data = measurements();
    let mut f = DefaultSvsf::new(VehicleParams::example_125g(), SvsfConfig::default()).unwrap();
    let mut k = 0usize;
    c.bench_function("svsf_tick", |b| {
        b.iter(|| {
            let (m, u) = &data[k % data.len()];
            k += 1;
            black_box(f.step(black_box(u), black_box(m)))
        })
    });
}

fn bench_chattering(c: &mut Criterion) {
    let p = VehicleParams::example_125g();
    let model = svsf_core::Model::new(p, 1e-3).unwrap();
    let mut ch = Chattering::new(Default::default(), 1e-3).unwrap();
    let x = svsf_core::State::from_iterator((0..12).map(|i| 0.01 * i as f32));
    let pred = model.predict(&x, &[0.6, 0.62, 0.61, 0.59, 0.0, 0.0, 0.0, 0.0]);
    let mut k = 0u32;
    c.bench_function("chattering_update", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let e = (k % 7) as f32 * 1e-4;
            ch.accumulate(
                model.groups(),
                &pred.trig,
                &pred.sums,
                [0.1, -0.2, 0.05],
                pred.accel[2],
            );
            for axis in 0..3 {
                ch.rate_measured(axis, black_box(e), black_box(-e), true);
            }
            black_box(ch.ch()[2])
        })
    });
}

fn bench_recovery(c: &mut Criterion) {
    c.bench_function("attitude_from_thrust", |b| {
        b.iter(|| {
            black_box(attitude_from_thrust(
                black_box([0.3, -0.2, -9.7]),
                black_box(0.4),
            ))
        })
    });
    let mut rec = DefaultAttitudeRecovery::new(Default::default()).unwrap();
    let mut t = 0u32;
    c.bench_function("attitude_recovery_sample", |b| {
        b.iter(|| {
            t = t.wrapping_add(20_000);
            let s = t as f32 * 1e-7;
            rec.push_position(t, [s.sin(), s.cos(), -1.0 + 0.1 * s.sin()]);
            black_box(rec.recover(black_box(0.4)))
        })
    });
}

fn bench_observer(c: &mut Criterion) {
    use imuguard_core::recovery::{DefaultRecovery as Observer, RecoveryConfig, RecoveryMode};
    let p = VehicleParams::example_125g();
    let mut obs = Observer::new(p, RecoveryConfig::default(), RecoveryMode::Observer).unwrap();
    obs.start(0, [0.0; 3], [0.0; 3], [p.hover_command(); 8]);
    let h = p.hover_command();
    let mut k = 0u32;
    // The 1 kHz tick with a 50 Hz fix and a 100 Hz compass sample, as in flight.
    c.bench_function("recovery_observer_tick", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let t = k.wrapping_mul(1000);
            let s = k as f32 * 1e-3;
            let fix = k
                .is_multiple_of(20)
                .then_some((t.wrapping_sub(25_000), [0.01 * s.sin(), 0.0, -1.0]));
            let head = k.is_multiple_of(10).then_some(0.0f32);
            black_box(obs.step(black_box(&[h, h, h, h, 0.0, 0.0, 0.0, 0.0]), t, fix, head))
        })
    });
}

fn bench_guard(c: &mut Criterion) {
    use imuguard_core::{DefaultGuard, DetectorConfig, GuardConfig};
    let p = VehicleParams::example_125g();
    let h = p.hover_command();
    let cfg = GuardConfig::improved(1e-3, DetectorConfig::default());
    // Monitoring (the nominal case: estimator + statistics + cross-check every fix).
    let mut g = DefaultGuard::new(p, cfg).unwrap();
    let mut k = 0u32;
    c.bench_function("guard_tick", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            black_box(g.step(black_box(&guard_frame(k, h))))
        })
    });
    // The guard's estimator alone (its settings and grouped window), fed what the guard
    // feeds it on the same frames: the floor under `guard_tick`.
    let mut est = svsf_core::Svsf::<
        { imuguard_core::guard::GUARD_WINDOW_CAPACITY },
        { svsf_core::residual::SENSOR_GROUPS },
    >::new(p, cfg.svsf)
    .unwrap();
    let mut k = 0u32;
    c.bench_function("guard_estimator_tick", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let (m, u) = guard_measurement(&guard_frame(k, h));
            black_box(est.step(black_box(&u), black_box(&m)))
        })
    });
    // Recovering (IMU isolated: the above plus the observer).
    let mut det = DetectorConfig::default();
    det.threshold[3] = 1e-6; // any rate innovation isolates the IMU after the warm-up
    let mut g = DefaultGuard::new(p, GuardConfig::improved(1e-3, det)).unwrap();
    for k in 1..=1100 {
        g.step(&guard_frame(k, h));
    }
    assert!(g.recovering());
    let mut k = 1100u32;
    c.bench_function("guard_tick_recovering", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            black_box(g.step(black_box(&guard_frame(k, h))))
        })
    });
}

criterion_group!(
    benches,
    bench_svsf,
    bench_chattering,
    bench_recovery,
    bench_observer,
    bench_guard
);

/// Median (ns) criterion measured for `name`, read from its estimates file.
fn median_ns(name: &str) -> Option<f64> {
    let dir = std::env::var("CARGO_TARGET_DIR")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../target").to_string());
    let text =
        std::fs::read_to_string(format!("{dir}/criterion/{name}/new/estimates.json")).ok()?;
    let at = text.find("\"median\"")?;
    let rest = &text[at..];
    let pe = rest.find("\"point_estimate\":")? + "\"point_estimate\":".len();
    let num: String = rest[pe..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '-' | '+'))
        .collect();
    num.parse().ok()
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    println!("\nshare of the 1 ms budget of a 1 kHz loop (criterion medians, this machine):");
    for (name, per_tick) in [
        ("svsf_tick", "every tick"),
        ("chattering_update", "every tick (part of svsf_tick)"),
        ("attitude_from_thrust", "per attitude"),
        ("attitude_recovery_sample", "per position sample (50 Hz)"),
        (
            "recovery_observer_tick",
            "every tick while recovering (fix 50 Hz, compass 100 Hz)",
        ),
        ("guard_tick", "the whole guard, every tick, monitoring"),
        (
            "guard_estimator_tick",
            "the guard's estimator alone, every tick (part of guard_tick)",
        ),
        (
            "guard_tick_recovering",
            "the whole guard, every tick, IMU isolated",
        ),
    ] {
        match median_ns(name) {
            Some(ns) => println!(
                "  {name:<26} {ns:>8.1} ns  {:>8.5} % of 1 ms  ({per_tick})",
                ns / 1.0e4
            ),
            None => println!("  {name:<26} (no estimate found)"),
        }
    }
}
