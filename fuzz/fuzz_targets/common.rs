//! Shared by the targets: frames from bytes, and the checks every output must pass.
#![allow(dead_code)]

use imuguard_core::guard::fresh;
use imuguard_core::{Frame, Output};

/// Bytes per frame: t (4), gyro, accel, attitude (3 x 3 x 4), heading (4), position (12),
/// position time (4), fresh (1), u_prev (32: 8 motors), velocity (12).
pub const FRAME_BYTES: usize = 4 + 36 + 4 + 12 + 4 + 1 + 32 + 12;

fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

/// A frame from `FRAME_BYTES` bytes: every f32 is raw bits (NaN, infinities, subnormals,
/// huge values), times arbitrary (repeated, backwards, wrapping), any fresh bits.
pub fn frame(b: &[u8]) -> Frame {
    let v = |k: usize| f32_at(b, 4 + 4 * k);
    Frame {
        t_us: u32_at(b, 0),
        gyro: [v(0), v(1), v(2)],
        accel: [v(3), v(4), v(5)],
        attitude: [v(6), v(7), v(8)],
        heading: v(9),
        position: [v(10), v(11), v(12)],
        position_time_us: u32_at(b, 56),
        velocity: [f32_at(b, 93), f32_at(b, 97), f32_at(b, 101)],
        fresh: b[60],
        u_prev: core::array::from_fn(|m| f32_at(b, 61 + 4 * m)),
    }
}

/// A plausible frame perturbed by `b`: mostly a hovering vehicle at 1 kHz, so that the fuzzer
/// also drives the estimator, the detector and the recovery deep into their states.
pub fn near_hover(k: u32, b: &[u8]) -> Frame {
    let at = |i: usize| b[i % b.len()];
    let s = |i: usize| (at(i) as f32 - 128.0) / 128.0;
    let wild = at(0) & 0x0f == 0;
    let mut f = Frame {
        t_us: k.wrapping_mul(1000),
        gyro: [0.01 * s(1), 0.01 * s(2), 0.01 * s(3)],
        accel: [0.1 * s(4), 0.1 * s(5), -9.81 + 0.1 * s(6)],
        attitude: [0.01 * s(7), 0.01 * s(8), 0.01 * s(9)],
        heading: 0.01 * s(9),
        position: [0.001 * s(10), 0.001 * s(11), -1.0 + 0.001 * s(12)],
        position_time_us: k.wrapping_mul(1000).wrapping_sub(25_000),
        velocity: [0.0; 3],
        fresh: 0b0_0111 | if k % 10 == 0 { 8 } else { 0 } | if k % 20 == 0 { 16 } else { 0 },
        u_prev: [0.6; 8],
    };
    if wild {
        // An attack-like excursion of size up to 2^(b[1] / 8) on one channel.
        let m = (2.0f32).powi((at(1) / 8) as i32) * s(2);
        match at(3) % 6 {
            0 => f.gyro[(at(4) % 3) as usize] += m,
            1 => f.accel[(at(4) % 3) as usize] += m,
            2 => f.position[(at(4) % 3) as usize] += m,
            3 => f.heading += m,
            4 => f.attitude[(at(4) % 3) as usize] += m,
            _ => f.u_prev[(at(4) % 8) as usize] = m,
        }
    }
    f
}

/// Everything the controller reads must be finite, whatever came in.
pub fn check(out: &Output, status: i32) {
    assert!(
        status == imuguard::IMUGUARD_OK || status == imuguard::IMUGUARD_INPUT_FAULT,
        "status {status}"
    );
    for x in out
        .feedback
        .attitude
        .iter()
        .chain(out.feedback.rates.iter())
    {
        assert!(x.is_finite(), "non-finite feedback {:?}", out.feedback);
    }
    for x in out.ratio.iter().chain(out.chatter.iter()) {
        assert!(
            x.is_finite(),
            "non-finite diagnostics {:?} {:?}",
            out.ratio,
            out.chatter
        );
    }
    // Faults are channel bits (the frame's fresh bits, the velocity's included) and the
    // motor commands' bit.
    let channels = fresh::GYRO
        | fresh::ACCEL
        | fresh::ATTITUDE
        | fresh::HEADING
        | fresh::POSITION
        | fresh::VELOCITY
        | imuguard_core::guard::FAULT_MOTORS;
    assert!(out.faults & !channels == 0);
}
