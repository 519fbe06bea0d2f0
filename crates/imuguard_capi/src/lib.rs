//! # imuguard C ABI
//!
//! The guard (`imuguard_core::guard`) for C firmware: one call per 1 kHz tick, caller-allocated
//! state, status codes, no heap, no panic. The header is `include/imuguard.h`, generated from
//! this file with cbindgen (`cargo run -p xtask -- header`; CI fails when it is stale).
//!
//! Conventions: SI units; world NED, body FRD; ZYX Euler angles (roll, pitch, yaw) with
//! `R = Rz(yaw) Ry(pitch) Rx(roll)` mapping body to world; `float` (f32) everywhere; times in
//! wrapping `uint32_t` microseconds; motor commands normalised to [0, 1] in PX4 order (4, 6 or
//! 8 motors, or a custom table: `ImuguardParams::layout`).
//!
//! Use:
//!
//! ```c
//! static ImuguardStorage guard;               /* IMUGUARD_STORAGE_BYTES, 8-byte aligned */
//! ImuguardParams params; ImuguardConfig config;
//! imuguard_params_paper(&params);             /* or fill in your vehicle */
//! imuguard_config_default(&config);           /* then your calibrated thresholds */
//! if (imuguard_init(&guard, &params, &config) != IMUGUARD_OK) { ... }
//! /* every tick: */
//! ImuguardFrame frame = { ... };  ImuguardOutput out;
//! int32_t status = imuguard_step(&guard, &frame, &out);  /* >= 0: out is valid */
//! ```
// The embedded build (Debian's Rust with RUSTC_BOOTSTRAP=1 for -Zbuild-std) optimises the
// set-up code for size and the 1 kHz path for speed (docs/embedded.md); the host build is
// plain stable Rust.
#![cfg_attr(
    all(target_os = "none", imuguard_size_setup),
    feature(optimize_attribute)
)]
#![cfg_attr(target_os = "none", no_std)]
#![warn(missing_docs)]

use core::mem::{align_of, size_of, MaybeUninit};
use core::ptr::addr_of_mut;

use imuguard_core::{DefaultGuard, DetectorConfig};
use motors::MotorInput;

mod codes;
mod convert;
mod motors;
mod quat;
mod query;
mod settings;
pub use codes::*;
pub use convert::to_core;
pub use quat::{imuguard_euler_of_quaternion, imuguard_quaternion_of_euler};
pub use query::{imuguard_diagnostics, imuguard_events};
pub use settings::{imuguard_check, imuguard_update_detector};

pub use imuguard_core::guard::{
    DetectionState, Diagnostics as ImuguardDiagnostics, FeedbackSource, Frame as ImuguardFrame,
    Output as ImuguardOutput, Rule, Sensor,
};
use imuguard_core::guard::{Frame, Output};
pub use imuguard_core::recovery::Feedback;
pub use svsf_core::{Rotor, StepReport};

/// Words of [`ImuguardStorage`] (8 bytes each).
pub const IMUGUARD_STORAGE_WORDS: usize = IMUGUARD_STORAGE_BYTES / 8;

/// Caller-allocated storage for one guard: `IMUGUARD_STORAGE_BYTES` bytes, 8-byte aligned
/// (declare it `static ImuguardStorage guard;` or on the stack). Opaque: initialise it with
/// `imuguard_init`, then only pass its address.
#[repr(C)]
pub struct ImuguardStorage {
    /// Opaque.
    pub opaque: [u64; IMUGUARD_STORAGE_WORDS],
}

/// Vehicle parameters (SI). Thrust of a motor is `thrust_coeff * u^2` (N), its reaction torque
/// `drag_torque_coeff * u^2` (N m), `u` the normalised command (a custom rotor's: times its
/// `thrust_scale` and `torque_scale`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuguardParams {
    /// Mass, kg.
    pub mass: f32,
    /// Principal inertia about body x (forward), kg m^2.
    pub jx: f32,
    /// Principal inertia about body y (right), kg m^2.
    pub jy: f32,
    /// Principal inertia about body z (down), kg m^2.
    pub jz: f32,
    /// Centre-to-motor distance, m.
    pub arm_length: f32,
    /// Thrust at full command, N (`C_L`).
    pub thrust_coeff: f32,
    /// Reaction torque at full command, N m (`C_D`).
    pub drag_torque_coeff: f32,
    /// First-order motor time constant, s.
    pub motor_time_constant: f32,
    /// Linear drag, N s/m.
    pub linear_drag: f32,
    /// Rotational drag, N m s/rad.
    pub rotational_drag: f32,
    /// Gravity, m/s^2 (9.80665).
    pub gravity: f32,
    /// `IMUGUARD_LAYOUT_*`.
    pub layout: u8,
    /// Number of motors: the layout's (4, 6 or 8; checked), or the custom table's.
    pub motor_count: u8,
    /// `IMUGUARD_LAYOUT_CUSTOM` only (zeros otherwise): each rotor's position (m, body FRD),
    /// spin (+1 CCW seen from above, -1 CW) and coefficients relative to `thrust_coeff` and
    /// `drag_torque_coeff`, in motor order.
    pub rotors: [Rotor; IMUGUARD_MAX_ROTORS],
}

/// No rotor (the unused entries of `ImuguardParams::rotors`; in C, zero them). Rust only: not
/// in the header (a compound literal is not C++11).
pub const IMUGUARD_NO_ROTOR: Rotor = Rotor {
    x: 0.0,
    y: 0.0,
    spin: 0.0,
    thrust_scale: 0.0,
    torque_scale: 0.0,
};

/// Guard settings. Thresholds must come from a calibration on nominal flight of the vehicle
/// (`imuguard calibrate VEHICLE` prints them; docs/fdi.md).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuguardConfig {
    /// Tick, s (0.001 for 1 kHz).
    pub dt: f32,
    /// `IMUGUARD_DETECTOR_*`.
    pub detector: u8,
    /// `IMUGUARD_RECOVERY_*`.
    pub recovery_mode: u8,
    /// 1: isolate sensors; 0: monitor only.
    pub fdi: u8,
    /// 1: on IMU isolation, feed back the recovered attitude; 0: hold (report only).
    pub recover: u8,
    /// 1: run the chattering estimator (eq. 6; `out.chatter`); 0: skip it (about a fifth of
    /// a tick). Always on with `IMUGUARD_DETECTOR_PAPER`, which reads it.
    pub chattering: u8,
    /// Nominal mean squared innovation per group: position m^2, roll/pitch rad^2, heading
    /// rad^2, rates (rad/s)^2, cross-check rad^2.
    pub nominal: [f32; IMUGUARD_GROUPS],
    /// Threshold per group, as a ratio to nominal.
    pub threshold: [f32; IMUGUARD_GROUPS],
    /// Chattering band of CH_p, CH_q, CH_r, rad/s per tick.
    pub chatter_band: [f32; 3],
    /// Ticks over threshold that raise an anomaly.
    pub persist: u16,
    /// Ticks below half the threshold that clear it.
    pub release: u16,
    /// Decision ticks (see docs/fdi.md).
    pub confirm: u16,
    /// Ticks a rates-only anomaly (and a heading anomaly) must last before it isolates the
    /// IMU (the compass) under the innovation rule; 0: at once (see docs/fdi.md). It fills
    /// what was padding: the struct's size and the other fields' offsets are unchanged.
    pub imu_confirm: u16,
    /// Ticks of evidence the actuator test gathers before it calls a rates anomaly a failing
    /// motor (`out.isolated` `Actuator`, `out.isolated_motor`) rather than the IMU, under
    /// `IMUGUARD_DETECTOR_INNOVATION`; 0: no actuator test (see docs/fdi.md).
    pub actuator_window: u16,
    /// Ticks before testing starts.
    pub warmup: u32,
    /// Nominal value of the long-window heading test (the compass against the gyro-integrated
    /// heading), rad^2; `out.heading_drift` is its statistic over this.
    pub heading_drift_nominal: f32,
    /// Its threshold, as a ratio to nominal; 1e30: off (see docs/fdi.md, "Slow attacks").
    pub heading_drift_threshold: f32,
    /// Ticks a cross-check anomaly must stay over its threshold, with no position, heading or
    /// rates anomaly, before it isolates the IMU under `IMUGUARD_DETECTOR_INNOVATION`; 0: off
    /// (and with it the lead and impulse rules).
    pub cross_persist: u16,
    /// A cross-check anomaly that rose before the roll/pitch one and cleared within this many
    /// ticks isolates the position sensor; 0: off. It fills what was padding.
    pub cross_impulse: u16,
    /// The INS step test's steady-state Kalman gain per position fix, for its states
    /// position, velocity, acceleration error and that error's rate (1, 1/s, 1/s^2, 1/s^3;
    /// finite), from the sensor specification (`imuguard.guard.ins_filter`; docs/fdi.md,
    /// "Slow attacks"). Appended with the three below: the struct grew by 32 bytes.
    pub ins_gain: [f32; 4],
    /// Its innovation variance, m^2 (> 0).
    pub ins_innovation_var: f32,
    /// The position fixes' interval the gain is for, s (in (0, 1]).
    pub ins_fix_dt: f32,
    /// The thresholds of its two GLRs (> 0; 1e30: off, the default): a velocity step in the
    /// position, an acceleration step in the INS; `out.ins` are the GLRs over these. Under
    /// `IMUGUARD_DETECTOR_INNOVATION`, after its hold the larger names the position sensor or
    /// the IMU.
    pub ins_threshold: [f32; 2],
    /// What `ImuguardFrame::u_prev` holds: `IMUGUARD_MOTOR_*` (the default
    /// `IMUGUARD_MOTOR_COMMAND`: the model's command).
    pub motor_input: u8,
    /// The thrust curve's expo `e` in `[0, 1]`: PX4's `THR_MDL_FAC`, ArduPilot's
    /// `MOT_THST_EXPO` (thrust `e c^2 + (1 - e) c`; the default 1: the model's square law).
    pub motor_expo: f32,
    /// `IMUGUARD_MOTOR_PWM`: the pulse widths of zero and full output, us (finite, min < max;
    /// default 1000, 2000).
    pub motor_pwm_us: [f32; 2],
    /// `IMUGUARD_MOTOR_ARDUPILOT` and `_PWM`: the output fractions of zero and full thrust,
    /// ArduPilot's `MOT_SPIN_MIN` and `MOT_SPIN_MAX` (`0 <= min < max <= 1`; default 0, 1).
    pub motor_spin: [f32; 2],
    /// The recovery's observer gains per recovered attitude: angle (1), rate (1/s), torque
    /// bias (1/s^2); each >= 0 (default 0.1, 1, 2: for 50 Hz fixes 25 ms late).
    pub recovery_gains: [f32; 3],
    /// Its gains per compass sample: yaw (1), yaw rate (1/s); each >= 0 (default 0.2, 1).
    pub recovery_yaw_gains: [f32; 2],
    /// The longest span of the position fit's window, s (in (0, 2]; default 0.5).
    pub recovery_max_span_s: f32,
    /// The least specific force the recovered attitude is trusted at, m/s^2 (>= 0; default 2).
    pub recovery_min_specific_force: f32,
    /// The least spacing of the attitude history's 56 entries, us (> 0; default 1,900): they
    /// must span the fit's lag, (window - 1) / 2 fixes, plus the position's delay, with a
    /// quarter to spare (docs/integration.md, "The envelope"). At 25 Hz with 25 ms of delay:
    /// 1.25 x 145 ms / 56 = 3,237 us.
    pub recovery_history_spacing_us: u32,
    /// Position fixes in the fit (3 to 16; default 7).
    pub recovery_fit_window: u16,
    /// The estimator's (SVSF) convergence rate per state `[x, y, z, vx, vy, vz, roll, pitch,
    /// yaw, p, q, r]`, each in `[0, 1)` (default 0.1 each, the paper's). The thresholds are
    /// calibrated with these: change them, calibrate again.
    pub svsf_gamma: [f32; IMUGUARD_STATES],
    /// Its smoothing boundary layer per state, in the state's unit (`>= 0`; 0: the paper's
    /// sign form, the default for every state).
    pub svsf_boundary: [f32; IMUGUARD_STATES],
    /// Its residual window, s (default 0.02, the paper's 20 ticks at 1 kHz): rounded to ticks
    /// of `dt`, 1 to 20 (`IMUGUARD_WINDOW_CAPACITY`).
    pub svsf_window_s: f32,
    /// The chattering estimator's forgetting factor, in `(0, 1]` (default 0.998: a memory of
    /// about `dt / (1 - 0.998)`, 0.5 s at 1 kHz).
    pub chatter_forgetting: f32,
}

const MAGIC: u32 = 0x1A9_0A4D;
/// The 8 bytes after the guard's state (the last of `imuguard_state_bytes`).
const CANARY: u64 = 0xC4A7_17E5_0DD5_EED5;

#[repr(C)]
pub(crate) struct Handle {
    magic: u32,
    guard: DefaultGuard,
    /// The motor convention (`ImuguardConfig::motor_input`).
    motors: MotorInput,
    canary: u64,
}

// The storage must hold the state, suitably aligned (checked at compile time).
const _: () = assert!(size_of::<Handle>() <= IMUGUARD_STORAGE_BYTES);
const _: () = assert!(align_of::<Handle>() <= align_of::<ImuguardStorage>());

/// `IMUGUARD_ABI_VERSION` of the library linked (compare with the header's).
#[no_mangle]
pub extern "C" fn imuguard_abi_version() -> u32 {
    IMUGUARD_ABI_VERSION
}

/// The library's version, a NUL-terminated string such as "0.1.0" (the crate's).
#[no_mangle]
pub extern "C" fn imuguard_version() -> *const core::ffi::c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// Size in bytes of the state `imuguard_init` writes (at most `IMUGUARD_STORAGE_BYTES`).
#[no_mangle]
pub extern "C" fn imuguard_state_bytes() -> usize {
    size_of::<Handle>()
}

/// The `paper` vehicle preset (python/imuguard/vehicles/presets/paper.toml: the paper's 125 g,
/// 100 mm quadrotor, quad X; inertia and propulsion are estimates, see the preset), the vehicle
/// the default thresholds were calibrated for. A test checks the two agree.
pub const IMUGUARD_PAPER_PARAMS: ImuguardParams = ImuguardParams {
    mass: 0.125,
    jx: 6.0e-5,
    jy: 6.5e-5,
    jz: 1.02e-4,
    arm_length: 0.050,
    thrust_coeff: 0.80,
    drag_torque_coeff: 0.0064,
    motor_time_constant: 0.020,
    linear_drag: 0.046,
    rotational_drag: 1.0e-4,
    gravity: 9.80665,
    layout: IMUGUARD_LAYOUT_QUAD_X,
    motor_count: 4,
    rotors: [IMUGUARD_NO_ROTOR; IMUGUARD_MAX_ROTORS],
};

/// Fill `out` with the `paper` vehicle preset (125 g, 100 mm, quad X), the vehicle the
/// default thresholds of `imuguard_config_default` are calibrated for. Returns `IMUGUARD_OK`
/// or `IMUGUARD_ERR_NULL`.
///
/// # Safety
/// `out` must be NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn imuguard_params_paper(out: *mut ImuguardParams) -> i32 {
    let Some(o) = out.as_mut() else {
        return IMUGUARD_ERR_NULL;
    };
    *o = IMUGUARD_PAPER_PARAMS;
    IMUGUARD_OK
}

/// Fill `out` with the default settings at 1 kHz: the innovation detector, the observer
/// recovery, FDI and recovery on, the chattering estimator off (not read by this detector),
/// and the thresholds calibrated for the `paper` vehicle preset
/// (`imuguard_params_paper`). Another vehicle needs its own calibration.
/// Returns `IMUGUARD_OK` or `IMUGUARD_ERR_NULL`.
///
/// # Safety
/// `out` must be NULL or valid for writes.
#[no_mangle]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
pub unsafe extern "C" fn imuguard_config_default(out: *mut ImuguardConfig) -> i32 {
    let Some(o) = out.as_mut() else {
        return IMUGUARD_ERR_NULL;
    };
    let d = DetectorConfig::default();
    let r = imuguard_core::RecoveryConfig::default();
    let sv = svsf_core::SvsfConfig::paper(1.0e-3);
    *o = ImuguardConfig {
        dt: 1.0e-3,
        detector: IMUGUARD_DETECTOR_INNOVATION,
        recovery_mode: IMUGUARD_RECOVERY_OBSERVER,
        fdi: 1,
        recover: 1,
        chattering: 0,
        nominal: PAPER_NOMINAL,
        threshold: PAPER_THRESHOLD,
        chatter_band: PAPER_CHATTER_BAND,
        persist: d.persist,
        release: d.release,
        confirm: d.confirm,
        imu_confirm: d.imu_confirm,
        actuator_window: d.actuator_window,
        warmup: d.warmup,
        heading_drift_nominal: PAPER_HEADING_DRIFT[0],
        heading_drift_threshold: PAPER_HEADING_DRIFT[1],
        cross_persist: PAPER_CROSS_PERSIST,
        cross_impulse: PAPER_CROSS_IMPULSE,
        // The INS step test: off (not calibrated for the preset).
        ins_gain: d.ins_gain,
        ins_innovation_var: d.ins_innovation_var,
        ins_fix_dt: d.ins_fix_dt,
        ins_threshold: d.ins_threshold,
        motor_input: IMUGUARD_MOTOR_COMMAND,
        motor_expo: 1.0,
        motor_pwm_us: [1000.0, 2000.0],
        motor_spin: [0.0, 1.0],
        recovery_gains: r.gains,
        recovery_yaw_gains: r.yaw_gains,
        recovery_max_span_s: r.fit.max_span_s,
        recovery_min_specific_force: r.min_specific_force,
        recovery_history_spacing_us: r.history_spacing_us,
        recovery_fit_window: r.fit.window as u16,
        svsf_gamma: sv.gamma,
        svsf_boundary: sv.boundary,
        svsf_window_s: 0.02,
        chatter_forgetting: sv.chattering.forgetting,
    };
    IMUGUARD_OK
}

/// The `paper` preset's calibrated detector (its `[detector]` table; a test checks they agree).
const PAPER_NOMINAL: [f32; IMUGUARD_GROUPS] = [
    1.52686e-06,
    1.85322e-08,
    0.000199609,
    1.52065e-05,
    0.00324451,
];
const PAPER_THRESHOLD: [f32; IMUGUARD_GROUPS] = [14.2584, 21.2437, 27.5525, 3.28315, 15.3045];
const PAPER_CHATTER_BAND: [f32; 3] = [0.000855664, 0.000871524, 0.00257458];
/// Its long-window heading test: nominal (rad^2) and threshold (ratio).
const PAPER_HEADING_DRIFT: [f32; 2] = [1.9904e-05, 43.2309];
/// Its cross-check persistence, ticks.
const PAPER_CROSS_PERSIST: u16 = 700;
/// Its cross-check impulse, ticks.
const PAPER_CROSS_IMPULSE: u16 = 480;

/// Initialise the guard in `storage` for the vehicle `params` with `config`. Returns
/// `IMUGUARD_OK`, `IMUGUARD_ERR_NULL`, `IMUGUARD_ERR_ALIGNMENT`, `IMUGUARD_ERR_ALIASING`
/// (`storage` overlaps `params` or `config`), or `IMUGUARD_ERR_CONFIG` (a non-finite or
/// non-physical parameter, an unknown code, or a setting out of range). Everything is checked before
/// anything is written: on an error `storage` is left as it was (a guard running in it keeps
/// running). The guard is built in place: the call's stack is at most
/// `IMUGUARD_STACK_BYTES_INIT` (docs/embedded.md).
///
/// # Safety
/// Each pointer must be NULL or valid; `storage` must not be in use by another call.
#[no_mangle]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
pub unsafe extern "C" fn imuguard_init(
    storage: *mut ImuguardStorage,
    params: *const ImuguardParams,
    config: *const ImuguardConfig,
) -> i32 {
    if storage.is_null() || params.is_null() || config.is_null() {
        return IMUGUARD_ERR_NULL;
    }
    if !(aligned(storage) && aligned(params) && aligned(config)) {
        return IMUGUARD_ERR_ALIGNMENT;
    }
    if overlap(storage, params) || overlap(storage, config) {
        return IMUGUARD_ERR_ALIASING;
    }
    let (Some(s), Some(p), Some(c)) = (storage.as_mut(), params.as_ref(), config.as_ref()) else {
        return IMUGUARD_ERR_NULL;
    };
    // (Both written in place, and the guard below: the call's stack is a few hundred bytes.)
    let (mut params, mut cfg) = (MaybeUninit::uninit(), MaybeUninit::uninit());
    if !(p.write_vehicle_params(&mut params) && convert::write_guard_config(c, &mut cfg)) {
        return IMUGUARD_ERR_CONFIG;
    }
    let (params, cfg) = (params.assume_init_ref(), cfg.assume_init_ref());
    // (Checked here, built again into the storage below: not kept on this stack.)
    if MotorInput::of(c).is_none() {
        return IMUGUARD_ERR_CONFIG;
    }
    if DefaultGuard::validate(params, cfg).is_err() {
        return IMUGUARD_ERR_CONFIG;
    }
    let h = s as *mut ImuguardStorage as *mut Handle;
    // Invalidate first: the storage holds no valid guard until the last write.
    addr_of_mut!((*h).magic).write(0);
    let slot = &mut *addr_of_mut!((*h).guard).cast::<MaybeUninit<DefaultGuard>>();
    match DefaultGuard::init_at(slot, params, cfg) {
        Ok(_) => {
            addr_of_mut!((*h).motors).write(MotorInput::of(c).unwrap_or(MotorInput::COMMAND));
            addr_of_mut!((*h).canary).write(CANARY);
            addr_of_mut!((*h).magic).write(MAGIC);
            IMUGUARD_OK
        }
        // (Not reached: validated above.)
        Err(_) => IMUGUARD_ERR_CONFIG,
    }
}

/// `p` is aligned for `T`.
pub(crate) fn aligned<T>(p: *const T) -> bool {
    (p as usize).is_multiple_of(align_of::<T>())
}

/// The bytes of `*a` and `*b` overlap.
pub(crate) fn overlap<A, B>(a: *const A, b: *const B) -> bool {
    let (a, b) = (a as usize, b as usize);
    a < b.wrapping_add(size_of::<B>()) && b < a.wrapping_add(size_of::<A>())
}

/// The checks of `imuguard_step`'s arguments (out of line: inlined, they changed the register
/// allocation of the whole tick, +40 instructions per tick on the M4).
#[inline(never)]
unsafe fn step_args<'a>(
    storage: *mut ImuguardStorage,
    frame: *const Frame,
    out: *mut Output,
) -> Result<&'a mut Handle, i32> {
    if frame.is_null() || out.is_null() {
        return Err(IMUGUARD_ERR_NULL);
    }
    if !(aligned(frame) && aligned(out)) {
        return Err(IMUGUARD_ERR_ALIGNMENT);
    }
    if overlap(frame, out) || overlap(storage, frame) || overlap(storage, out) {
        return Err(IMUGUARD_ERR_ALIASING);
    }
    handle(storage)
}

/// The step on a copy of the frame with the autopilot's motor commands as the model's (out of
/// line: the copy's 108 bytes are on the stack only for a convention that needs them).
#[inline(never)]
fn step_converted(h: &mut Handle, f: &Frame, o: &mut Output) {
    let mut g = *f;
    for u in g.u_prev.iter_mut() {
        *u = h.motors.command_of(*u);
    }
    h.guard.step_into(&g, o);
}

pub(crate) unsafe fn handle<'a>(storage: *mut ImuguardStorage) -> Result<&'a mut Handle, i32> {
    if storage.is_null() {
        return Err(IMUGUARD_ERR_NULL);
    }
    if !aligned(storage) {
        return Err(IMUGUARD_ERR_ALIGNMENT);
    }
    let h = storage as *mut Handle;
    // The magic word is the first field of a repr(C) struct, the canary the last: readable
    // even when the rest is garbage.
    if addr_of_mut!((*h).magic).read() != MAGIC || addr_of_mut!((*h).canary).read() != CANARY {
        return Err(IMUGUARD_ERR_NOT_INITIALISED);
    }
    Ok(&mut *h)
}

/// One tick: estimator, detector and recovery on `frame`; writes the controller's feedback and
/// the diagnostics into `out`. Returns `IMUGUARD_OK`, `IMUGUARD_INPUT_FAULT` (`out` valid; see
/// `out.faults`), or an error with `out` untouched: `IMUGUARD_ERR_NULL`,
/// `IMUGUARD_ERR_ALIGNMENT`, `IMUGUARD_ERR_ALIASING` (any two of `storage`, `frame` and `out`
/// overlap) or `IMUGUARD_ERR_NOT_INITIALISED`.
///
/// # Safety
/// Each pointer must be NULL or valid for its type's size; `storage` initialised by
/// `imuguard_init` or holding anything else (detected where `IMUGUARD_ERR_NOT_INITIALISED`
/// says); no concurrent calls on the same storage.
#[no_mangle]
pub unsafe extern "C" fn imuguard_step(
    storage: *mut ImuguardStorage,
    frame: *const Frame,
    out: *mut Output,
) -> i32 {
    let h = match step_args(storage, frame, out) {
        Ok(h) => h,
        Err(e) => return e,
    };
    let (Some(f), Some(o)) = (frame.as_ref(), out.as_mut()) else {
        return IMUGUARD_ERR_NULL;
    };
    if h.motors.is_command() {
        h.guard.step_into(f, o);
    } else {
        step_converted(h, f, o);
    }
    if o.faults != 0 {
        IMUGUARD_INPUT_FAULT
    } else {
        IMUGUARD_OK
    }
}

/// Forget everything (a new flight): estimator, tests, isolation and recovery. Returns
/// `IMUGUARD_OK`, `IMUGUARD_ERR_NULL` or `IMUGUARD_ERR_NOT_INITIALISED`.
///
/// # Safety
/// As `imuguard_step`.
#[no_mangle]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
pub unsafe extern "C" fn imuguard_reset(storage: *mut ImuguardStorage) -> i32 {
    match handle(storage) {
        Ok(h) => {
            h.guard.reset();
            IMUGUARD_OK
        }
        Err(e) => e,
    }
}

/// Any panic path that survives optimisation calls this symbol, which is defined nowhere:
/// `scripts/build-embedded` reports whether the library references it (a firmware link would
/// then fail), which proves or disproves "no panic path" on the real target build.
#[cfg(all(target_os = "none", feature = "panic-handler"))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    extern "C" {
        fn imuguard_panic_path_is_linked() -> !;
    }
    // SAFETY: never defined; referencing it is the point (see above).
    unsafe { imuguard_panic_path_is_linked() }
}
