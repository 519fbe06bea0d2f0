//! Vehicle parameters and the motor mixer (up to [`MAX_ROTORS`] motor commands -> thrust and
//! body torques).
//!
//! Conventions: body FRD, rotor thrust along body `-z`; motor command `u_i` in `[0, 1]`;
//! motor thrust `C_L c_i u_i^2` (N), motor drag torque `C_D k_i u_i^2` (N m), with `c_i`, `k_i`
//! the rotor's coefficients relative to the vehicle's (1 for the built-in layouts).

use crate::{Error, Field};

/// Most rotors a vehicle may have (the size of every motor array in the core, the C ABI and
/// the Python rows; entries past [`VehicleParams::rotor_count`] are ignored).
pub const MAX_ROTORS: usize = 8;

/// One value per motor, PX4 order; entries past the vehicle's rotor count are ignored.
pub type Motors = [f32; MAX_ROTORS];

/// Motor geometry and spin directions, numbered as PX4 numbers them (its mixer geometry files
/// `quad_x`, `quad_plus`, `hexa_x`, `hexa_plus`, `octa_x`, `octa_plus`; the motor a PX4 log
/// calls motor 1 is entry 0 here).
///
/// Positions are in the body frame (FRD) at distance `arm_length` from the centre of mass;
/// "CCW" is counter-clockwise seen from above. A CCW rotor's reaction torque on the body is
/// `+C_D u^2` about body `z` (down), i.e. it yaws the nose to the right. Angles below are
/// clockwise from forward, seen from above.
///
/// | layout | motors 1..n: angle (deg), spin |
/// |---|---|
/// | `QuadX` | 45 CCW, 225 CCW, 315 CW, 135 CW |
/// | `QuadPlus` | 90 CCW, 270 CCW, 0 CW, 180 CW |
/// | `HexaX` | 90 CW, 270 CCW, 330 CW, 150 CCW, 30 CCW, 210 CW |
/// | `HexaPlus` | 0 CW, 180 CCW, 240 CW, 60 CCW, 300 CCW, 120 CW |
/// | `OctoX` | 22.5 CW, 202.5 CW, 67.5 CCW, 157.5 CCW, 337.5 CCW, 247.5 CCW, 292.5 CW, 112.5 CW |
/// | `OctoPlus` | 0 CW, 180 CW, 45 CCW, 135 CCW, 315 CCW, 225 CCW, 270 CW, 90 CW |
/// | `Custom` | [`VehicleParams::custom`], positions in m |
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum MotorLayout {
    /// Quad X (arms at +-45 deg and +-135 deg from forward).
    #[default]
    QuadX = 0,
    /// Quad + (arms forward, right, rear, left).
    QuadPlus = 1,
    /// Hexa X (arms at 30, 90, 150, ... deg: none forward).
    HexaX = 2,
    /// Hexa + (an arm forward).
    HexaPlus = 3,
    /// Octo X (arms at 22.5 + 45 k deg).
    OctoX = 4,
    /// Octo + (an arm forward).
    OctoPlus = 5,
    /// The rotor table [`VehicleParams::custom`].
    Custom = 6,
}

/// One rotor of a custom layout: where it is, which way it spins, and its coefficients
/// relative to the vehicle's `thrust_coeff` and `drag_torque_coeff` (as PX4's `CA_ROTORn_PX`,
/// `_PY`, `_CT`, `_KM`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Rotor {
    /// Position forward of the centre of mass, m (body x).
    pub x: f32,
    /// Position right of the centre of mass, m (body y).
    pub y: f32,
    /// +1 counter-clockwise seen from above, -1 clockwise.
    pub spin: f32,
    /// Thrust at `u = 1` over the vehicle's `thrust_coeff` (1 for identical rotors).
    pub thrust_scale: f32,
    /// Reaction torque at `u = 1` over the vehicle's `drag_torque_coeff` (1 for identical rotors).
    pub torque_scale: f32,
}

/// A rotor table: `count` rotors in motor order (entries past it are ignored).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Rotors {
    /// Number of rotors, 3 to [`MAX_ROTORS`].
    pub count: u8,
    /// The rotors.
    pub rotor: [Rotor; MAX_ROTORS],
}

impl MotorLayout {
    /// Number of rotors of a built-in layout (the custom table's own count for `Custom`, read
    /// through [`VehicleParams::rotor_count`]).
    pub fn count(self) -> usize {
        match self {
            MotorLayout::QuadX | MotorLayout::QuadPlus => 4,
            MotorLayout::HexaX | MotorLayout::HexaPlus => 6,
            MotorLayout::OctoX | MotorLayout::OctoPlus => 8,
            MotorLayout::Custom => 0,
        }
    }

    /// Body-frame arm directions `(x, y)` (unit length, FRD) and spin signs (+1 CCW, -1 CW),
    /// in motor order, of a built-in layout (zeros past its count, and for `Custom`).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn geometry(self) -> ([(f32, f32); MAX_ROTORS], Motors) {
        let mut pos = [(0.0f32, 0.0f32); MAX_ROTORS];
        let mut spin = [0.0f32; MAX_ROTORS];
        for (i, (p, sp)) in pos.iter_mut().zip(spin.iter_mut()).enumerate() {
            (*p, *sp) = self.arm(i);
        }
        (pos, spin)
    }

    /// Motor `i`'s arm direction and spin sign of [`MotorLayout::geometry`] (zeros past the
    /// count, and for `Custom`), without the table (the set-up's stack).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn arm(self, i: usize) -> ((f32, f32), f32) {
        // Compact (the set-up's flash): a coordinate is a signed index into `VALUES` (the
        // sign its own; 0 is 0), a rotor `(x, y, spin)`; decoded to the same f32 constants.
        const S: f32 = core::f32::consts::FRAC_1_SQRT_2; // cos 45 deg
        const H: f32 = 0.866_025_4; // cos 30 deg
        const C: f32 = 0.923_879_5; // cos 22.5 deg
        const N: f32 = 0.382_683_43; // sin 22.5 deg
        static VALUES: [f32; 7] = [0.0, 1.0, 0.5, S, H, C, N];
        const QUAD_X: [[i8; 3]; 4] = [[3, 3, 1], [-3, -3, 1], [3, -3, -1], [-3, 3, -1]];
        const QUAD_PLUS: [[i8; 3]; 4] = [[0, 1, 1], [0, -1, 1], [1, 0, -1], [-1, 0, -1]];
        const HEXA_X: [[i8; 3]; 6] = [
            [0, 1, -1],
            [0, -1, 1],
            [4, -2, -1],
            [-4, 2, 1],
            [4, 2, 1],
            [-4, -2, -1],
        ];
        const HEXA_PLUS: [[i8; 3]; 6] = [
            [1, 0, -1],
            [-1, 0, 1],
            [-2, -4, -1],
            [2, 4, 1],
            [2, -4, 1],
            [-2, 4, -1],
        ];
        const OCTO_X: [[i8; 3]; 8] = [
            [5, 6, -1],
            [-5, -6, -1],
            [6, 5, 1],
            [-5, 6, 1],
            [5, -6, 1],
            [-6, -5, 1],
            [6, -5, -1],
            [-6, 5, -1],
        ];
        const OCTO_PLUS: [[i8; 3]; 8] = [
            [1, 0, -1],
            [-1, 0, -1],
            [3, 3, 1],
            [-3, 3, 1],
            [3, -3, 1],
            [-3, -3, 1],
            [0, -1, -1],
            [0, 1, -1],
        ];
        static TABLES: [&[[i8; 3]]; 7] = [
            &QUAD_X,
            &QUAD_PLUS,
            &HEXA_X,
            &HEXA_PLUS,
            &OCTO_X,
            &OCTO_PLUS,
            &[],
        ];
        let table = match self {
            MotorLayout::QuadX => TABLES[0],
            MotorLayout::QuadPlus => TABLES[1],
            MotorLayout::HexaX => TABLES[2],
            MotorLayout::HexaPlus => TABLES[3],
            MotorLayout::OctoX => TABLES[4],
            MotorLayout::OctoPlus => TABLES[5],
            MotorLayout::Custom => TABLES[6],
        };
        let value = |c: i8| {
            let v = VALUES
                .get(c.unsigned_abs() as usize)
                .copied()
                .unwrap_or(0.0);
            if c < 0 {
                -v
            } else {
                v
            }
        };
        match table.get(i) {
            Some(r) => ((value(r[0]), value(r[1])), r[2] as f32),
            None => ((0.0, 0.0), 0.0),
        }
    }
}

/// Physical parameters of a multirotor, SI units.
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
    /// Distance from each motor to the centre of mass `d`, m (of the built-in layouts; a
    /// custom table gives each rotor's position itself).
    pub arm_length: f32,
    /// Thrust coefficient `C_L`: one motor's thrust at full command `u = 1`, N (of a custom
    /// rotor: times its `thrust_scale`).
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
    /// The rotor table of [`MotorLayout::Custom`] (ignored by the built-in layouts).
    pub custom: Rotors,
}

/// `v` finite and above 0, or the error naming the field.
#[inline(never)]
fn positive(v: f32, name: Field) -> Result<(), Error> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter(name))
    }
}

/// `v` finite and at least 0, or the error naming the field.
#[inline(never)]
fn non_negative(v: f32, name: Field) -> Result<(), Error> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter(name))
    }
}

impl VehicleParams {
    /// Check every field: finite, and physically meaningful.
    ///
    /// Masses, inertias, arm length, coefficients and gravity must be positive; the motor time
    /// constant and linear drag must be non-negative; the inertia must satisfy the triangle
    /// inequalities of a rigid body (`Jx + Jy >= Jz`, etc., with 1 % slack for rounding).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn validate(&self) -> Result<(), Error> {
        // (One out-of-line check per field: the loops over (name, value) pairs were unrolled
        // into 0.6 KB of the Cortex-M4F set-up code.)
        positive(self.mass, Field::Mass)?;
        positive(self.jx, Field::Jx)?;
        positive(self.jy, Field::Jy)?;
        positive(self.jz, Field::Jz)?;
        positive(self.arm_length, Field::ArmLength)?;
        positive(self.thrust_coeff, Field::ThrustCoeff)?;
        positive(self.drag_torque_coeff, Field::DragTorqueCoeff)?;
        positive(self.gravity, Field::Gravity)?;
        non_negative(self.motor_time_constant, Field::MotorTimeConstant)?;
        non_negative(self.linear_drag, Field::LinearDrag)?;
        non_negative(self.rotational_drag, Field::RotationalDrag)?;
        let slack = 1.01;
        if (self.jx + self.jy) * slack < self.jz
            || (self.jy + self.jz) * slack < self.jx
            || (self.jx + self.jz) * slack < self.jy
        {
            return Err(Error::InvalidParameter(Field::Inertia));
        }
        if self.layout == MotorLayout::Custom {
            let n = self.custom.count as usize;
            if !(3..=MAX_ROTORS).contains(&n) {
                return Err(Error::InvalidParameter(Field::CustomCount));
            }
            for r in self.custom.rotor.iter().take(n) {
                if !(r.x.is_finite() && r.y.is_finite()) {
                    return Err(Error::InvalidParameter(Field::CustomRotorPosition));
                }
                if r.spin != 1.0 && r.spin != -1.0 {
                    return Err(Error::InvalidParameter(Field::CustomRotorSpin));
                }
                positive(r.thrust_scale, Field::CustomRotorThrustScale)?;
                non_negative(r.torque_scale, Field::CustomRotorTorqueScale)?;
            }
        }
        Ok(())
    }

    /// Number of rotors (4, 6, 8 for the built-in layouts; the table's count for a custom one).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn rotor_count(&self) -> usize {
        match self.layout {
            MotorLayout::Custom => (self.custom.count as usize).min(MAX_ROTORS),
            l => l.count(),
        }
    }

    /// Rotor `i` of [`VehicleParams::rotors`] (a rotor of zeros past the count).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn rotor(&self, i: usize) -> Rotor {
        let none = Rotor {
            x: 0.0,
            y: 0.0,
            spin: 0.0,
            thrust_scale: 0.0,
            torque_scale: 0.0,
        };
        if i >= self.rotor_count() {
            return none;
        }
        if self.layout == MotorLayout::Custom {
            return self.custom.rotor.get(i).copied().unwrap_or(none);
        }
        let ((x, y), spin) = self.layout.arm(i);
        Rotor {
            x: x * self.arm_length,
            y: y * self.arm_length,
            spin,
            thrust_scale: 1.0,
            torque_scale: 1.0,
        }
    }

    /// The rotor table of this vehicle, positions in m: a built-in layout at `arm_length`
    /// with unit coefficients, or the custom table.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn rotors(&self) -> Rotors {
        if self.layout == MotorLayout::Custom {
            return self.custom;
        }
        let (dirs, spin) = self.layout.geometry();
        let mut t = Rotors {
            count: self.layout.count() as u8,
            ..Rotors::default()
        };
        for ((r, d), s) in t
            .rotor
            .iter_mut()
            .zip(dirs.iter())
            .zip(spin.iter())
            .take(self.layout.count())
        {
            *r = Rotor {
                x: d.0 * self.arm_length,
                y: d.1 * self.arm_length,
                spin: *s,
                thrust_scale: 1.0,
                torque_scale: 1.0,
            };
        }
        t
    }

    /// The mixer of this vehicle: a validated, precomputed map from `u^2` to thrust and torques.
    pub fn mixer(&self) -> Result<Mixer, Error> {
        self.validate()?;
        Ok(Mixer::new(&self.rotors()))
    }

    /// Nominal hover command `u` of each motor (all equal), in `[0, 1]` when the vehicle can
    /// hover, larger than 1 when it cannot.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn hover_command(&self) -> f32 {
        // The rotors' thrust scales summed (each 1 in a built-in layout).
        let scale = match self.layout {
            MotorLayout::Custom => self
                .custom
                .rotor
                .iter()
                .take(self.rotor_count())
                .map(|r| r.thrust_scale)
                .sum(),
            l => l.count() as f32,
        };
        fmath::sqrt(self.mass * self.gravity / (scale.max(1.0e-6) * self.thrust_coeff))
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

/// Precomputed mixing matrix by columns: motor `i`'s contribution to the four sums per unit
/// `u_i^2`, `[c_i, -y_i c_i, x_i c_i, sigma_i k_i]` (columns past the rotor count are zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    cols: [[f32; 4]; MAX_ROTORS],
    n: u8,
}

impl Mixer {
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub(crate) fn new(t: &Rotors) -> Self {
        let n = (t.count as usize).min(MAX_ROTORS);
        let mut cols = [[0.0f32; 4]; MAX_ROTORS];
        for (col, r) in cols.iter_mut().zip(t.rotor.iter()).take(n) {
            *col = Self::column_of(r);
        }
        Mixer { cols, n: n as u8 }
    }

    /// Rotor `r`'s column: r x F with F = [0, 0, -f], so tau_x = -y f, tau_y = x f.
    #[inline(always)]
    fn column_of(r: &Rotor) -> [f32; 4] {
        [
            r.thrust_scale,
            -r.y * r.thrust_scale,
            r.x * r.thrust_scale,
            r.spin * r.torque_scale,
        ]
    }

    /// The mixer of `params` (`Mixer::new(&params.rotors())`) written into `slot` in place,
    /// one rotor at a time: neither the rotor table nor the mixer is copied on the stack (the
    /// firmware's set-up has a stack budget).
    #[cfg_attr(
        all(target_os = "none", imuguard_size_setup),
        optimize(size),
        inline(never)
    )] // set-up, not the 1 kHz path; its own frame
    #[allow(unsafe_code)]
    pub(crate) fn init_at(slot: &mut core::mem::MaybeUninit<Self>, params: &VehicleParams) {
        let n = params.rotor_count().min(MAX_ROTORS);
        let p = slot.as_mut_ptr();
        // SAFETY: every column (within MAX_ROTORS) and the count are written.
        unsafe {
            let cols = core::ptr::addr_of_mut!((*p).cols).cast::<[f32; 4]>();
            for i in 0..MAX_ROTORS {
                let col = if i < n {
                    Self::column_of(&params.rotor(i))
                } else {
                    [0.0; 4]
                };
                cols.add(i).write(col);
            }
            core::ptr::addr_of_mut!((*p).n).write(n as u8);
        }
    }

    /// Number of rotors.
    #[inline]
    pub fn count(&self) -> usize {
        self.n as usize
    }

    /// Motor `i`'s column `[c_i, -y_i c_i, x_i c_i, sigma_i k_i]` (zeros past the count).
    #[inline]
    pub fn column(&self, i: usize) -> [f32; 4] {
        self.cols.get(i).copied().unwrap_or([0.0; 4])
    }

    /// Mixer sums of the squared (normalised) rotor states `w` (see [`MixSums`]).
    #[inline(always)] // (the 1 kHz path: the estimator's and the recovery's predictions)
    pub fn sums(&self, w: &Motors) -> MixSums {
        // Column form (sum of columns scaled by w_i^2), four motors at a time: independent
        // lanes, which the compiler turns into a few SIMD multiply-adds. Written out: the loop
        // form is not unrolled at opt-level "s" (the embedded build). A quadrotor pays for its
        // four columns only.
        let c = &self.cols;
        let q = [w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3]];
        let row = |r: usize| c[0][r] * q[0] + c[1][r] * q[1] + c[2][r] * q[2] + c[3][r] * q[3];
        let mut s = [row(0), row(1), row(2), row(3)];
        if self.n > 4 {
            let q = [w[4] * w[4], w[5] * w[5], w[6] * w[6], w[7] * w[7]];
            let row = |r: usize| c[4][r] * q[0] + c[5][r] * q[1] + c[6][r] * q[2] + c[7][r] * q[3];
            s = [s[0] + row(0), s[1] + row(1), s[2] + row(2), s[3] + row(3)];
        }
        s
    }

    /// Motor commands that produce `wrench` (the least-norm inverse of the mixer in `u^2`,
    /// `M^T (M M^T)^-1`), clamped to `[0, 1]`; the flag is true when any command saturated
    /// (or the layout cannot produce the wrench at all: zeros are returned).
    pub fn allocate(&self, p: &VehicleParams, wrench: &Wrench) -> (Motors, bool) {
        let s = [
            wrench.thrust / p.thrust_coeff,
            wrench.torque[0] / p.thrust_coeff,
            wrench.torque[1] / p.thrust_coeff,
            wrench.torque[2] / p.drag_torque_coeff,
        ];
        let n = self.count();
        // M M^T (4 x 4, symmetric) and the solution y of M M^T y = s, by Gauss-Jordan with
        // partial pivoting (set-up and simulation, not the 1 kHz path).
        let mut a = [[0.0f32; 5]; 4];
        for (r, row) in a.iter_mut().enumerate() {
            for c in 0..4 {
                row[c] = self.cols[..n].iter().map(|col| col[r] * col[c]).sum();
            }
            row[4] = s[r];
        }
        let mut u = [0.0f32; MAX_ROTORS];
        for k in 0..4 {
            let pivot = (k..4)
                .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
                .unwrap_or(k);
            a.swap(k, pivot);
            let d = a[k][k];
            if d.abs() <= 1.0e-12 || d.is_nan() {
                return (u, true);
            }
            for x in a[k].iter_mut() {
                *x /= d;
            }
            let p = a[k];
            for (i, row) in a.iter_mut().enumerate() {
                if i != k {
                    let f = row[k];
                    for (x, pk) in row.iter_mut().zip(p.iter()) {
                        *x -= f * pk;
                    }
                }
            }
        }
        let y = [a[0][4], a[1][4], a[2][4], a[3][4]];
        let mut saturated = false;
        for (ui, col) in u.iter_mut().zip(self.cols.iter()).take(n) {
            let sq = col[0] * y[0] + col[1] * y[1] + col[2] * y[2] + col[3] * y[3];
            if !(0.0..=1.0).contains(&sq) {
                saturated = true;
            }
            *ui = fmath::sqrt(if sq.is_finite() {
                sq.clamp(0.0, 1.0)
            } else {
                0.0
            });
        }
        (u, saturated)
    }

    /// Thrust and torques for rotor states `w` (normalised commands, `[0, 1]`).
    #[inline]
    pub fn wrench(&self, p: &VehicleParams, w: &Motors) -> Wrench {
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
        assert_eq!(p.validate(), Err(Error::InvalidParameter(Field::Mass)));
        let mut p = good;
        p.jz = -1.0;
        assert_eq!(p.validate(), Err(Error::InvalidParameter(Field::Jz)));
        let mut p = good;
        p.jz = 1.0; // violates Jx + Jy >= Jz
        assert!(p.validate().is_err());
        let mut p = good;
        p.motor_time_constant = f32::INFINITY;
        assert_eq!(
            p.validate(),
            Err(Error::InvalidParameter(Field::MotorTimeConstant))
        );
    }

    #[test]
    fn mixer_signs() {
        let p = small_quad();
        let mx = p.mixer().unwrap();
        // Only the front-right motor (CCW): thrust up, roll left (-), pitch up (+), yaw right (+).
        let w = mx.wrench(&p, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(w.thrust > 0.0);
        assert!(w.torque[0] < 0.0 && w.torque[1] > 0.0 && w.torque[2] > 0.0);
        // Equal commands: no torque.
        let w = mx.wrench(&p, &[0.7; 8]);
        assert!((w.thrust - 4.0 * 0.6 * 0.49).abs() < 1e-6);
        for t in w.torque {
            assert!(t.abs() < 1e-7);
        }
        // Plus layout, front motor only: pitch up, no roll.
        let mut pp = p;
        pp.layout = MotorLayout::QuadPlus;
        let mx = pp.mixer().unwrap();
        let w = mx.wrench(&pp, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(w.torque[0].abs() < 1e-7 && w.torque[1] > 0.0 && w.torque[2] < 0.0);
    }

    const ALL: [MotorLayout; 6] = [
        MotorLayout::QuadX,
        MotorLayout::QuadPlus,
        MotorLayout::HexaX,
        MotorLayout::HexaPlus,
        MotorLayout::OctoX,
        MotorLayout::OctoPlus,
    ];

    #[test]
    fn allocate_inverts_the_mixer() {
        for layout in ALL {
            let mut p = small_quad();
            p.layout = layout;
            let mx = p.mixer().unwrap();
            let mut u = [0.0f32; MAX_ROTORS];
            for (i, v) in u.iter_mut().enumerate().take(layout.count()) {
                *v = 0.6 + 0.01 * i as f32;
            }
            let w = mx.wrench(&p, &u);
            let (back, sat) = mx.allocate(&p, &w);
            assert!(!sat);
            // The least-norm inverse gives back a command set with the same wrench (on a
            // hexa or octo not the same commands: the mixer has a null space).
            let w2 = mx.wrench(&p, &back);
            assert!((w2.thrust - w.thrust).abs() < 1e-5 * w.thrust, "{layout:?}");
            for k in 0..3 {
                assert!((w2.torque[k] - w.torque[k]).abs() < 1e-6, "{layout:?} {k}");
            }
            if layout.count() == 4 {
                for i in 0..4 {
                    assert!((back[i] - u[i]).abs() < 1e-5, "{layout:?} motor {i}");
                }
            }
            assert!(back[layout.count()..].iter().all(|v| *v == 0.0));
        }
    }

    #[test]
    fn every_layout_is_balanced_with_px4_signs() {
        // Hover: all motors equal give no torque; half the rotors spin each way; each rotor
        // sits at arm_length; the motor-1 column of each layout has PX4's signs.
        let first = [
            // (roll, pitch, yaw) signs of motor 1 alone (+ = right roll, nose up, yaw right).
            (MotorLayout::QuadX, (-1, 1, 1)),    // front right, CCW
            (MotorLayout::QuadPlus, (-1, 0, 1)), // right, CCW
            (MotorLayout::HexaX, (-1, 0, -1)),   // right, CW
            (MotorLayout::HexaPlus, (0, 1, -1)), // front, CW
            (MotorLayout::OctoX, (-1, 1, -1)),   // front right (22.5 deg), CW
            (MotorLayout::OctoPlus, (0, 1, -1)), // front, CW
        ];
        let sign = |v: f32| {
            if v.abs() < 1e-6 {
                0
            } else if v > 0.0 {
                1
            } else {
                -1
            }
        };
        for (layout, want) in first {
            let mut p = small_quad();
            p.layout = layout;
            let mx = p.mixer().unwrap();
            let n = layout.count();
            assert_eq!(mx.count(), n);
            assert_eq!(p.rotor_count(), n);
            let w = mx.wrench(&p, &[0.7; MAX_ROTORS]);
            assert!(
                (w.thrust - n as f32 * 0.6 * 0.49).abs() < 1e-5,
                "{layout:?}"
            );
            for t in w.torque {
                assert!(t.abs() < 1e-7, "{layout:?}: {t}");
            }
            let (dirs, spin) = layout.geometry();
            assert_eq!(spin.iter().filter(|s| **s > 0.0).count(), n / 2);
            for d in &dirs[..n] {
                assert!((d.0 * d.0 + d.1 * d.1 - 1.0).abs() < 1e-6);
            }
            let mut one = [0.0; MAX_ROTORS];
            one[0] = 1.0;
            let w = mx.wrench(&p, &one);
            let got = (sign(w.torque[0]), sign(w.torque[1]), sign(w.torque[2]));
            assert_eq!(got, want, "{layout:?}");
            let h = p.hover_command();
            assert!((h * h * 0.6 * n as f32 - p.mass * p.gravity).abs() < 1e-4);
        }
    }

    #[test]
    fn custom_table_is_checked_and_used() {
        let mut p = small_quad();
        p.layout = MotorLayout::Custom;
        assert_eq!(
            p.validate(),
            Err(Error::InvalidParameter(Field::CustomCount))
        );
        // The quad X as a table, in m, with motor 1 given half the thrust.
        let mut q = small_quad();
        q.layout = MotorLayout::QuadX;
        p.custom = q.rotors();
        p.custom.rotor[0].thrust_scale = 0.5;
        assert!(p.validate().is_ok());
        let mx = p.mixer().unwrap();
        let full = q.mixer().unwrap();
        let u = [0.5; MAX_ROTORS];
        let (a, b) = (mx.wrench(&p, &u), full.wrench(&q, &u));
        assert!((b.thrust - a.thrust - 0.5 * 0.6 * 0.25).abs() < 1e-6);
        let mut bad = p;
        bad.custom.rotor[1].spin = 0.5;
        assert_eq!(
            bad.validate(),
            Err(Error::InvalidParameter(Field::CustomRotorSpin))
        );
        let mut bad = p;
        bad.custom.rotor[2].x = f32::NAN;
        assert!(bad.validate().is_err());
    }
}
