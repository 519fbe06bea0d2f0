//! The construction and configuration errors of the estimator and the guard, and the field
//! each names.
//!
//! An [`Error`] carries a one-byte [`Field`] code, not its name: the names are one table
//! ([`Field::name`]), reached only by the `Display` and `Debug` texts. A build that never
//! prints an error (the C ABI, which returns a status code) does not link the table, and the
//! set-up code passes a byte instead of a string (docs/embedded.md).

use core::fmt;

/// Errors of construction and configuration. Each names the offending field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Error {
    /// A vehicle parameter is non-finite or non-physical.
    InvalidParameter(Field),
    /// A filter setting is out of range.
    InvalidConfig(Field),
}

impl Error {
    /// The name of the offending field (as the messages give it).
    pub fn field(&self) -> &'static str {
        match self {
            Error::InvalidParameter(f) | Error::InvalidConfig(f) => f.name(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidParameter(name) => write!(f, "invalid vehicle parameter `{name}`"),
            Error::InvalidConfig(name) => write!(f, "invalid filter setting `{name}`"),
        }
    }
}

/// `Ok` when every entry of `v` is finite and above 0, else `Err(err)`: with
/// [`all_non_negative`], the one out-of-line range check of the set-up code (the estimator's
/// settings, the guard's detector and recovery settings).
#[inline]
pub fn all_positive(v: &[f32], err: Error) -> Result<(), Error> {
    in_range(v, false, err)
}

/// `Ok` when every entry of `v` is finite and at least 0, else `Err(err)`.
#[inline]
pub fn all_non_negative(v: &[f32], err: Error) -> Result<(), Error> {
    in_range(v, true, err)
}

#[inline(never)]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
fn in_range(v: &[f32], zero_ok: bool, err: Error) -> Result<(), Error> {
    for x in v {
        // (`x > 0 || x == 0` is `x >= 0`, -0.0 included.)
        if !(x.is_finite() && (*x > 0.0 || (zero_ok && *x == 0.0))) {
            return Err(err);
        }
    }
    Ok(())
}

/// The field an [`Error`] names: a vehicle parameter ([`crate::VehicleParams`]), a setting of
/// the estimator ([`crate::SvsfConfig`], [`crate::ChatterConfig`], the calibration) or of the
/// guard built on it (its detector and recovery settings).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
#[non_exhaustive]
pub enum Field {
    /// `mass`
    Mass,
    /// `jx`
    Jx,
    /// `jy`
    Jy,
    /// `jz`
    Jz,
    /// `arm_length`
    ArmLength,
    /// `thrust_coeff`
    ThrustCoeff,
    /// `drag_torque_coeff`
    DragTorqueCoeff,
    /// `gravity`
    Gravity,
    /// `motor_time_constant`
    MotorTimeConstant,
    /// `linear_drag`
    LinearDrag,
    /// `rotational_drag`
    RotationalDrag,
    /// The inertia's triangle inequalities.
    Inertia,
    /// `custom.count`
    CustomCount,
    /// A custom rotor's position.
    CustomRotorPosition,
    /// A custom rotor's spin.
    CustomRotorSpin,
    /// A custom rotor's `thrust_scale`.
    CustomRotorThrustScale,
    /// A custom rotor's `torque_scale`.
    CustomRotorTorqueScale,
    /// `dt`
    Dt,
    /// `gamma`
    Gamma,
    /// `boundary`
    Boundary,
    /// `residual_window`
    ResidualWindow,
    /// `chattering.forgetting`
    ChatteringForgetting,
    /// `chattering.initial_cov`
    ChatteringInitialCov,
    /// `chattering.max_cov_trace`
    ChatteringMaxCovTrace,
    /// `min_excitation` (the calibration's refinement)
    MinExcitation,
    /// The detector's `nominal`.
    Nominal,
    /// The detector's `threshold`.
    Threshold,
    /// The detector's `chatter_band`.
    ChatterBand,
    /// The detector's `persist`.
    Persist,
    /// The detector's `release`.
    Release,
    /// The detector's `confirm`.
    Confirm,
    /// The detector's `heading_drift_nominal`.
    HeadingDriftNominal,
    /// The detector's `heading_drift_threshold`.
    HeadingDriftThreshold,
    /// The recovery's tick differs from the estimator's.
    RecoveryDt,
    /// The recovery's history capacity.
    HistoryCapacity,
    /// The recovery's `gains` (and `yaw_gains`).
    Gains,
    /// The recovery's `min_specific_force`.
    MinSpecificForce,
    /// The recovery's position `fit`.
    Fit,
    /// The detector's `ins_gain`.
    InsGain,
    /// The detector's `ins_innovation_var`.
    InsInnovationVar,
    /// The detector's `ins_fix_dt`.
    InsFixDt,
    /// The detector's `ins_threshold`.
    InsThreshold,
}

impl Field {
    /// The field's name, as the error messages give it.
    pub fn name(self) -> &'static str {
        match self {
            Field::Mass => "mass",
            Field::Jx => "jx",
            Field::Jy => "jy",
            Field::Jz => "jz",
            Field::ArmLength => "arm_length",
            Field::ThrustCoeff => "thrust_coeff",
            Field::DragTorqueCoeff => "drag_torque_coeff",
            Field::Gravity => "gravity",
            Field::MotorTimeConstant => "motor_time_constant",
            Field::LinearDrag => "linear_drag",
            Field::RotationalDrag => "rotational_drag",
            Field::Inertia => "inertia (triangle inequality)",
            Field::CustomCount => "custom.count",
            Field::CustomRotorPosition => "custom rotor position",
            Field::CustomRotorSpin => "custom rotor spin",
            Field::CustomRotorThrustScale => "custom rotor thrust_scale",
            Field::CustomRotorTorqueScale => "custom rotor torque_scale",
            Field::Dt => "dt",
            Field::Gamma => "gamma",
            Field::Boundary => "boundary",
            Field::ResidualWindow => "residual_window",
            Field::ChatteringForgetting => "chattering.forgetting",
            Field::ChatteringInitialCov => "chattering.initial_cov",
            Field::ChatteringMaxCovTrace => "chattering.max_cov_trace",
            Field::MinExcitation => "min_excitation",
            Field::Nominal => "nominal",
            Field::Threshold => "threshold",
            Field::ChatterBand => "chatter_band",
            Field::Persist => "persist",
            Field::Release => "release",
            Field::Confirm => "confirm",
            Field::HeadingDriftNominal => "heading_drift_nominal",
            Field::HeadingDriftThreshold => "heading_drift_threshold",
            Field::RecoveryDt => "recovery dt differs from the estimator's",
            Field::HistoryCapacity => "history capacity",
            Field::Gains => "gains",
            Field::MinSpecificForce => "min_specific_force",
            Field::Fit => "fit",
            Field::InsGain => "ins_gain",
            Field::InsInnovationVar => "ins_innovation_var",
            Field::InsFixDt => "ins_fix_dt",
            Field::InsThreshold => "ins_threshold",
        }
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// As the name in quotes: `InvalidParameter("mass")`, the text the `&'static str` payload
/// gave before the codes.
impl fmt::Debug for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.name(), f)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::format;
    use std::string::ToString;

    #[test]
    fn the_texts_name_the_field() {
        assert_eq!(
            Error::InvalidParameter(Field::Mass).to_string(),
            "invalid vehicle parameter `mass`"
        );
        assert_eq!(
            Error::InvalidConfig(Field::ChatteringMaxCovTrace).to_string(),
            "invalid filter setting `chattering.max_cov_trace`"
        );
        assert_eq!(
            format!("{:?}", Error::InvalidParameter(Field::Inertia)),
            "InvalidParameter(\"inertia (triangle inequality)\")"
        );
        assert_eq!(
            Error::InvalidConfig(Field::RecoveryDt).field(),
            Field::RecoveryDt.name()
        );
    }

    #[test]
    fn the_range_checks_take_finite_values_above_or_at_zero() {
        let err = Error::InvalidConfig(Field::Gains);
        for v in [[1.0f32, 2.0], [f32::MIN_POSITIVE, 1e30]] {
            assert_eq!(all_positive(&v, err), Ok(()));
            assert_eq!(all_non_negative(&v, err), Ok(()));
        }
        for v in [[0.0f32, 1.0], [1.0, -0.0]] {
            assert_eq!(all_positive(&v, err), Err(err), "{v:?}");
            assert_eq!(all_non_negative(&v, err), Ok(()), "{v:?}");
        }
        for bad in [-1e-30f32, -1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(all_positive(&[1.0, bad], err), Err(err), "{bad}");
            assert_eq!(all_non_negative(&[1.0, bad], err), Err(err), "{bad}");
        }
        assert_eq!(all_non_negative(&[], err), Ok(()));
    }
}
