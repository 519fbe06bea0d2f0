//! The C settings as the core's: the vehicle parameters and the guard configuration
//! `imuguard_init` builds (not validated here; `DefaultGuard::new` validates).

use imuguard_core::{DetectorConfig, DetectorKind, GuardConfig, RecoveryConfig, RecoveryMode};
use svsf_core::{MotorLayout, Rotors, SvsfConfig, VehicleParams};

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
        let layout = layout(self.layout)?;
        let n = self.motor_count as usize;
        let custom = if layout == MotorLayout::Custom {
            if !(3..=IMUGUARD_MAX_ROTORS).contains(&n) {
                return None;
            }
            Rotors {
                count: self.motor_count,
                rotor: self.rotors,
            }
        } else {
            if n != layout.count() {
                return None;
            }
            Rotors::default()
        };
        Some(VehicleParams {
            mass: self.mass,
            jx: self.jx,
            jy: self.jy,
            jz: self.jz,
            arm_length: self.arm_length,
            thrust_coeff: self.thrust_coeff,
            drag_torque_coeff: self.drag_torque_coeff,
            motor_time_constant: self.motor_time_constant,
            linear_drag: self.linear_drag,
            rotational_drag: self.rotational_drag,
            gravity: self.gravity,
            layout,
            custom,
        })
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
    let params = p.to_vehicle_params()?;
    let kind = match c.detector {
        IMUGUARD_DETECTOR_INNOVATION => DetectorKind::Innovation,
        IMUGUARD_DETECTOR_PAPER => DetectorKind::Paper,
        IMUGUARD_DETECTOR_RESIDUAL_ONLY => DetectorKind::ResidualOnly,
        _ => return None,
    };
    let recovery_mode = match c.recovery_mode {
        IMUGUARD_RECOVERY_PAPER => RecoveryMode::Paper,
        IMUGUARD_RECOVERY_OBSERVER => RecoveryMode::Observer,
        _ => return None,
    };
    if c.fdi > 1 || c.recover > 1 || c.chattering > 1 {
        return None;
    }
    let mut svsf = SvsfConfig::paper(c.dt);
    svsf.chattering.enabled = c.chattering == 1;
    let cfg = GuardConfig {
        svsf,
        detector: DetectorConfig {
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
        },
        recovery: RecoveryConfig {
            dt: c.dt,
            ..RecoveryConfig::default()
        },
        recovery_mode,
        fdi: c.fdi == 1,
        recover: c.recover == 1,
    };
    Some((params, cfg))
}
