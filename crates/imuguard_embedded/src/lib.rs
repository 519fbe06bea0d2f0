//! A static library that pulls the whole hot path of the no_std core into one object for
//! `thumbv7em-none-eabihf`, so that its size and its symbols (no `__aeabi_d*` software-double
//! helpers) can be checked. The guard's C ABI proper comes with the embedded issue; the entry points
//! here exist to keep every hot-path function reachable through LTO.
//!
//! Conventions: SI, NED/FRD, ZYX Euler, `f32`, state order
//! `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]` (docs/conventions.md).
#![cfg_attr(target_os = "none", no_std)]

use attitude_recover::{DefaultRecovery, RecoveredAt};
use imuguard_core::recovery::{Recovery, RecoveryConfig, RecoveryMode};
use imuguard_core::{DefaultGuard, DetectorConfig, Frame, GuardConfig, Output};
use svsf_core::{DefaultSvsf, Measurement, SvsfConfig, VehicleParams};

/// Caller-allocated state of the probe: the SVSF, the attitude recovery and the flight
/// recovery observer.
pub struct Probe {
    svsf: DefaultSvsf,
    recovery: DefaultRecovery,
    observer: Recovery<64>,
    guard: DefaultGuard,
}

impl Probe {
    /// The example vehicle with default settings.
    pub fn new() -> Option<Self> {
        Some(Probe {
            svsf: DefaultSvsf::new(VehicleParams::example_125g(), SvsfConfig::default()).ok()?,
            recovery: DefaultRecovery::new(Default::default()).ok()?,
            observer: Recovery::new(
                VehicleParams::example_125g(),
                RecoveryConfig::default(),
                RecoveryMode::Observer,
            )
            .ok()?,
            guard: DefaultGuard::new(
                VehicleParams::example_125g(),
                GuardConfig::improved(1.0e-3, DetectorConfig::default()),
            )
            .ok()?,
        })
    }

    /// One SVSF tick; returns CH_q.
    pub fn step(&mut self, u: &[f32; 4], z: &[f32; 12], fresh: u16) -> f32 {
        self.svsf.step(u, &Measurement { z: *z, fresh });
        self.svsf.ch()[2]
    }

    /// One position sample through the recovery.
    pub fn position(&mut self, t_us: u32, p: [f32; 3], yaw: f32) -> RecoveredAt {
        self.recovery.push_position(t_us, p);
        self.recovery.recover(yaw)
    }
}

/// One flight-recovery tick (motor commands sent last tick; a position fix with its
/// measurement time when `fresh` is non-zero; a compass heading when `heading` is finite).
/// Writes `[roll, pitch, yaw, p, q, r]`; returns 0, or -1 on null pointers.
///
/// # Safety
/// Pointers must be null or valid.
#[no_mangle]
pub unsafe extern "C" fn imuguard_probe_recovery_step(
    p: *mut Probe,
    u: *const [f32; 4],
    t_us: u32,
    fresh: u8,
    t_meas_us: u32,
    pos: *const [f32; 3],
    heading: f32,
    out: *mut [f32; 6],
) -> i32 {
    match (p.as_mut(), u.as_ref(), pos.as_ref(), out.as_mut()) {
        (Some(p), Some(u), Some(pos), Some(out)) => {
            let fix = (fresh != 0).then_some((t_meas_us, *pos));
            let f = p
                .observer
                .step(u, t_us, fix, heading.is_finite().then_some(heading));
            *out = [
                f.attitude[0],
                f.attitude[1],
                f.attitude[2],
                f.rates[0],
                f.rates[1],
                f.rates[2],
            ];
            0
        }
        _ => -1,
    }
}

/// One guard tick (the whole per-tick path: estimator, detector, recovery). Returns 0, or -1
/// on null pointers.
///
/// # Safety
/// Pointers must be null or valid.
#[no_mangle]
pub unsafe extern "C" fn imuguard_probe_guard_step(
    p: *mut Probe,
    frame: *const Frame,
    out: *mut Output,
) -> i32 {
    match (p.as_mut(), frame.as_ref(), out.as_mut()) {
        (Some(p), Some(f), Some(o)) => {
            *o = p.guard.step(f);
            0
        }
        _ => -1,
    }
}

/// Size in bytes of the guard alone.
#[no_mangle]
pub extern "C" fn imuguard_probe_guard_size() -> usize {
    core::mem::size_of::<DefaultGuard>()
}

/// Size in bytes of [`Probe`], for caller-allocated storage.
#[no_mangle]
pub extern "C" fn imuguard_probe_size() -> usize {
    core::mem::size_of::<Probe>()
}

/// Initialise `out` (storage of `imuguard_probe_size()` bytes, suitably aligned). Returns 0 on
/// success, -1 on a null pointer or a failed construction.
///
/// # Safety
/// `out` must be null or valid for writes of one `Probe`.
#[no_mangle]
pub unsafe extern "C" fn imuguard_probe_init(out: *mut Probe) -> i32 {
    match (out.is_null(), Probe::new()) {
        (false, Some(p)) => {
            out.write(p);
            0
        }
        _ => -1,
    }
}

/// One tick. Returns CH_q, or 0 on null pointers.
///
/// # Safety
/// Pointers must be null or valid (`u`: 4 floats, `z`: 12 floats).
#[no_mangle]
pub unsafe extern "C" fn imuguard_probe_step(
    p: *mut Probe,
    u: *const [f32; 4],
    z: *const [f32; 12],
    fresh: u16,
) -> f32 {
    match (p.as_mut(), u.as_ref(), z.as_ref()) {
        (Some(p), Some(u), Some(z)) => p.step(u, z, fresh),
        _ => 0.0,
    }
}

/// One position sample (NED m, time in wrapping microseconds) and yaw (rad); writes roll and
/// pitch (rad) and returns 1 when valid, 0 when invalid, -1 on null pointers.
///
/// # Safety
/// Pointers must be null or valid.
#[no_mangle]
pub unsafe extern "C" fn imuguard_probe_position(
    p: *mut Probe,
    t_us: u32,
    pos: *const [f32; 3],
    yaw: f32,
    roll_pitch: *mut [f32; 2],
) -> i32 {
    match (p.as_mut(), pos.as_ref(), roll_pitch.as_mut()) {
        (Some(p), Some(pos), Some(out)) => {
            let r = p.position(t_us, *pos, yaw);
            *out = [r.roll, r.pitch];
            r.valid as i32
        }
        _ => -1,
    }
}

/// Any panic path that survives optimisation calls this symbol, which is defined nowhere:
/// `scripts/build-embedded` reports whether the library references it (a firmware link would
/// then fail), which proves or disproves "no panic path" on the real target build.
#[cfg(target_os = "none")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    extern "C" {
        fn imuguard_panic_path_is_linked() -> !;
    }
    // SAFETY: never defined; referencing it is the point (see above).
    unsafe { imuguard_panic_path_is_linked() }
}
