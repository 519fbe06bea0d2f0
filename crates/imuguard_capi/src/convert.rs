//! The C settings as the core's: the vehicle parameters and the guard configuration
//! `imuguard_init` builds (not validated here; `DefaultGuard::new` validates).

use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use imuguard_core::{DetectorConfig, DetectorKind, GuardConfig, RecoveryConfig, RecoveryMode};
use svsf_core::{ChatterConfig, MotorLayout, VehicleParams};

use crate::{ImuguardConfig, ImuguardParams, IMUGUARD_MAX_ROTORS};
use crate::{
    IMUGUARD_DETECTOR_INNOVATION, IMUGUARD_DETECTOR_PAPER, IMUGUARD_DETECTOR_RESIDUAL_ONLY,
};
use crate::{IMUGUARD_LAYOUT_CUSTOM, IMUGUARD_LAYOUT_HEXA_PLUS, IMUGUARD_LAYOUT_HEXA_X};
use crate::{IMUGUARD_LAYOUT_OCTO_PLUS, IMUGUARD_LAYOUT_OCTO_X, IMUGUARD_LAYOUT_QUAD_PLUS};
use crate::{IMUGUARD_LAYOUT_QUAD_X, IMUGUARD_RECOVERY_OBSERVER, IMUGUARD_RECOVERY_PAPER};

impl ImuguardParams {
    /// The core's parameter set (not validated here), or None for an unknown layout code or
    /// a motor count the layout does not have.
    pub fn to_vehicle_params(&self) -> Option<VehicleParams> {
        let mut out = MaybeUninit::uninit();
        // SAFETY: `write_vehicle_params` returned true: it wrote every field.
        self.write_vehicle_params(&mut out)
            .then(|| unsafe { out.assume_init() })
    }

    /// [`ImuguardParams::to_vehicle_params`] written into `out` in place (no copy of the
    /// rotor table on `imuguard_init`'s stack); false (and `out` not fully written) for an
    /// unknown layout code or a wrong motor count.
    pub(crate) fn write_vehicle_params(&self, out: &mut MaybeUninit<VehicleParams>) -> bool {
        let Some(layout) = layout(self.layout) else {
            return false;
        };
        let n = self.motor_count as usize;
        let custom = layout == MotorLayout::Custom;
        if (custom && !(3..=IMUGUARD_MAX_ROTORS).contains(&n)) || (!custom && n != layout.count()) {
            return false;
        }
        let v = out.as_mut_ptr();
        // SAFETY: every field is written (the rotor table copied from `self` or zeroed: all
        // its fields are f32 and u8, for which zero bytes are 0).
        unsafe {
            addr_of_mut!((*v).mass).write(self.mass);
            addr_of_mut!((*v).jx).write(self.jx);
            addr_of_mut!((*v).jy).write(self.jy);
            addr_of_mut!((*v).jz).write(self.jz);
            addr_of_mut!((*v).arm_length).write(self.arm_length);
            addr_of_mut!((*v).thrust_coeff).write(self.thrust_coeff);
            addr_of_mut!((*v).drag_torque_coeff).write(self.drag_torque_coeff);
            addr_of_mut!((*v).motor_time_constant).write(self.motor_time_constant);
            addr_of_mut!((*v).linear_drag).write(self.linear_drag);
            addr_of_mut!((*v).rotational_drag).write(self.rotational_drag);
            addr_of_mut!((*v).gravity).write(self.gravity);
            addr_of_mut!((*v).layout).write(layout);
            let rotors = addr_of_mut!((*v).custom);
            if custom {
                addr_of_mut!((*rotors).count).write(self.motor_count);
                addr_of_mut!((*rotors).rotor).write(self.rotors);
            } else {
                rotors.write_bytes(0, 1);
            }
        }
        true
    }
}

fn layout(code: u8) -> Option<MotorLayout> {
    match code {
        IMUGUARD_LAYOUT_QUAD_X => Some(MotorLayout::QuadX),
        IMUGUARD_LAYOUT_QUAD_PLUS => Some(MotorLayout::QuadPlus),
        IMUGUARD_LAYOUT_HEXA_X => Some(MotorLayout::HexaX),
        IMUGUARD_LAYOUT_HEXA_PLUS => Some(MotorLayout::HexaPlus),
        IMUGUARD_LAYOUT_OCTO_X => Some(MotorLayout::OctoX),
        IMUGUARD_LAYOUT_OCTO_PLUS => Some(MotorLayout::OctoPlus),
        IMUGUARD_LAYOUT_CUSTOM => Some(MotorLayout::Custom),
        _ => None,
    }
}

/// The core's parameters and guard settings of a C configuration, as `imuguard_init` builds
/// them (not validated here; `DefaultGuard::new` validates), or None for an unknown code.
pub fn to_core(p: &ImuguardParams, c: &ImuguardConfig) -> Option<(VehicleParams, GuardConfig)> {
    let mut out = MaybeUninit::uninit();
    // SAFETY: `write_guard_config` returned true: it wrote every field.
    let cfg = write_guard_config(c, &mut out).then(|| unsafe { out.assume_init() })?;
    Some((p.to_vehicle_params()?, cfg))
}

/// The residual window of `seconds` in ticks of `dt`, rounded (the paper's 20 ms: 20 at
/// 1 kHz, 8 at 400 Hz, 5 at 250 Hz; Python's `GuardConfig.at_rate`). Out of range it is
/// refused by the estimator's check (named `svsf_window_s`): under half a tick and NaN give 0
/// (the cast saturates), over `IMUGUARD_WINDOW_CAPACITY` ticks more than the capacity.
pub(crate) fn window_ticks(seconds: f32, dt: f32) -> usize {
    (seconds / dt + 0.5) as usize
}

/// The core's guard settings of a C configuration (not validated here) written into `out` in
/// place (`imuguard_init`'s stack); false (and `out` not fully written) for an unknown code.
pub(crate) fn write_guard_config(c: &ImuguardConfig, out: &mut MaybeUninit<GuardConfig>) -> bool {
    let kind = match c.detector {
        IMUGUARD_DETECTOR_INNOVATION => DetectorKind::Innovation,
        IMUGUARD_DETECTOR_PAPER => DetectorKind::Paper,
        IMUGUARD_DETECTOR_RESIDUAL_ONLY => DetectorKind::ResidualOnly,
        _ => return false,
    };
    let recovery_mode = match c.recovery_mode {
        IMUGUARD_RECOVERY_PAPER => RecoveryMode::Paper,
        IMUGUARD_RECOVERY_OBSERVER => RecoveryMode::Observer,
        _ => return false,
    };
    if c.fdi > 1 || c.recover > 1 || c.chattering > 1 {
        return false;
    }
    let g = out.as_mut_ptr();
    // SAFETY: every field is written.
    unsafe {
        // (`SvsfConfig::paper(c.dt)` field by field: no copy of it on the stack.)
        let svsf = addr_of_mut!((*g).svsf);
        addr_of_mut!((*svsf).dt).write(c.dt);
        addr_of_mut!((*svsf).gamma).write(c.svsf_gamma);
        addr_of_mut!((*svsf).boundary).write(c.svsf_boundary);
        addr_of_mut!((*svsf).residual_window).write(window_ticks(c.svsf_window_s, c.dt));
        addr_of_mut!((*svsf).chattering).write(ChatterConfig {
            forgetting: c.chatter_forgetting,
            initial_cov: 1.0,
            max_cov_trace: 100.0,
            enabled: c.chattering == 1,
        });
        addr_of_mut!((*g).detector).write(DetectorConfig {
            kind,
            nominal: c.nominal,
            threshold: c.threshold,
            chatter_band: c.chatter_band,
            persist: c.persist,
            release: c.release,
            confirm: c.confirm,
            imu_confirm: c.imu_confirm,
            actuator_window: c.actuator_window,
            warmup: c.warmup,
            heading_drift_nominal: c.heading_drift_nominal,
            heading_drift_threshold: c.heading_drift_threshold,
            cross_persist: c.cross_persist,
            cross_impulse: c.cross_impulse,
            // (Built without the INS step test, only its thresholds are read: they must be
            // off. Its other settings are not copied: the M4 library's flash.)
            ins_gain: if cfg!(imuguard_no_ins) {
                [0.0; 4]
            } else {
                c.ins_gain
            },
            ins_innovation_var: if cfg!(imuguard_no_ins) {
                1.0
            } else {
                c.ins_innovation_var
            },
            ins_fix_dt: if cfg!(imuguard_no_ins) {
                0.02
            } else {
                c.ins_fix_dt
            },
            ins_threshold: c.ins_threshold,
        });
        addr_of_mut!((*g).recovery).write(RecoveryConfig {
            dt: c.dt,
            gains: c.recovery_gains,
            yaw_gains: c.recovery_yaw_gains,
            fit: imuguard_core::recovery::FitConfig {
                window: c.recovery_fit_window as usize,
                max_span_s: c.recovery_max_span_s,
            },
            min_specific_force: c.recovery_min_specific_force,
            history_spacing_us: c.recovery_history_spacing_us,
        });
        addr_of_mut!((*g).recovery_mode).write(recovery_mode);
        addr_of_mut!((*g).fdi).write(c.fdi == 1);
        addr_of_mut!((*g).recover).write(c.recover == 1);
    }
    true
}
