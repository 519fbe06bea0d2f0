//! The settings beside `imuguard_init`: a check that names the bad field, and a live update
//! of the detector's settings that keeps the running guard's state.

use core::mem::MaybeUninit;

use crate::convert::{self, to_core};
use crate::motors::MotorInput;
use crate::{handle, ImuguardConfig, ImuguardParams, ImuguardStorage};
use crate::{IMUGUARD_DETECTOR_RESIDUAL_ONLY, IMUGUARD_LAYOUT_CUSTOM, IMUGUARD_RECOVERY_OBSERVER};
use crate::{IMUGUARD_ERR_CONFIG, IMUGUARD_ERR_NULL, IMUGUARD_OK};
use imuguard_core::DefaultGuard;

/// The first bad field of `p` and `c` as `imuguard_init` checks them (None: all good).
fn bad_field(p: &ImuguardParams, c: &ImuguardConfig) -> Option<&'static str> {
    let Some(params) = p.to_vehicle_params() else {
        return Some(if p.layout > IMUGUARD_LAYOUT_CUSTOM {
            "layout"
        } else {
            "motor_count"
        });
    };
    let codes = [
        (c.detector > IMUGUARD_DETECTOR_RESIDUAL_ONLY, "detector"),
        (
            c.recovery_mode > IMUGUARD_RECOVERY_OBSERVER,
            "recovery_mode",
        ),
        (c.fdi > 1, "fdi"),
        (c.recover > 1, "recover"),
        (c.chattering > 1, "chattering"),
    ];
    if let Some(&(_, name)) = codes.iter().find(|(bad, _)| *bad) {
        return Some(name);
    }
    if let Some(name) = MotorInput::bad_field(c) {
        return Some(name);
    }
    let (_, cfg) = to_core(p, c)?;
    DefaultGuard::validate(&params, &cfg)
        .err()
        .map(|e| c_name(c, e.field()))
}

/// The C struct's name of the core's field `core` (where they differ; the two fields one
/// core check covers told apart by `c`).
fn c_name(c: &ImuguardConfig, core: &'static str) -> &'static str {
    let non_negative = |v: &[f32]| v.iter().all(|g| g.is_finite() && *g >= 0.0);
    match core {
        "gamma" => "svsf_gamma",
        "boundary" => "svsf_boundary",
        "residual_window" => "svsf_window_s",
        "chattering.forgetting" => "chatter_forgetting",
        "gains" if non_negative(&c.recovery_gains) => "recovery_yaw_gains",
        "gains" => "recovery_gains",
        "fit" if (3..=16).contains(&c.recovery_fit_window) => "recovery_max_span_s",
        "fit" => "recovery_fit_window",
        "min_specific_force" => "recovery_min_specific_force",
        "history capacity" => "recovery_history_spacing_us",
        other => other,
    }
}

/// Check `params` and `config` as `imuguard_init` would, without a guard: returns
/// `IMUGUARD_OK`, `IMUGUARD_ERR_NULL` or `IMUGUARD_ERR_CONFIG`. On `IMUGUARD_ERR_CONFIG` the
/// name of the first bad field (the C struct's: "mass", "threshold", "motor_pwm_us", ...) is
/// copied into `field`, NUL-terminated and cut to `field_len - 1` bytes (`field` NULL or
/// `field_len` 0: not written). Uses more stack than `imuguard_init` (the settings converted
/// by value): a set-up or a ground-station call.
///
/// # Safety
/// `params` and `config` NULL or valid; `field` NULL or valid for `field_len` bytes.
#[no_mangle]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
pub unsafe extern "C" fn imuguard_check(
    params: *const ImuguardParams,
    config: *const ImuguardConfig,
    field: *mut core::ffi::c_char,
    field_len: usize,
) -> i32 {
    let (Some(p), Some(c)) = (params.as_ref(), config.as_ref()) else {
        return IMUGUARD_ERR_NULL;
    };
    let Some(name) = bad_field(p, c) else {
        return IMUGUARD_OK;
    };
    if !field.is_null() && field_len > 0 {
        let n = name.len().min(field_len - 1);
        for (i, b) in name.bytes().take(n).enumerate() {
            field.add(i).write(b as core::ffi::c_char);
        }
        field.add(n).write(0);
    }
    IMUGUARD_ERR_CONFIG
}

/// Replace the detector's settings (`config`'s detector, nominal, threshold, chatter_band,
/// counts, heading-drift, cross-check and INS fields) and the `fdi` and `recover` switches
/// of a running guard, without clearing anything: the estimator, the statistics, a latched
/// isolation and the recovery go on, and the next tick uses the new settings. `config`'s
/// `dt`, recovery, estimator and motor settings are not read (they need `imuguard_init`).
/// Checked first: on `IMUGUARD_ERR_CONFIG` the guard is left as it was. Returns
/// `IMUGUARD_OK`, `IMUGUARD_ERR_CONFIG`, `IMUGUARD_ERR_NULL` or
/// `IMUGUARD_ERR_NOT_INITIALISED`.
///
/// # Safety
/// As `imuguard_step`; `config` NULL or valid.
#[no_mangle]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
pub unsafe extern "C" fn imuguard_update_detector(
    storage: *mut ImuguardStorage,
    config: *const ImuguardConfig,
) -> i32 {
    let h = match handle(storage) {
        Ok(h) => h,
        Err(e) => return e,
    };
    let Some(c) = config.as_ref() else {
        return IMUGUARD_ERR_NULL;
    };
    let mut cfg = MaybeUninit::uninit();
    if !convert::write_guard_config(c, &mut cfg) {
        return IMUGUARD_ERR_CONFIG;
    }
    let cfg = cfg.assume_init_ref();
    match h.guard.set_detector(&cfg.detector, cfg.fdi, cfg.recover) {
        Ok(()) => IMUGUARD_OK,
        Err(_) => IMUGUARD_ERR_CONFIG,
    }
}
