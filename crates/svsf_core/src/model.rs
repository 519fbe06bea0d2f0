//! The paper's 12-state quadrotor model (eq. 1-2), re-derived in NED/FRD, discretised with
//! forward Euler at a fixed step `dt`.
//!
//! `x = [P, V, Theta, omega]`:
//!
//! ```text
//! P'     = V
//! V'     = -(C_L/m) s_f b3(Theta) + [0, 0, g] - (c/m) V      b3 = R e3, the body z axis in NED
//! phi'   = p + tan(theta) (sin(phi) q + cos(phi) r)
//! theta' = cos(phi) q - sin(phi) r
//! psi'   = (sin(phi) q + cos(phi) r) / cos(theta)
//! p'     =  J1 q r + (C_L/Jx) s_x - (c_r/Jx) p      J1 = (Jy - Jz)/Jx   (c_r: rotational drag)
//! q'     = -J2 p r + (C_L/Jy) s_y        J2 = (Jx - Jz)/Jy   (the paper writes +J2; see docs/model.md)
//! r'     =  J3 p q + (C_D/Jz) s_z        J3 = (Jx - Jy)/Jz
//! ```
//!
//! with `s = [s_f, s_x, s_y, s_z]` the mixer sums of the squared rotor states
//! ([`crate::params::MixSums`]). The rotor states follow the commands through a first-order lag
//! discretised by backward Euler: `w += a (u - w)`, `a = dt / (tau_m + dt)`.

use crate::params::{MixSums, Mixer, Motors, VehicleParams};
use crate::{Error, Field, State};

/// Smallest |cos(theta)| used in the Euler kinematics; closer to +-90 deg pitch the kinematics
/// are evaluated at this bound and [`Trig::gimbal_clamped`] is set.
pub const MIN_COS_PITCH: f32 = 1.0e-3;

/// Sines and cosines of the Euler angles of one state, computed once per tick and shared by the
/// model, the chattering regressors and the caller.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Trig {
    /// sin(phi)
    pub s_phi: f32,
    /// cos(phi)
    pub c_phi: f32,
    /// sin(theta)
    pub s_theta: f32,
    /// cos(theta) (unclamped)
    pub c_theta: f32,
    /// sin(psi)
    pub s_psi: f32,
    /// cos(psi)
    pub c_psi: f32,
    /// 1 / cos(theta), with |cos(theta)| clamped to [`MIN_COS_PITCH`]
    pub sec_theta: f32,
    /// true when the pitch was within `acos(MIN_COS_PITCH)` of +-90 deg
    pub gimbal_clamped: bool,
}

impl Trig {
    /// Trigonometry of the Euler angles `[phi, theta, psi]` (rad).
    #[inline]
    pub fn of(phi: f32, theta: f32, psi: f32) -> Self {
        let (s_phi, c_phi) = fmath::sin_cos(phi);
        let (s_theta, c_theta) = fmath::sin_cos(theta);
        let (s_psi, c_psi) = fmath::sin_cos(psi);
        let clamped = c_theta.abs() < MIN_COS_PITCH;
        let c = fmath::max(c_theta.abs(), MIN_COS_PITCH).copysign(c_theta);
        Trig {
            s_phi,
            c_phi,
            s_theta,
            c_theta,
            s_psi,
            c_psi,
            sec_theta: 1.0 / c,
            gimbal_clamped: clamped,
        }
    }

    /// Body z axis (down) expressed in NED: the third column of `R`.
    #[inline]
    pub fn body_z_in_world(&self) -> [f32; 3] {
        let sc = self.s_theta * self.c_phi;
        [
            self.c_psi * sc + self.s_psi * self.s_phi,
            self.s_psi * sc - self.c_psi * self.s_phi,
            self.c_theta * self.c_phi,
        ]
    }
}

/// Derived constants of a validated parameter set: the parameter groups of eq. 6.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Groups {
    /// C_L / m, N/kg per unit `s_f` (m/s^2).
    pub cl_over_m: f32,
    /// C_L / Jx, 1/(kg m) ... rad/s^2 per unit `s_x` (m).
    pub cl_over_jx: f32,
    /// C_L / Jy.
    pub cl_over_jy: f32,
    /// C_D / Jz, rad/s^2 per unit `s_z`.
    pub cd_over_jz: f32,
    /// J1 = (Jy - Jz) / Jx.
    pub j1: f32,
    /// J2 = (Jx - Jz) / Jy.
    pub j2: f32,
    /// J3 = (Jx - Jy) / Jz.
    pub j3: f32,
}

impl Groups {
    /// Groups of a parameter set (not validated here).
    pub fn of(p: &VehicleParams) -> Self {
        Groups {
            cl_over_m: p.thrust_coeff / p.mass,
            cl_over_jx: p.thrust_coeff / p.jx,
            cl_over_jy: p.thrust_coeff / p.jy,
            cd_over_jz: p.drag_torque_coeff / p.jz,
            j1: (p.jy - p.jz) / p.jx,
            j2: (p.jx - p.jz) / p.jy,
            j3: (p.jx - p.jy) / p.jz,
        }
    }
}

/// One model step: the next state and the quantities computed on the way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// `x_{k+1} = F(x_k, w_k, dt)`.
    pub x: State,
    /// Trigonometry of the *input* state `x_k`.
    pub trig: Trig,
    /// Mixer sums of the rotor states used.
    pub sums: MixSums,
    /// Model acceleration `V'` at the input state (NED, m/s^2).
    pub accel: [f32; 3],
}

/// The discrete 12-state model with fixed step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    gravity: f32,
    mixer: Mixer,
    groups: Groups,
    drag_over_m: f32,
    // Rotational drag over each inertia, 1/s.
    rot_drag_over_j: [f32; 3],
    motor_alpha: f32,
    dt: f32,
}

impl Model {
    /// Build the model of `params` with time step `dt` (s, finite, in (0, 1]).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn new(params: VehicleParams, dt: f32) -> Result<Self, Error> {
        params.validate()?;
        if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
            return Err(Error::InvalidConfig(Field::Dt));
        }
        Ok(Self::build(&params, dt))
    }

    /// [`Model::new`] of parameters and a step already validated (as [`crate::Svsf::new`]
    /// does, once): no check, no `Result` to copy the model through.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    #[allow(unsafe_code)]
    pub(crate) fn build(params: &VehicleParams, dt: f32) -> Self {
        let mut slot = core::mem::MaybeUninit::uninit();
        Self::build_at(&mut slot, params, dt);
        // SAFETY: `build_at` wrote every field.
        unsafe { slot.assume_init() }
    }

    /// [`Model::build`] written into `slot` in place (the mixer too): no copy on the stack.
    #[cfg_attr(
        all(target_os = "none", imuguard_size_setup),
        optimize(size),
        inline(never)
    )] // set-up, not the 1 kHz path; its own frame
    #[allow(unsafe_code)]
    pub(crate) fn build_at(
        slot: &mut core::mem::MaybeUninit<Self>,
        params: &VehicleParams,
        dt: f32,
    ) {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written (a field added must be added here: the tests build
        // the estimator over two byte patterns and compare).
        unsafe {
            core::ptr::addr_of_mut!((*p).gravity).write(params.gravity);
            Mixer::init_at(&mut *core::ptr::addr_of_mut!((*p).mixer).cast(), params);
            core::ptr::addr_of_mut!((*p).groups).write(Groups::of(params));
            core::ptr::addr_of_mut!((*p).drag_over_m).write(params.linear_drag / params.mass);
            core::ptr::addr_of_mut!((*p).rot_drag_over_j).write([
                params.rotational_drag / params.jx,
                params.rotational_drag / params.jy,
                params.rotational_drag / params.jz,
            ]);
            core::ptr::addr_of_mut!((*p).motor_alpha).write(dt / (params.motor_time_constant + dt));
            core::ptr::addr_of_mut!((*p).dt).write(dt);
        }
    }

    /// Gravitational acceleration, m/s^2.
    pub fn gravity(&self) -> f32 {
        self.gravity
    }

    /// The parameter groups of eq. 6.
    pub fn groups(&self) -> &Groups {
        &self.groups
    }

    /// The mixer.
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// Time step, s.
    pub fn dt(&self) -> f32 {
        self.dt
    }

    /// Advance the rotor states `w` one step towards the commands `u` (both normalised).
    #[inline]
    pub fn motor_step(&self, w: &mut Motors, u: &Motors) {
        self.motor_step_dt(w, u, self.dt);
    }

    /// [`Model::motor_step`] over a step of `dt` s (finite, > 0): the lag's factor
    /// `dt / (tau_m + dt)`, the model's own at its step (no division then).
    #[inline]
    pub fn motor_step_dt(&self, w: &mut Motors, u: &Motors, dt: f32) {
        let alpha = if dt == self.dt {
            self.motor_alpha
        } else {
            // (The time constant from the step's factor, `tau = dt0 (1 - a0) / a0`: not
            // stored, the guard's state is at its storage's size.)
            let a0 = self.motor_alpha;
            dt / (self.dt * (1.0 - a0) / a0 + dt)
        };
        for (wi, ui) in w.iter_mut().zip(u.iter()).take(self.mixer.count()) {
            *wi += alpha * (*ui - *wi);
        }
    }

    /// The attitude and rate part of [`Model::predict`] (entries 6..12 of its state, the same
    /// arithmetic, bit for bit) without the position and velocity part or the yaw
    /// trigonometry: `[phi, theta, psi, p, q, r]` one step on. For the recovery observer.
    #[inline]
    pub fn predict_attitude(&self, att: &[f32; 6], w: &Motors) -> [f32; 6] {
        self.predict_attitude_dt(att, w, self.dt)
    }

    /// [`Model::predict_attitude`] over a step of `dt` s.
    #[inline]
    pub fn predict_attitude_dt(&self, att: &[f32; 6], w: &Motors, dt: f32) -> [f32; 6] {
        let (s_phi, c_phi) = fmath::sin_cos(att[0]);
        let (s_theta, c_theta) = fmath::sin_cos(att[1]);
        let c = fmath::max(c_theta.abs(), MIN_COS_PITCH).copysign(c_theta);
        let sec_theta = 1.0 / c;
        let sums = self.mixer.sums(w);
        let g = &self.groups;
        let (p, q, r) = (att[3], att[4], att[5]);
        let a = s_phi * q + c_phi * r;
        let d = &self.rot_drag_over_j;
        [
            att[0] + dt * (p + s_theta * sec_theta * a),
            att[1] + dt * (c_phi * q - s_phi * r),
            fmath::wrap_pi(att[2] + dt * sec_theta * a),
            p + dt * (g.j1 * q * r + g.cl_over_jx * sums[1] - d[0] * p),
            q + dt * (-g.j2 * p * r + g.cl_over_jy * sums[2] - d[1] * q),
            r + dt * (g.j3 * p * q + g.cd_over_jz * sums[3] - d[2] * r),
        ]
    }

    /// `F(x, w, dt)`: one forward-Euler step of the model with rotor states `w`.
    #[inline]
    pub fn predict(&self, x: &State, w: &Motors) -> Prediction {
        self.predict_dt(x, w, self.dt)
    }

    /// [`Model::predict`] over a step of `dt` s (the tick the timestamps give).
    #[inline]
    pub fn predict_dt(&self, x: &State, w: &Motors, dt: f32) -> Prediction {
        let trig = Trig::of(x[6], x[7], x[8]);
        let sums = self.mixer.sums(w);
        let g = &self.groups;
        let (p, q, r) = (x[9], x[10], x[11]);
        let b3 = trig.body_z_in_world();
        let a_thrust = -g.cl_over_m * sums[0];
        let mut n = *x;
        // Position and velocity.
        let mut accel = [0.0f32; 3];
        for i in 0..3 {
            accel[i] = a_thrust * b3[i] - self.drag_over_m * x[3 + i];
        }
        accel[2] += self.gravity;
        for i in 0..3 {
            n[i] = x[i] + dt * x[3 + i];
            n[3 + i] = x[3 + i] + dt * accel[i];
        }
        // Euler kinematics.
        let a = trig.s_phi * q + trig.c_phi * r;
        n[6] = x[6] + dt * (p + trig.s_theta * trig.sec_theta * a);
        n[7] = x[7] + dt * (trig.c_phi * q - trig.s_phi * r);
        n[8] = fmath::wrap_pi(x[8] + dt * trig.sec_theta * a);
        // Rigid-body rates.
        let d = &self.rot_drag_over_j;
        n[9] = p + dt * (g.j1 * q * r + g.cl_over_jx * sums[1] - d[0] * p);
        n[10] = q + dt * (-g.j2 * p * r + g.cl_over_jy * sums[2] - d[1] * q);
        n[11] = r + dt * (g.j3 * p * q + g.cd_over_jz * sums[3] - d[2] * r);
        Prediction {
            x: n,
            trig,
            sums,
            accel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> VehicleParams {
        VehicleParams {
            motor_time_constant: 0.0,
            ..VehicleParams::example_125g()
        }
    }

    #[test]
    fn hover_is_an_equilibrium() {
        let p = quad();
        let m = Model::new(p, 1e-3).unwrap();
        let u = p.hover_command();
        let x = State::zeros();
        let pr = m.predict(&x, &[u; 8]);
        for i in 0..12 {
            assert!(pr.x[i].abs() < 1e-5, "state {i} moved: {}", pr.x[i]);
        }
    }

    #[test]
    fn thrust_tilts_the_right_way() {
        // Nose down (negative pitch) with hover thrust accelerates north (+x).
        let p = quad();
        let m = Model::new(p, 1e-3).unwrap();
        let mut x = State::zeros();
        x[7] = -0.2;
        let pr = m.predict(&x, &[p.hover_command(); 8]);
        assert!(pr.x[3] > 0.0);
        // Right wing down (positive roll) accelerates east (+y).
        let mut x = State::zeros();
        x[6] = 0.2;
        let pr = m.predict(&x, &[p.hover_command(); 8]);
        assert!(pr.x[4] > 0.0);
        // Front motors harder: positive pitch acceleration.
        let pr = m.predict(&State::zeros(), &[0.8, 0.7, 0.8, 0.7, 0.0, 0.0, 0.0, 0.0]);
        assert!(pr.x[10] > 0.0);
    }

    #[test]
    fn rejects_bad_dt() {
        assert_eq!(
            Model::new(quad(), 0.0).unwrap_err(),
            Error::InvalidConfig(Field::Dt)
        );
        assert_eq!(
            Model::new(quad(), f32::NAN).unwrap_err(),
            Error::InvalidConfig(Field::Dt)
        );
    }

    #[test]
    fn gimbal_lock_is_clamped_not_infinite() {
        let m = Model::new(quad(), 1e-3).unwrap();
        let mut x = State::zeros();
        x[7] = core::f32::consts::FRAC_PI_2;
        x[10] = 1.0;
        x[11] = 1.0;
        let pr = m.predict(&x, &[0.5; 8]);
        assert!(pr.trig.gimbal_clamped);
        assert!(pr.x.iter().all(|v| v.is_finite()));
    }
}

#[cfg(test)]
mod predict_attitude_tests {
    use super::*;

    #[test]
    fn predict_attitude_is_the_attitude_part_of_predict_bit_for_bit() {
        let m = Model::new(VehicleParams::example_125g(), 1e-3).unwrap();
        let mut x = State::zeros();
        for k in 0..2000u32 {
            let t = k as f32 * 1e-3;
            x[6] = 0.6 * (3.1 * t).sin();
            x[7] = 1.5 * (1.7 * t).cos(); // up to near the gimbal clamp
            x[8] = 3.0 * (0.9 * t).sin();
            x[9] = 2.0 * (5.0 * t).sin();
            x[10] = -(4.0 * t).cos();
            x[11] = 0.5;
            let w = [
                0.6,
                0.55 + 0.1 * (t * 9.0).sin(),
                0.62,
                0.58,
                0.0,
                0.0,
                0.0,
                0.0,
            ];
            let full = m.predict(&x, &w).x;
            let att = [x[6], x[7], x[8], x[9], x[10], x[11]];
            let part = m.predict_attitude(&att, &w);
            for i in 0..6 {
                assert_eq!(part[i].to_bits(), full[6 + i].to_bits(), "k {k} i {i}");
            }
        }
    }
}

#[cfg(test)]
mod step_tests {
    use super::*;

    /// At the model's step the `_dt` forms are the plain ones bit for bit; over another step
    /// the motion scales with it (forward Euler: linear in the step), and the motor lag's
    /// factor is `dt / (tau + dt)`.
    #[test]
    fn a_step_of_another_length_scales_the_motion_and_the_lag() {
        let p = VehicleParams::example_125g();
        let m = Model::new(p, 1e-3).unwrap();
        let mut x = State::zeros();
        x[3] = 1.0; // north at 1 m/s
        x[9] = 0.3; // rolling
        let w = [0.6; 8];
        assert_eq!(m.predict_dt(&x, &w, 1e-3), m.predict(&x, &w));
        let (one, two) = (m.predict_dt(&x, &w, 1e-3).x, m.predict_dt(&x, &w, 2e-3).x);
        assert!(((two[0] - x[0]) - 2.0 * (one[0] - x[0])).abs() < 1e-7);
        assert!(((two[6] - x[6]) - 2.0 * (one[6] - x[6])).abs() < 1e-7);
        let (mut a, mut b) = ([0.0f32; 8], [0.0f32; 8]);
        m.motor_step(&mut a, &[1.0; 8]);
        m.motor_step_dt(&mut b, &[1.0; 8], 1e-3);
        assert_eq!(a, b);
        m.motor_step_dt(&mut b, &[1.0; 8], 1e-3);
        let mut c = [0.0f32; 8];
        m.motor_step_dt(&mut c, &[1.0; 8], 4e-3);
        let tau = p.motor_time_constant;
        assert!((c[0] - 4e-3 / (tau + 4e-3)).abs() < 1e-6, "{}", c[0]);
        assert!(c[0] > b[0], "four ticks' lag is further on than two");
    }
}
