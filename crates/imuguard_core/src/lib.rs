//! # imuguard_core
//!
//! The no_std pieces that compose the estimator (`svsf_core`) and the attitude recovery
//! (`attitude_recover`) into what flight firmware runs at 1 kHz: the [`guard`] (one step per
//! tick: estimator -> detector -> recovery -> feedback) and the flight recovery without the
//! IMU ([`recovery`]).
//!
//! Conventions (docs/conventions.md): SI units, world NED, body FRD, ZYX Euler angles,
//! `f32`, timestamps `u32` microseconds with wrap-around arithmetic. No heap, no panic.
// The embedded build (Debian's Rust with RUSTC_BOOTSTRAP=1 for -Zbuild-std) optimises the
// set-up code for size and the 1 kHz path for speed (docs/embedded.md); the host build is
// plain stable Rust.
#![cfg_attr(
    all(target_os = "none", imuguard_size_setup),
    feature(optimize_attribute)
)]
#![no_std]
#![warn(missing_docs)]

pub mod guard;
pub mod recovery;

pub use guard::{
    DefaultGuard, DetectionState, DetectorConfig, DetectorKind, Diagnostics, FeedbackSource, Frame,
    Guard, GuardConfig, Output, Rule, Sensor,
};
pub use recovery::{Feedback, Recovery, RecoveryConfig, RecoveryCore, RecoveryMode};
