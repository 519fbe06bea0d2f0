//! The motor commands as the autopilots give them (`ImuguardConfig::motor_input`), turned into
//! the model's command `u` (thrust `thrust_coeff * u^2`, `u` in `[0, 1]`) before the step.
//!
//! The thrust curves of PX4 (`THR_MDL_FAC`) and ArduPilot (`MOT_THST_EXPO`) are the same
//! blend: the fraction of full thrust is `T = e c^2 + (1 - e) c` for an actuator command `c`
//! in `[0, 1]` (`e = 0`: thrust linear in the command; `e = 1`: the model's own square law).
//! A command outside its range stays outside after the conversion (`u < 0` or `u > 1`), so
//! the guard reports it (`IMUGUARD_FAULT_MOTORS`) and clamps it, as it does a non-finite one.

use crate::codes::{
    IMUGUARD_MOTOR_ARDUPILOT, IMUGUARD_MOTOR_COMMAND, IMUGUARD_MOTOR_PWM, IMUGUARD_MOTOR_PX4,
    IMUGUARD_MOTOR_THRUST,
};
use crate::ImuguardConfig;

/// A checked motor convention, kept by the storage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MotorInput {
    kind: u8,
    expo: f32,
    pwm_min: f32,
    pwm_scale: f32,
    spin_min: f32,
    spin_scale: f32,
}

impl MotorInput {
    /// The model's command, as it is (the default).
    pub(crate) const COMMAND: MotorInput = MotorInput {
        kind: IMUGUARD_MOTOR_COMMAND,
        expo: 1.0,
        pwm_min: 1000.0,
        pwm_scale: 1.0e-3,
        spin_min: 0.0,
        spin_scale: 1.0,
    };

    /// The name of the first motor setting of `c` out of range (None: all good).
    pub(crate) fn bad_field(c: &ImuguardConfig) -> Option<&'static str> {
        let [pwm_min, pwm_max] = c.motor_pwm_us;
        if MotorInput::of(c).is_some() {
            None
        } else if c.motor_input > IMUGUARD_MOTOR_PWM {
            Some("motor_input")
        } else if !(0.0..=1.0).contains(&c.motor_expo) {
            Some("motor_expo")
        } else if !(pwm_min.is_finite() && pwm_max.is_finite() && pwm_min < pwm_max) {
            Some("motor_pwm_us")
        } else {
            Some("motor_spin")
        }
    }

    /// The convention of `c`, or None for an unknown code or a setting out of range.
    pub(crate) fn of(c: &ImuguardConfig) -> Option<MotorInput> {
        let [pwm_min, pwm_max] = c.motor_pwm_us;
        let [spin_min, spin_max] = c.motor_spin;
        let known = matches!(
            c.motor_input,
            IMUGUARD_MOTOR_COMMAND
                | IMUGUARD_MOTOR_THRUST
                | IMUGUARD_MOTOR_PX4
                | IMUGUARD_MOTOR_ARDUPILOT
                | IMUGUARD_MOTOR_PWM
        );
        let ok = known
            && (0.0..=1.0).contains(&c.motor_expo)
            && pwm_min.is_finite()
            && pwm_max.is_finite()
            && pwm_min < pwm_max
            && (0.0..1.0).contains(&spin_min)
            && spin_max <= 1.0
            && spin_min < spin_max;
        ok.then(|| MotorInput {
            kind: c.motor_input,
            expo: c.motor_expo,
            pwm_min,
            pwm_scale: 1.0 / (pwm_max - pwm_min),
            spin_min,
            spin_scale: 1.0 / (spin_max - spin_min),
        })
    }

    /// The model's commands are given as they are (no conversion).
    #[inline]
    pub(crate) fn is_command(&self) -> bool {
        self.kind == IMUGUARD_MOTOR_COMMAND
    }

    /// One command in the model's `u`.
    pub(crate) fn command_of(&self, x: f32) -> f32 {
        let thrust = match self.kind {
            IMUGUARD_MOTOR_COMMAND => return x,
            // (Non-finite stays so: the guard reports it.)
            IMUGUARD_MOTOR_PX4 if x.is_nan() => 0.0,
            _ if !x.is_finite() => return x,
            IMUGUARD_MOTOR_THRUST => x,
            // (NaN, above: a stopped motor, PX4's actuator_motors while disarmed or stopped.)
            IMUGUARD_MOTOR_PX4 => self.curve(x),
            IMUGUARD_MOTOR_ARDUPILOT => self.curve((x - self.spin_min) * self.spin_scale),
            _ => {
                let a = (x - self.pwm_min) * self.pwm_scale;
                self.curve((a - self.spin_min) * self.spin_scale)
            }
        };
        // The square law's inverse, its sign kept (a negative thrust stays out of range).
        if thrust < 0.0 {
            -fmath::sqrt(-thrust)
        } else {
            fmath::sqrt(thrust)
        }
    }

    /// The thrust fraction of an actuator command `c` (negative below 0: out of range).
    #[inline]
    fn curve(&self, c: f32) -> f32 {
        if c < 0.0 {
            c
        } else {
            self.expo * c * c + (1.0 - self.expo) * c
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(kind: u8, expo: f32) -> MotorInput {
        let mut c = unsafe { core::mem::zeroed::<ImuguardConfig>() };
        c.motor_input = kind;
        c.motor_expo = expo;
        c.motor_pwm_us = [1000.0, 2000.0];
        c.motor_spin = [0.15, 0.95];
        MotorInput::of(&c).unwrap()
    }

    /// Every convention gives the command whose square is the thrust fraction its curve
    /// gives; out of range stays out of range.
    #[test]
    fn each_convention_is_its_thrust_curve() {
        let u = 0.6f32; // thrust fraction 0.36
        let t = u * u;
        assert_eq!(input(IMUGUARD_MOTOR_COMMAND, 0.0).command_of(u), u);
        assert!((input(IMUGUARD_MOTOR_THRUST, 0.0).command_of(t) - u).abs() < 1e-6);
        // PX4 with THR_MDL_FAC 0.3: the command c with 0.3 c^2 + 0.7 c = 0.36.
        let f = 0.3f32;
        let c = (-(1.0 - f) + ((1.0 - f) * (1.0 - f) + 4.0 * f * t).sqrt()) / (2.0 * f);
        let px4 = input(IMUGUARD_MOTOR_PX4, f);
        assert!(
            (px4.command_of(c) - u).abs() < 1e-6,
            "{}",
            px4.command_of(c)
        );
        assert_eq!(px4.command_of(f32::NAN), 0.0);
        assert!(px4.command_of(1.2) > 1.0 && px4.command_of(-0.2) < 0.0);
        // ArduPilot: its actuator output over MOT_SPIN_MIN..MAX, then MOT_THST_EXPO.
        let ap = input(IMUGUARD_MOTOR_ARDUPILOT, f);
        let a = 0.15 + 0.8 * c;
        assert!((ap.command_of(a) - u).abs() < 1e-5);
        assert!(ap.command_of(0.1) < 0.0);
        // PWM 1000-2000 us onto the same actuator output.
        let pwm = input(IMUGUARD_MOTOR_PWM, f);
        assert!((pwm.command_of(1000.0 + 1000.0 * a) - u).abs() < 1e-4);
        assert!(pwm.command_of(2100.0) > 1.0);
        assert!(pwm.command_of(f32::NAN).is_nan());
    }

    #[test]
    fn a_convention_out_of_range_is_refused() {
        let mut c = unsafe { core::mem::zeroed::<ImuguardConfig>() };
        c.motor_pwm_us = [1000.0, 2000.0];
        c.motor_spin = [0.0, 1.0];
        assert!(MotorInput::of(&c).is_some());
        for edit in [
            |c: &mut ImuguardConfig| c.motor_input = 9,
            |c: &mut ImuguardConfig| c.motor_expo = 1.5,
            |c: &mut ImuguardConfig| c.motor_expo = f32::NAN,
            |c: &mut ImuguardConfig| c.motor_pwm_us = [2000.0, 1000.0],
            |c: &mut ImuguardConfig| c.motor_pwm_us[1] = f32::INFINITY,
            |c: &mut ImuguardConfig| c.motor_spin = [0.5, 0.4],
            |c: &mut ImuguardConfig| c.motor_spin[1] = 1.2,
        ] {
            let mut d = c;
            edit(&mut d);
            assert!(MotorInput::of(&d).is_none(), "{d:?}");
        }
    }
}
