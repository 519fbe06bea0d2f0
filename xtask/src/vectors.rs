//! `cargo run -p xtask -- vectors [PATH]`: a recorded sensor sequence and the host build's
//! outputs, for the emulated Cortex-M4F run (firmware/) to replay and compare.
//!
//! The `paper` vehicle hovers at 1 m in the simulator's Rust core (quadsim: truth, sensors,
//! fusion, cascade PD) with the guard in the loop through the C ABI (the same code the
//! firmware runs), for 1.5 s nominal, then the README's gyro-resonance acceptance attack
//! (3 rad/s at 25 Hz on the gyro, 5 m/s^2 on the accelerometer): the IMU is isolated and the
//! recovery flies the vehicle to the end (4 s in all).
//!
//! `vectors [PATH] --vehicle hexa` flies the `hexa` preset instead (the F550-class hexa X of
//! `python/imuguard/vehicles/presets/hexa.toml`, its calibrated detector and its
//! ICM-20602-class sensors; a Python test checks the constants against the file).
//!
//! File layout (little endian): `b"IMGV"`, u32 version 2, u32 ticks, u32 frame bytes, u32
//! output words, u32 params bytes, u32 config bytes; the raw `ImuguardParams` and
//! `ImuguardConfig` the firmware initialises with; then per tick the raw `ImuguardFrame`
//! (repr(C), the same layout on the host and on thumbv7em: no pointer or usize field) and the
//! host output as f32 words `[roll, pitch, yaw, p, q, r, isolated, source, state]`.

use imuguard::*;
use imuguard_core::guard::fresh;
use quadsim::sim::{Gains, Loop, Override, Reference, SensorSpec};
use quadsim::{Vehicle, VehicleSpec};

pub const TICKS: u32 = 4000;
pub const ATTACK_TICK: u32 = 1500;
pub const OUTPUT_WORDS: u32 = 9;

/// The `hexa` preset (python/imuguard/vehicles/presets/hexa.toml): `[vehicle]`.
pub const HEXA_PARAMS: ImuguardParams = ImuguardParams {
    mass: 2.0,
    jx: 0.0263,
    jy: 0.027,
    jz: 0.0493,
    arm_length: 0.275,
    thrust_coeff: 7.0664,
    drag_torque_coeff: 0.42398,
    motor_time_constant: 0.03,
    linear_drag: 0.786,
    rotational_drag: 0.0723,
    gravity: 9.80665,
    layout: IMUGUARD_LAYOUT_HEXA_X,
    motor_count: 6,
    rotors: [IMUGUARD_NO_ROTOR; IMUGUARD_MAX_ROTORS],
};

/// The `hexa` preset's `[detector]` table.
pub const HEXA_NOMINAL: [f32; 5] = [
    1.52709e-06,
    1.73633e-08,
    0.000199609,
    9.72578e-06,
    0.00332009,
];
/// The `hexa` preset's thresholds.
pub const HEXA_THRESHOLD: [f32; 5] = [14.2692, 23.8972, 27.5537, 3.27422, 15.9091];
/// Its long-window heading test: nominal (rad^2) and threshold (ratio).
pub const HEXA_HEADING_DRIFT: [f32; 2] = [8.32e-06, 58.9059];
/// The `hexa` preset's chattering band.
pub const HEXA_CHATTER_BAND: [f32; 3] = [0.00072313, 0.000771195, 0.00118424];

/// The `hexa` preset's sensors (`[sensors]`: ICM-20602 class, as the f450's).
fn hexa_sensors() -> SensorSpec {
    let mut s = SensorSpec::paper();
    s.gyro.noise_density = 6.9813e-5;
    s.gyro.bias_sigma = 0.0087266;
    s.gyro.bias_random_walk = 3.8785e-5;
    s.accel.noise_density = 9.8067e-4;
    s.accel.bias_sigma = 0.0196;
    s.accel.bias_random_walk = 6.0e-3;
    s
}

/// The vehicle a sequence flies: its parameters, its guard settings and its sensors.
fn vehicle(name: &str) -> Result<(ImuguardParams, ImuguardConfig, SensorSpec), String> {
    let mut cfg = unsafe { core::mem::zeroed::<ImuguardConfig>() };
    // SAFETY: a valid pointer to a live value.
    unsafe { imuguard_config_default(&mut cfg) };
    match name {
        "paper" => Ok((IMUGUARD_PAPER_PARAMS, cfg, SensorSpec::paper())),
        "hexa" => {
            cfg.nominal = HEXA_NOMINAL;
            cfg.threshold = HEXA_THRESHOLD;
            cfg.chatter_band = HEXA_CHATTER_BAND;
            cfg.heading_drift_nominal = HEXA_HEADING_DRIFT[0];
            cfg.heading_drift_threshold = HEXA_HEADING_DRIFT[1];
            Ok((HEXA_PARAMS, cfg, hexa_sensors()))
        }
        _ => Err(format!("unknown vehicle {name:?} (paper, hexa)")),
    }
}

pub fn generate(vehicle_name: &str) -> Result<(Vec<u8>, String), String> {
    let (c_params, cfg, sensors) = vehicle(vehicle_name)?;
    let params = c_params.to_vehicle_params().ok_or("the vehicle's layout")?;
    let spec = VehicleSpec::from(&params);
    let v = |s: &VehicleSpec| Vehicle::new(s).map_err(|e| format!("{e:?}"));
    let mut l = Loop::new(
        v(&spec)?,
        v(&spec)?,
        sensors,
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
    // SAFETY: valid pointers to live values.
    let st = unsafe { imuguard_init(&mut *storage, &c_params, &cfg) };
    if st != IMUGUARD_OK {
        return Err(format!("imuguard_init: {st}"));
    }
    let rf = Reference {
        p: [0.0, 0.0, -1.0],
        ..Default::default()
    };
    let frame_bytes = core::mem::size_of::<ImuguardFrame>() as u32;
    let mut out_file = Vec::new();
    let (pb, cb) = (
        core::mem::size_of::<ImuguardParams>(),
        core::mem::size_of::<ImuguardConfig>(),
    );
    for w in [
        u32::from_le_bytes(*b"IMGV"),
        2,
        TICKS,
        frame_bytes,
        OUTPUT_WORDS,
        pb as u32,
        cb as u32,
    ] {
        out_file.extend_from_slice(&w.to_le_bytes());
    }
    // SAFETY: both are repr(C) plain data (f32, u8, u16, u32), read as their bytes.
    unsafe {
        out_file.extend_from_slice(core::slice::from_raw_parts(
            &c_params as *const ImuguardParams as *const u8,
            pb,
        ));
        out_file.extend_from_slice(core::slice::from_raw_parts(
            &cfg as *const ImuguardConfig as *const u8,
            cb,
        ));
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
        if r.velocity_fresh {
            fr |= fresh::VELOCITY;
        }
        let frame = ImuguardFrame {
            t_us: k * 1000,
            gyro: f3(r.gyro),
            accel: f3(r.accel),
            attitude: f3(last.fused),
            heading: r.heading as f32,
            position: f3(r.position),
            position_time_us: (r.position_time * 1e6).round() as u32,
            velocity: f3(r.velocity),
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
