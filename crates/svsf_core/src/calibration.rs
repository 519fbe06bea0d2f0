//! Online calibration (paper III-B): in nominal flight the chattering is bounded and "can be
//! used to refine model parameters through a short time on-line calibration".
//!
//! [`Calibration`] accumulates the least-squares normal equations of the same regressions the
//! chattering estimator runs (without forgetting) over a stretch of nominal flight, then
//! [`Calibration::refine`] solves them and maps the parameter groups back to a parameter set.
//! The groups `C_L/m, C_L/Jx, C_L/Jy, C_D/Jz, J1, J2, J3` fix the dynamics only up to a common
//! scale of `(C_L, C_D, m, J)`, so the **mass is held** (it is weighed) and the rest follows:
//!
//! ```text
//! C_L  = (1 + d_m) C_L0                 Jx = C_L / ((1 + d_x) C_L0/Jx0)     Jy likewise
//! Jz   = mean(Jy - J1 Jx, Jx - J2 Jy)   when the J terms were excited, else Jz0
//! C_D  = (1 + d_z) (C_D0/Jz0) Jz
//! ```
//!
//! A group whose regressor was not excited enough (mean square below `min_excitation`) keeps
//! its nominal value and its bit in [`Calibrated::refined`] stays clear. Hover excites only the
//! thrust group; the torque groups need attitude manoeuvres, the J terms need rates on two
//! axes at once.

use crate::params::VehicleParams;
use crate::svsf::Svsf;
use crate::{Error, Field};

/// Bits of [`Calibrated::refined`].
pub mod refined {
    /// `C_L` (from `C_L/m`, mass held).
    pub const THRUST: u8 = 1;
    /// `Jx` (from `C_L/Jx`).
    pub const ROLL: u8 = 2;
    /// `Jy` (from `C_L/Jy`).
    pub const PITCH: u8 = 4;
    /// `C_D` (from `C_D/Jz`).
    pub const YAW: u8 = 8;
    /// `Jz` (from `J1`, `J2`).
    pub const JZ: u8 = 16;
}

/// Accumulated normal equations of the four chattering regressions.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Calibration {
    z_aa: f32,
    z_ab: f32,
    z_n: u32,
    // Per rate channel: [a11, a12, a22], [b1, b2], count.
    r_aa: [[f32; 3]; 3],
    r_ab: [[f32; 2]; 3],
    r_n: [u32; 3],
}

/// Result of a calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibrated {
    /// Refined parameters.
    pub params: VehicleParams,
    /// Which groups were refined (see [`refined`]).
    pub refined: u8,
    /// Estimated relative deviations, as [`crate::Chattering::relative`] orders them (0 where
    /// not refined).
    pub relative: [f32; 7],
    /// Samples used per channel: vertical, p, q, r.
    pub samples: [u32; 4],
}

impl Calibration {
    /// Empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add this tick's regression samples of `filter` (call after each `step`).
    pub fn accumulate<const W: usize>(&mut self, filter: &Svsf<W>) {
        let s = filter.chattering().last_samples();
        if s[0].valid {
            let a = s[0].phi[0];
            self.z_aa += a * a;
            self.z_ab += a * s[0].y;
            self.z_n = self.z_n.saturating_add(1);
        }
        for i in 0..3 {
            let r = &s[1 + i];
            if r.valid {
                let (a, b) = (r.phi[0], r.phi[1]);
                self.r_aa[i][0] += a * a;
                self.r_aa[i][1] += a * b;
                self.r_aa[i][2] += b * b;
                self.r_ab[i][0] += a * r.y;
                self.r_ab[i][1] += b * r.y;
                self.r_n[i] = self.r_n[i].saturating_add(1);
            }
        }
    }

    /// Solve for the deviations and build the refined parameter set from `nominal` (the
    /// parameters the filter ran with). `min_excitation` is the smallest mean-square regressor
    /// (in (m/s^2)^2 or (rad/s^2)^2) for a group to be refined.
    pub fn refine(
        &self,
        nominal: &VehicleParams,
        min_excitation: f32,
    ) -> Result<Calibrated, Error> {
        nominal.validate()?;
        if !(min_excitation.is_finite() && min_excitation > 0.0) {
            return Err(Error::InvalidConfig(Field::MinExcitation));
        }
        let mut rel = [0.0f32; 7];
        let mut bits = 0u8;
        if self.z_n > 0 && self.z_aa / self.z_n as f32 >= min_excitation {
            rel[0] = self.z_ab / self.z_aa;
            bits |= refined::THRUST;
        }
        let mut j_ok = [false; 3];
        for i in 0..3 {
            let n = self.r_n[i] as f32;
            if self.r_n[i] == 0 {
                continue;
            }
            let [a11, a12, a22] = self.r_aa[i];
            let [b1, b2] = self.r_ab[i];
            let ex_j = a11 / n >= min_excitation;
            let ex_t = a22 / n >= min_excitation;
            let det = a11 * a22 - a12 * a12;
            if ex_j && ex_t && det > 1e-6 * a11 * a22 {
                rel[1 + i] = (a22 * b1 - a12 * b2) / det;
                rel[4 + i] = (a11 * b2 - a12 * b1) / det;
                j_ok[i] = true;
                bits |= 2 << i;
            } else if ex_t {
                rel[4 + i] = b2 / a22;
                bits |= 2 << i;
            }
        }
        let p0 = *nominal;
        let mut p = p0;
        p.thrust_coeff = p0.thrust_coeff * (1.0 + rel[0]);
        // A torque group that was not refined keeps the nominal (measured) inertia.
        if bits & refined::ROLL != 0 {
            p.jx = p.thrust_coeff / ((1.0 + rel[4]) * p0.thrust_coeff / p0.jx);
        }
        if bits & refined::PITCH != 0 {
            p.jy = p.thrust_coeff / ((1.0 + rel[5]) * p0.thrust_coeff / p0.jy);
        }
        // Roll and pitch inertias that break the triangle inequality (a poorly excited or
        // poorly modelled vehicle) are not taken: the nominal ones stay.
        if p.validate().is_err() {
            p.jx = p0.jx;
            p.jy = p0.jy;
            bits &= !(refined::ROLL | refined::PITCH);
            rel[4] = 0.0;
            rel[5] = 0.0;
            j_ok = [false; 3];
            rel[1] = 0.0;
            rel[2] = 0.0;
            rel[3] = 0.0;
        }
        if j_ok[0] && j_ok[1] {
            let j1 = (p0.jy - p0.jz) / p0.jx + rel[1];
            let j2 = (p0.jx - p0.jz) / p0.jy + rel[2];
            let mut q = p;
            q.jz = 0.5 * ((p.jy - j1 * p.jx) + (p.jx - j2 * p.jy));
            // The gyroscopic regressors are weak in gentle flight: a jz that breaks the
            // inertia's triangle inequality is not taken (the nominal jz stays).
            if q.validate().is_ok() {
                p = q;
                bits |= refined::JZ;
            } else {
                rel[1] = 0.0;
                rel[2] = 0.0;
            }
        }
        if bits & refined::YAW != 0 {
            p.drag_torque_coeff = (1.0 + rel[6]) * p0.drag_torque_coeff / p0.jz * p.jz;
        }
        p.validate()?;
        Ok(Calibrated {
            params: p,
            refined: bits,
            relative: rel,
            samples: [self.z_n, self.r_n[0], self.r_n[1], self.r_n[2]],
        })
    }
}
