//! The inputs the benchmarks share (`core.rs`, criterion; `examples/guard_ticks.rs`, the
//! instruction count of `scripts/host-instructions`): the guard's frames and the estimator's
//! measurements of the same ticks. Units: SI, NED/FRD, rad (the guard's `Frame`).

use svsf_core::{mask, Measurement};

/// The guard's frame of tick `k` (1 kHz) for the example vehicle hovering at 1 m, `h` its
/// hover command: a slow wobble (`sin 7t`) of attitude, rates and height, a 400 Hz fused
/// attitude (2 of every 5 ticks without), a 100 Hz heading and 50 Hz fixes 25 ms old.
pub fn guard_frame(k: u32, h: f32) -> imuguard_core::Frame {
    use imuguard_core::guard::fresh;
    let t = k.wrapping_mul(1000);
    let s = (k as f32 * 7e-3).sin();
    let mut f = fresh::GYRO | fresh::ACCEL;
    if !k.is_multiple_of(5) && k % 5 != 2 {
        f |= fresh::ATTITUDE; // ~400 Hz pattern (2 of every 5 ticks skipped)
    }
    if k.is_multiple_of(10) {
        f |= fresh::HEADING;
    }
    if k.is_multiple_of(20) {
        f |= fresh::POSITION;
    }
    imuguard_core::Frame {
        t_us: t,
        gyro: [0.3 * s, -0.2 * s, 0.05],
        accel: [0.0, 0.0, -9.8],
        attitude: [0.05 * s, -0.04 * s, 0.3],
        heading: 0.3,
        position: [0.0, 0.0, -1.0 + 0.01 * s],
        position_time_us: t.wrapping_sub(25_000),
        velocity: [0.0; 3],
        fresh: f,
        u_prev: [h + 0.01 * s, h - 0.01 * s, h, h, 0.0, 0.0, 0.0, 0.0],
    }
}

/// The estimator's input of a guard frame, as the guard forms it (`guard/stats.rs`): the
/// position, roll and pitch from the fused attitude, the yaw from the heading, the rates
/// from the gyro.
pub fn guard_measurement(f: &imuguard_core::Frame) -> (Measurement, svsf_core::Motors) {
    use imuguard_core::guard::fresh;
    let mut m = Measurement::default();
    if f.fresh & fresh::POSITION != 0 {
        m.z[..3].copy_from_slice(&f.position);
        m.fresh |= mask::POSITION;
    }
    if f.fresh & fresh::ATTITUDE != 0 {
        m.z[6..8].copy_from_slice(&f.attitude[..2]);
        m.fresh |= mask::ROLL_PITCH;
    }
    if f.fresh & fresh::HEADING != 0 {
        m.z[8] = f.heading;
        m.fresh |= mask::YAW;
    }
    if f.fresh & fresh::GYRO != 0 {
        m.z[9..12].copy_from_slice(&f.gyro);
        m.fresh |= mask::RATES;
    }
    (m, f.u_prev)
}
