//! The host's instructions per guard tick, counted rather than timed: run under callgrind,
//! which counts the instructions of `monitoring_ticks` and `estimator_ticks` only
//! (`scripts/host-instructions`). The frames are the criterion benchmark's (`benches/lib.rs`,
//! `guard_frame`): the example vehicle hovering, a 400 Hz attitude, 100 Hz heading and 50 Hz
//! fixes; the guard's ticks counted come after the detector's warm-up (the guard
//! monitoring). The estimator's are the same ticks through the guard's estimator alone (the
//! paper's SVSF with the guard's grouped residual window, fed what the guard feeds it): the
//! floor under the guard's tick.
//!
//! Run: `cargo run --release -p imuguard_benches --example guard_ticks -- N` (N ticks counted,
//! default 10,000). Without callgrind it just runs.

use std::hint::black_box;

use imuguard_benches::{guard_frame, guard_measurement};
use imuguard_core::guard::GUARD_WINDOW_CAPACITY;
use imuguard_core::{DefaultGuard, DetectorConfig, Frame, GuardConfig};
use svsf_core::residual::SENSOR_GROUPS;
use svsf_core::{Measurement, Motors, Svsf, VehicleParams};

/// The frames of ticks `first..first + n`, built before counting (their `sin` is not the
/// guard's work).
fn frames(first: u32, n: u32, h: f32) -> Vec<Frame> {
    (first..first + n).map(|k| guard_frame(k, h)).collect()
}

/// The counted ticks (callgrind's `--toggle-collect` names this function).
#[inline(never)]
fn monitoring_ticks(g: &mut DefaultGuard, frames: &[Frame]) -> u32 {
    let mut acc = 0u32;
    for f in frames {
        acc = acc.wrapping_add(black_box(g.step(black_box(f))).anomaly as u32);
    }
    acc
}

/// The counted estimator ticks.
#[inline(never)]
fn estimator_ticks(
    s: &mut Svsf<{ GUARD_WINDOW_CAPACITY }, SENSOR_GROUPS>,
    m: &[(Measurement, Motors)],
) -> u32 {
    let mut acc = 0u32;
    for (z, u) in m {
        acc = acc.wrapping_add(black_box(s.step(black_box(u), black_box(z))).corrected as u32);
    }
    acc
}

fn main() {
    let n: u32 = match std::env::args().nth(1) {
        None => 10_000,
        Some(a) => match a.parse() {
            Ok(n) if n > 0 => n,
            _ => {
                eprintln!("guard_ticks: N must be a positive integer, got {a:?}");
                std::process::exit(2);
            }
        },
    };
    let p = VehicleParams::example_125g();
    let h = p.hover_command();
    let mut g = DefaultGuard::new(p, GuardConfig::improved(1e-3, DetectorConfig::default()))
        .expect("the example vehicle's guard");
    let warm = frames(1, 1_100, h);
    for f in &warm {
        g.step(f);
    }
    let counted = frames(1_101, n, h);
    let acc = monitoring_ticks(&mut g, &counted);
    assert!(
        !g.recovering(),
        "the counted ticks must be monitoring ticks"
    );
    // The guard's estimator alone, with the guard's settings, over the same ticks.
    let cfg = GuardConfig::improved(1e-3, DetectorConfig::default()).svsf;
    let mut s = Svsf::new(p, cfg).expect("the example vehicle's estimator");
    for f in &warm {
        let (z, u) = guard_measurement(f);
        s.step(&u, &z);
    }
    let m: Vec<_> = counted.iter().map(guard_measurement).collect();
    let corrected = estimator_ticks(&mut s, &m);
    println!("{n} ticks counted (anomaly sum {acc}, corrected sum {corrected})");
}
