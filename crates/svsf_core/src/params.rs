//! Vehicle parameters and the motor mixer (four motor commands -> thrust and body torques).
//!
//! Conventions: body FRD, rotor thrust along body `-z`; motor command `u_i` in `[0, 1]`;
//! motor thrust `C_L u_i^2` (N), motor drag torque `C_D u_i^2` (N m).

use crate::Error;

/// Motor geometry and spin directions, numbered as PX4 does.
///
/// Positions are in the body frame (FRD) at distance `arm_length` from the centre of mass;
/// "CCW" is counter-clockwise seen from above. A CCW rotor's reaction torque on the body is
/// `+C_D u^2` about body `z` (down), i.e. it yaws the nose to the right.
///
/// | layout | motor 0 | motor 1 | motor 2 | motor 3 |
/// |---|---|---|---|---|
/// | `QuadX` | front-right, CCW | rear-left, CCW | front-left, CW | rear-right, CW |
/// | `QuadPlus` | right, CCW | left, CCW | front, CW | rear, CW |
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum MotorLayout {
    /// X configuration (arms at +-45 deg and +-135 deg from forward).
    #[default]
    QuadX = 0,
    /// Plus configuration (arms forward, right, rear, left).
    QuadPlus = 1,
}

impl MotorLayout {
    /// Body-frame arm directions `(x, y)` (unit length, FRD) and spin signs (+1 CCW, -1 CW),
    /// in motor order.
    pub fn geometry(self) -> ([(f32, f32); 4], [f32; 4]) {
        const S: f32 = core::f32::consts::FRAC_1_SQRT_2;
        match self {
            MotorLayout::QuadX => ([(S, S), (-S, -S), (S, -S), (-S, S)], [1.0, 1.0, -1.0, -1.0]),
            MotorLayout::QuadPlus => (
                [(0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0)],
                [1.0, 1.0, -1.0, -1.0],
            ),
        }
    }
}

/// Physical parameters of a quadrotor, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleParams {
    /// Total mass `m`, kg.
    pub mass: f32,
    /// Principal moment of inertia about body x (forward), kg m^2.
    pub jx: f32,
    /// Principal moment of inertia about body y (right), kg m^2.
    pub jy: f32,
    /// Principal moment of inertia about body z (down), kg m^2.
    pub jz: f32,
    /// Distance from each motor to the centre of mass `d`, m.
    pub arm_length: f32,
    /// Thrust coefficient `C_L`: one motor's thrust at full command `u = 1`, N.
    pub thrust_coeff: f32,
    /// Drag-torque coefficient `C_D`: one motor's reaction torque at `u = 1`, N m.
    pub drag_torque_coeff: f32,
    /// First-order motor time constant, s (0 = motors follow the command at once).
    pub motor_time_constant: f32,
    /// Linear translational drag coefficient, N s/m (force `-c v` in the world frame).
    pub linear_drag: f32,
    /// Rotational drag coefficient, N m s/rad (body torque `-c omega`).
    pub rotational_drag: f32,
    /// Gravitational acceleration, m/s^2 (positive; acts along world `+z`, down).
    pub gravity: f32,
    /// Motor layout.
    pub layout: MotorLayout,
}

impl VehicleParams {
    /// Check every field: finite, and physically meaningful.
    ///
    /// Masses, inertias, arm length, coefficients and gravity must be positive; the motor time
    /// constant and linear drag must be non-negative; the inertia must satisfy the triangle
    /// inequalities of a rigid body (`Jx + Jy >= Jz`, etc., with 1 % slack for rounding).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn validate(&self) -> Result<(), Error> {
        let positive: [(&'static str, f32); 8] = [
            ("mass", self.mass),
            ("jx", self.jx),
            ("jy", self.jy),
            ("jz", self.jz),
            ("arm_length", self.arm_length),
            ("thrust_coeff", self.thrust_coeff),
            ("drag_torque_coeff", self.drag_torque_coeff),
            ("gravity", self.gravity),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidParameter(name));
            }
        }
        for (name, v) in [
            ("motor_time_constant", self.motor_time_constant),
            ("linear_drag", self.linear_drag),
            ("rotational_drag", self.rotational_drag),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidParameter(name));
            }
        }
        let slack = 1.01;
        if (self.jx + self.jy) * slack < self.jz
            || (self.jy + self.jz) * slack < self.jx
            || (self.jx + self.jz) * slack < self.jy
        {
            return Err(Error::InvalidParameter("inertia (triangle inequality)"));
        }
        Ok(())
    }

    /// The mixer of this vehicle: a validated, precomputed map from `u^2` to thrust and torques.
    pub fn mixer(&self) -> Result<Mixer, Error> {
        self.validate()?;
        Ok(Mixer::new(self.layout, self.arm_length))
    }

    /// Nominal hover command `u` of each motor (all four equal), in `[0, 1]` when the vehicle
    /// can hover, larger than 1 when it cannot.
    pub fn hover_command(&self) -> f32 {
        fmath::sqrt(self.mass * self.gravity / (4.0 * self.thrust_coeff))
    }
}

/// Thrust and torques, body frame FRD.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Wrench {
    /// Total rotor thrust magnitude `f_z`, N (acting along body `-z`).
    pub thrust: f32,
    /// Body torque `[tau_x, tau_y, tau_z]`, N m.
    pub torque: [f32; 3],
}

/// Mixer sums of squared motor commands, *per unit coefficient*:
/// `s = [sum u_i^2, sum -y_i u_i^2, sum x_i u_i^2, sum sigma_i u_i^2]` (`x_i, y_i` in m, `sigma_i`
/// +1 CCW / -1 CW). Thrust is `C_L s[0]`, torques `[C_L s[1], C_L s[2], C_D s[3]]`. These are
/// the regressors of the chattering terms (eq. 6 of the paper).
pub type MixSums = [f32; 4];

/// Precomputed mixing matrix (rows: thrust, roll, pitch, yaw sums; columns: motors).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    m: [[f32; 4]; 4],
    // The same matrix by columns (motor i's contribution to the four sums).
    cols: [[f32; 4]; 4],
}

impl Mixer {
    fn new(layout: MotorLayout, arm: f32) -> Self {
        let (pos, spin) = layout.geometry();
        let mut m = [[0.0f32; 4]; 4];
        for i in 0..4 {
            let (x, y) = pos[i];
            m[0][i] = 1.0;
            // r x F with F = [0, 0, -f]: tau_x = -y f, tau_y = x f.
            m[1][i] = -y * arm;
            m[2][i] = x * arm;
            m[3][i] = spin[i];
        }
        let mut cols = [[0.0f32; 4]; 4];
        for (i, col) in cols.iter_mut().enumerate() {
            for (r, v) in col.iter_mut().enumerate() {
                *v = m[r][i];
            }
        }
        Mixer { m, cols }
    }

    /// Mixer sums of the squared (normalised) rotor states `w` (see [`MixSums`]).
    #[inline]
    pub fn sums(&self, w: &[f32; 4]) -> MixSums {
        // Column form (sum of columns scaled by w_i^2): four independent lanes, which the
        // compiler turns into a few SIMD multiply-adds.
        let c = &self.cols;
        let q = [w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3]];
        // Written out: the loop form is not unrolled at opt-level "s" (the embedded build).
        let row = |r: usize| c[0][r] * q[0] + c[1][r] * q[1] + c[2][r] * q[2] + c[3][r] * q[3];
        [row(0), row(1), row(2), row(3)]
    }

    /// Motor commands that produce `wrench` (the inverse mixer), clamped to `[0, 1]`;
    /// the flag is true when any command saturated. The rows of the mixer of both layouts are
    /// orthogonal, so the inverse is `M^T diag(1/|row|^2)`.
    pub fn allocate(&self, p: &VehicleParams, wrench: &Wrench) -> ([f32; 4], bool) {
        let s = [
            wrench.thrust / p.thrust_coeff,
            wrench.torque[0] / p.thrust_coeff,
            wrench.torque[1] / p.thrust_coeff,
            wrench.torque[2] / p.drag_torque_coeff,
        ];
        let mut u = [0.0f32; 4];
        let mut saturated = false;
        for (i, ui) in u.iter_mut().enumerate() {
            let mut sq = 0.0f32;
            for (row, sr) in self.m.iter().zip(s.iter()) {
                let n2 = row[0] * row[0] + row[1] * row[1] + row[2] * row[2] + row[3] * row[3];
                sq += row[i] * sr / n2;
            }
            if !(0.0..=1.0).contains(&sq) {
                saturated = true;
            }
            *ui = fmath::sqrt(sq.clamp(0.0, 1.0));
        }
        (u, saturated)
    }

    /// Thrust and torques for rotor states `w` (normalised commands, `[0, 1]`).
    #[inline]
    pub fn wrench(&self, p: &VehicleParams, w: &[f32; 4]) -> Wrench {
        let s = self.sums(w);
        Wrench {
            thrust: p.thrust_coeff * s[0],
            torque: [
                p.thrust_coeff * s[1],
                p.thrust_coeff * s[2],
                p.drag_torque_coeff * s[3],
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small_quad() -> VehicleParams {
        VehicleParams::example_125g()
    }

    #[test]
    fn rejects_bad_values() {
        let good = small_quad();
        assert!(good.validate().is_ok());
        let mut p = good;
        p.mass = f32::NAN;
        assert_eq!(p.validate(), Err(Error::InvalidParameter("mass")));
        let mut p = good;
        p.jz = -1.0;
        assert_eq!(p.validate(), Err(Error::InvalidParameter("jz")));
        let mut p = good;
        p.jz = 1.0; // violates Jx + Jy >= Jz
        assert!(p.validate().is_err());
        let mut p = good;
        p.motor_time_constant = f32::INFINITY;
        assert_eq!(
            p.validate(),
            Err(Error::InvalidParameter("motor_time_constant"))
        );
    }

    #[test]
    fn mixer_signs() {
        let p = small_quad();
        let mx = p.mixer().unwrap();
        // Only the front-right motor (CCW): thrust up, roll left (-), pitch up (+), yaw right (+).
        let w = mx.wrench(&p, &[1.0, 0.0, 0.0, 0.0]);
        assert!(w.thrust > 0.0);
        assert!(w.torque[0] < 0.0 && w.torque[1] > 0.0 && w.torque[2] > 0.0);
        // Equal commands: no torque.
        let w = mx.wrench(&p, &[0.7; 4]);
        assert!((w.thrust - 4.0 * 0.6 * 0.49).abs() < 1e-6);
        for t in w.torque {
            assert!(t.abs() < 1e-7);
        }
        // Plus layout, front motor only: pitch up, no roll.
        let mut pp = p;
        pp.layout = MotorLayout::QuadPlus;
        let mx = pp.mixer().unwrap();
        let w = mx.wrench(&pp, &[0.0, 0.0, 1.0, 0.0]);
        assert!(w.torque[0].abs() < 1e-7 && w.torque[1] > 0.0 && w.torque[2] < 0.0);
    }

    #[test]
    fn allocate_inverts_the_mixer() {
        for layout in [MotorLayout::QuadX, MotorLayout::QuadPlus] {
            let mut p = small_quad();
            p.layout = layout;
            let mx = p.mixer().unwrap();
            let u = [0.61, 0.72, 0.55, 0.68];
            let w = mx.wrench(&p, &u);
            let (back, sat) = mx.allocate(&p, &w);
            assert!(!sat);
            for i in 0..4 {
                assert!(
                    (back[i] - u[i]).abs() < 1e-5,
                    "{layout:?} motor {i}: {} vs {}",
                    back[i],
                    u[i]
                );
            }
        }
    }
}
