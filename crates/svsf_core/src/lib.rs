//! # svsf_core
//!
//! A `#![no_std]`, allocation-free Smooth Variable Structure Filter (SVSF) on the 12-state
//! quadrotor model, with the residual and the *chattering* signals that Tu, Fei, Eagon, Xu and
//! Deng ("Flight Recovery of MAVs with Compromised IMU") use to detect a sensor attack and to
//! tell a compromised IMU from a spoofed position sensor.
//!
//! **Conventions** (all of imuguard, `docs/conventions.md`): SI units; world frame NED, body
//! frame FRD; ZYX Euler angles `(phi, theta, psi)` with `R = Rz(psi) Ry(theta) Rx(phi)` mapping
//! body to world; state `x = [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`; motor commands
//! normalised to `[0, 1]`, motor thrust `C_L u^2`; `f32` throughout.
//!
//! Modules:
//! - [`params`]: vehicle parameters, validation, the motor mixer;
//! - [`model`]: the discrete model `F(x, u, dt)` (eq. 1-2);
//! - [`svsf`]: predict/correct (eq. 3-4), multi-rate measurements;
//! - [`residual`]: the windowed residual (eq. 5);
//! - [`chattering`]: a-priori chattering (eq. 6) and parameter-deviation estimates;
//! - [`calibration`]: online calibration of the parameters from nominal flight.
//!
//! No function panics on any input: bad configurations are [`Error`] values, bad samples are
//! flagged in [`StepReport`] and skipped.
// The embedded build (Debian's Rust with RUSTC_BOOTSTRAP=1 for -Zbuild-std) optimises the
// set-up code for size and the 1 kHz path for speed (docs/embedded.md); the host build is
// plain stable Rust.
#![cfg_attr(
    all(target_os = "none", imuguard_size_setup),
    feature(optimize_attribute)
)]
#![no_std]
#![warn(missing_docs)]

pub mod calibration;
pub mod chattering;
pub mod commands;
mod error;
pub mod model;
pub mod params;
pub mod residual;
pub mod svsf;

pub use calibration::{Calibrated, Calibration};
pub use chattering::{ChatterConfig, Chattering, ParamDeviation};
pub use error::{all_non_negative, all_positive, Error, Field};
pub use model::{Model, Trig};
pub use params::{MotorLayout, Motors, Rotor, Rotors, VehicleParams, Wrench, MAX_ROTORS};
pub use svsf::{flags, mask, Measurement, StepReport, Svsf, SvsfConfig};

/// Number of model states.
pub const NX: usize = 12;

/// Indices of the states in [`State`] and of the measurements in [`Measurement::z`] (the bits
/// of [`mask`] in the same order).
pub mod idx {
    /// Position north, east, down (m): `X..X + 3`.
    pub const X: usize = 0;
    /// Velocity north, east, down (m/s): `VX..VX + 3`.
    pub const VX: usize = 3;
    /// Roll `phi` (rad); pitch and yaw follow: `ROLL..ROLL + 3`.
    pub const ROLL: usize = 6;
    /// Pitch `theta` (rad).
    pub const PITCH: usize = 7;
    /// Yaw `psi` (rad).
    pub const YAW: usize = 8;
    /// Body rate p (rad/s); q and r follow: `P..P + 3`.
    pub const P: usize = 9;
    /// Body rate q (rad/s).
    pub const Q: usize = 10;
    /// Body rate r (rad/s).
    pub const R: usize = 11;
}

/// The 12-state vector `[P, V, Theta, omega]`.
pub type State = nalgebra::SVector<f32, NX>;

/// Residual-window capacity of [`DefaultSvsf`], ticks.
pub const DEFAULT_WINDOW_CAPACITY: usize = 32;

/// The SVSF with a residual window of up to [`DEFAULT_WINDOW_CAPACITY`] ticks.
pub type DefaultSvsf = Svsf<DEFAULT_WINDOW_CAPACITY>;

/// Indices of the set bits of a state mask, lowest first, only those below [`NX`].
#[derive(Clone, Copy)]
pub(crate) struct Bits(pub(crate) u16);

impl Iterator for Bits {
    type Item = usize;
    #[inline]
    fn next(&mut self) -> Option<usize> {
        let b = self.0 & 0x0FFF;
        if b == 0 {
            return None;
        }
        self.0 = b & (b - 1);
        Some(b.trailing_zeros() as usize)
    }
}

impl VehicleParams {
    /// An example 125 g, 100 mm-wheelbase quadrotor of the paper's class (quad X). The inertia
    /// and coefficients are a representative guess for that size, not the paper's identified
    /// values (which it does not publish); the simulator's presets carry cited figures.
    pub fn example_125g() -> Self {
        VehicleParams {
            mass: 0.125,
            jx: 7.7e-5,
            jy: 7.7e-5,
            jz: 1.3e-4,
            arm_length: 0.05,
            thrust_coeff: 0.6,
            drag_torque_coeff: 0.006,
            motor_time_constant: 0.02,
            linear_drag: 0.0,
            rotational_drag: 0.0,
            gravity: 9.80665,
            layout: MotorLayout::QuadX,
            custom: Rotors::default(),
        }
    }
}
