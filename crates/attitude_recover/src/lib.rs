//! Roll and pitch recovery from position and heading for a multirotor whose IMU is compromised
//! (Tu et al., "Flight Recovery of MAVs with Compromised IMU", section IV, eq. 7-9).
//!
//! The rotor thrust is perpendicular to the rotor disk, so the direction of the specific force
//! `a - g` (world frame) fixes the body z axis; together with the yaw from a separate heading
//! sensor (compass) that determines roll and pitch. The world acceleration `a` comes from a
//! least-squares fit to position samples (motion capture, GNSS).
//!
//! Pieces:
//! - [`attitude_from_thrust`] / [`attitude_from_thrust_sc`]: the stateless geometry.
//! - [`AccelFit`]: acceleration and velocity from timestamped position samples (fixed-lag
//!   quadratic least squares over a ring buffer).
//! - [`AttitudeRecovery`]: the pipeline, position samples in, roll/pitch out.
//!
//! Conventions (see `docs/conventions.md`): world NED (gravity `[0, 0, +9.80665]` m/s^2), body
//! FRD, ZYX Euler angles, `R = Rz(yaw) Ry(pitch) Rx(roll)` maps body to world, thrust along
//! body `-z`; timestamps are `u32` microseconds with wrap-around arithmetic. The derivation is
//! in `docs/attitude_recovery.md`.
//!
//! The crate is `no_std`, allocation free, `f32` only, and never panics: invalid input gives a
//! result with `valid == false` and zeroed, finite outputs.
// The embedded build (Debian's Rust with RUSTC_BOOTSTRAP=1 for -Zbuild-std) optimises the
// set-up code for size and the 1 kHz path for speed (docs/embedded.md); the host build is
// plain stable Rust.
#![cfg_attr(
    all(target_os = "none", imuguard_size_setup),
    feature(optimize_attribute)
)]
#![no_std]
#![deny(missing_docs)]

mod accel_fit;
mod error;
mod pipeline;
mod thrust;

pub use accel_fit::{AccelEstimate, AccelFit, AccelFitConfig, PushStatus, MAX_SPAN_LIMIT_S};
pub use error::RecoverError;
pub use pipeline::{
    AttitudeRecovery, AttitudeRecoveryConfig, DefaultAttitudeRecovery, RecoveredAt,
    STANDARD_GRAVITY,
};
pub use thrust::{
    attitude_from_thrust, attitude_from_thrust_sc, Recovered, COS_MAX_TILT, MAX_TILT,
    MIN_THRUST_NORM, YAW_SC_TOLERANCE,
};
