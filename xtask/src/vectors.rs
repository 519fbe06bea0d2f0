//! `cargo run -p xtask -- vectors [PATH]`: a recorded sensor sequence and the host build's
//! outputs, for the emulated Cortex-M4F run (firmware/) to replay and compare.
//!
//! The `paper` vehicle hovers at 1 m in the simulator's Rust core (quadsim: truth, sensors,
//! fusion, cascade PD) with the guard in the loop through the C ABI (the same code the
//! firmware runs), for 1.5 s nominal, then the README's gyro-resonance acceptance attack
//! (3 rad/s at 25 Hz on the gyro, 5 m/s^2 on the accelerometer): the IMU is isolated and the
//! recovery flies the vehicle to the end (4 s in all).
//!
//! File layout (little endian): `b"IMGV"`, u32 version 1, u32 ticks, u32 frame bytes, u32
//! output words; then per tick the raw `ImuguardFrame` (repr(C), the same layout on the host
//! and on thumbv7em) and the host output as f32 words `[roll, pitch, yaw, p, q, r, isolated,
//! source, state]`.

use imuguard::*;
use imuguard_core::guard::fresh;
use quadsim::sim::{Gains, Loop, Override, Reference, SensorSpec};
use quadsim::{Vehicle, VehicleSpec};

pub const TICKS: u32 = 4000;
pub const ATTACK_TICK: u32 = 1500;
pub const OUTPUT_WORDS: u32 = 9;

pub fn generate() -> Result<(Vec<u8>, String), String> {
    let params = PAPER_PARAMS
        .to_vehicle_params()
        .ok_or("the paper parameters' layout")?;
    let spec = VehicleSpec::from(&params);
    let v = |s: &VehicleSpec| Vehicle::new(s).map_err(|e| format!("{e:?}"));
    let mut l = Loop::new(
        v(&spec)?,
        v(&spec)?,
        SensorSpec::paper(),
        Gains::default(),
        1e-3,
        [0.0, 0.0, -1.0],
        0.0,
        7,
    )
    .map_err(|e| format!("{e:?}"))?;
    let mut storage = Box::new(ImuguardStorage {
        opaque: [0; IMUGUARD_STORAGE_WORDS],
    });
    let mut cfg = unsafe { core::mem::zeroed::<ImuguardConfig>() };
    // SAFETY: valid pointers to live values.
    let st = unsafe {
        imuguard_config_default(&mut cfg);
        imuguard_init(&mut *storage, &PAPER_PARAMS, &cfg)
    };
    if st != IMUGUARD_OK {
        return Err(format!("imuguard_init: {st}"));
    }
    let rf = Reference {
        p: [0.0, 0.0, -1.0],
        ..Default::default()
    };
    let frame_bytes = core::mem::size_of::<ImuguardFrame>() as u32;
    let mut out_file = Vec::new();
    for w in [
        u32::from_le_bytes(*b"IMGV"),
        1,
        TICKS,
        frame_bytes,
        OUTPUT_WORDS,
    ] {
        out_file.extend_from_slice(&w.to_le_bytes());
    }
    let mut last = quadsim::sim::ControlOut::default();
    let mut o = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    let mut isolated_at = None;
    for k in 1..=TICKS {
        let t = k as f64 * 1e-3;
        let mut r = l.physics(&[0.0; 3]);
        if k > ATTACK_TICK {
            let s = (2.0 * core::f64::consts::PI * 25.0 * t).sin();
            for i in 0..3 {
                r.gyro[i] += 3.0 * s;
                r.accel[i] += 5.0 * s;
            }
        }
        let f3 = |a: [f64; 3]| a.map(|x| x as f32);
        let mut fr = fresh::GYRO | fresh::ACCEL;
        if (t * 400.0 + 1e-9).floor() != ((t - 1e-3) * 400.0 + 1e-9).floor() {
            fr |= fresh::ATTITUDE;
        }
        if r.heading_fresh {
            fr |= fresh::HEADING;
        }
        if r.position_fresh {
            fr |= fresh::POSITION;
        }
        let frame = ImuguardFrame {
            t_us: k * 1000,
            gyro: f3(r.gyro),
            accel: f3(r.accel),
            attitude: f3(last.fused),
            heading: r.heading as f32,
            position: f3(r.position),
            position_time_us: (r.position_time * 1e6).round() as u32,
            fresh: fr,
            u_prev: last.u.map(|x| x as f32),
        };
        // SAFETY: valid pointers to live values.
        let st = unsafe { imuguard_step(&mut *storage, &frame, &mut o) };
        if st < 0 {
            return Err(format!("imuguard_step: {st} at tick {k}"));
        }
        if isolated_at.is_none() && o.isolated != Sensor::None {
            isolated_at = Some((k, o.isolated));
        }
        // SAFETY: ImuguardFrame is repr(C) plain data; its padding bytes are zeroed below.
        let mut bytes = vec![0u8; frame_bytes as usize];
        unsafe {
            core::ptr::copy_nonoverlapping(
                &frame as *const ImuguardFrame as *const u8,
                bytes.as_mut_ptr(),
                bytes.len(),
            )
        };
        // Zero the padding after `fresh` (offset of fresh + 1 .. offset of u_prev).
        let fresh_at = core::mem::offset_of!(ImuguardFrame, fresh);
        let u_at = core::mem::offset_of!(ImuguardFrame, u_prev);
        bytes[fresh_at + 1..u_at].fill(0);
        out_file.extend_from_slice(&bytes);
        let fb = &o.feedback;
        for w in [
            fb.attitude[0],
            fb.attitude[1],
            fb.attitude[2],
            fb.rates[0],
            fb.rates[1],
            fb.rates[2],
            o.isolated as u8 as f32,
            o.source as u8 as f32,
            o.state as u8 as f32,
        ] {
            out_file.extend_from_slice(&w.to_le_bytes());
        }
        let over = (o.source != FeedbackSource::Imu).then(|| Override {
            attitude: fb.attitude.map(|x| x as f64),
            rates: fb.rates.map(|x| x as f64),
        });
        last = l.control(&r, &rf, over.as_ref());
    }
    let x = l.truth();
    let err = (x[0].powi(2) + x[1].powi(2) + (x[2] + 1.0).powi(2)).sqrt();
    let summary = match isolated_at {
        Some((k, s)) => format!(
            "{TICKS} ticks; attack from tick {ATTACK_TICK}; isolated {s:?} at tick {k}; final position error {err:.3} m"
        ),
        None => format!("{TICKS} ticks; nothing isolated (unexpected); final position error {err:.3} m"),
    };
    if isolated_at.map(|(_, s)| s) != Some(Sensor::Imu) {
        return Err(summary);
    }
    Ok((out_file, summary))
}
