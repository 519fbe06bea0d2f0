//! # quadsim: truth dynamics of the imuguard simulator
//!
//! Float64 rigid-body quadrotor, integrated with classic RK4 at a fixed step (1 ms in the
//! simulator). This is the *truth*, not the estimator's model: attitude is a unit quaternion
//! (no gimbal lock), rotors have a first-order lag, the body has linear and rotational drag,
//! wind enters through the air-relative velocity, and the ground stops the vehicle.
//!
//! Conventions (docs/conventions.md): SI units, world NED (z down, ground at z = 0), body
//! FRD, Hamilton scalar-first quaternion `q = [w, x, y, z]` rotating body vectors into the
//! world, rotor thrust along body `-z`, motor commands in [0, 1] with thrust `C_L w^2` and
//! reaction torque `+-C_D w^2` (PX4 motor order, [`svsf_core::MotorLayout`]).
//!
//! State vector of one vehicle ([`NS`] = 17 values):
//! `[p (3, m), v (3, m/s), q (4), omega (3, rad/s), w (4, rotor states in [0, 1])]`.

// Index loops mirror the component equations; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

mod allocation;
pub mod attacks;
pub mod nav;
pub mod rotorpy;
pub mod sensors;
pub mod sim;
pub mod wind;

use svsf_core::{MotorLayout, Rotors, MAX_ROTORS};

/// Length of one vehicle's state vector: position, velocity, quaternion, rates, and
/// [`MAX_ROTORS`] rotor states (those past the vehicle's rotor count stay 0).
pub const NS: usize = 13 + MAX_ROTORS;

/// Index of the first rotor state in the state vector.
pub const ROTOR0: usize = 13;

/// One value per motor slot, float64.
pub type Motors64 = [f64; MAX_ROTORS];

/// Physical constants of one vehicle, float64, validated by [`Vehicle::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle {
    mass: f64,
    j: [f64; 3],
    cl: f64,
    cd: f64,
    tau_m: f64,
    lin_drag: f64,
    rot_drag: f64,
    gravity: f64,
    // Mixer columns per motor: (c_i, -y_i c_i, x_i c_i, spin_i k_i); zeros past `n`.
    mix: [[f64; 4]; MAX_ROTORS],
    n: usize,
    // Efficiency of each motor (thrust and torque scaled by it): 1 healthy, 0 lost; set by a
    // motor fault (`Loop::set_efficiency`), never seen by the flight software.
    eff: Motors64,
    // The allocation's elimination of `M diag(eff)^2 M^T` (it depends on the mixer and the
    // efficiencies only): None when singular. Kept with them (`refresh`).
    elim: Option<allocation::Elimination>,
}

/// Why a vehicle could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InvalidVehicle(pub &'static str);

impl core::fmt::Display for InvalidVehicle {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "invalid vehicle parameter `{}`", self.0)
    }
}

impl std::error::Error for InvalidVehicle {}

/// Parameters of [`Vehicle::new`] (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleSpec {
    /// kg
    pub mass: f64,
    /// kg m^2, principal moments about body x, y, z
    pub j: [f64; 3],
    /// m, centre of mass to motor
    pub arm_length: f64,
    /// N, one motor's thrust at w = 1
    pub thrust_coeff: f64,
    /// N m, one motor's reaction torque at w = 1
    pub drag_torque_coeff: f64,
    /// s, rotor lag (0: rotors follow the command)
    pub motor_time_constant: f64,
    /// N s/m, translational drag against the air-relative velocity
    pub linear_drag: f64,
    /// N m s/rad, rotational drag
    pub rotational_drag: f64,
    /// m/s^2
    pub gravity: f64,
    /// motor layout
    pub layout: MotorLayout,
    /// the rotor table of a custom layout (positions in m)
    pub custom: Rotors,
}

impl From<&svsf_core::VehicleParams> for VehicleSpec {
    /// The same vehicle as the estimator's parameter set (widened to float64).
    fn from(p: &svsf_core::VehicleParams) -> Self {
        VehicleSpec {
            mass: p.mass as f64,
            j: [p.jx as f64, p.jy as f64, p.jz as f64],
            arm_length: p.arm_length as f64,
            thrust_coeff: p.thrust_coeff as f64,
            drag_torque_coeff: p.drag_torque_coeff as f64,
            motor_time_constant: p.motor_time_constant as f64,
            linear_drag: p.linear_drag as f64,
            rotational_drag: p.rotational_drag as f64,
            gravity: p.gravity as f64,
            layout: p.layout,
            custom: p.custom,
        }
    }
}

impl VehicleSpec {
    /// The estimator's parameter set of this vehicle (narrowed to float32), whose validation
    /// and rotor table the simulator shares.
    pub fn to_params(&self) -> svsf_core::VehicleParams {
        svsf_core::VehicleParams {
            mass: self.mass as f32,
            jx: self.j[0] as f32,
            jy: self.j[1] as f32,
            jz: self.j[2] as f32,
            arm_length: self.arm_length as f32,
            thrust_coeff: self.thrust_coeff as f32,
            drag_torque_coeff: self.drag_torque_coeff as f32,
            motor_time_constant: self.motor_time_constant as f32,
            linear_drag: self.linear_drag as f32,
            rotational_drag: self.rotational_drag as f32,
            gravity: self.gravity as f32,
            layout: self.layout,
            custom: self.custom,
        }
    }
}

impl Vehicle {
    /// Validate and precompute.
    pub fn new(s: &VehicleSpec) -> Result<Self, InvalidVehicle> {
        let pos = [
            ("mass", s.mass),
            ("jx", s.j[0]),
            ("jy", s.j[1]),
            ("jz", s.j[2]),
            ("arm_length", s.arm_length),
            ("thrust_coeff", s.thrust_coeff),
            ("drag_torque_coeff", s.drag_torque_coeff),
            ("gravity", s.gravity),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidVehicle(name));
            }
        }
        for (name, v) in [
            ("motor_time_constant", s.motor_time_constant),
            ("linear_drag", s.linear_drag),
            ("rotational_drag", s.rotational_drag),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(InvalidVehicle(name));
            }
        }
        let p = s.to_params();
        match p.validate() {
            Err(svsf_core::Error::InvalidParameter(name)) if name.name().contains("custom") => {
                return Err(InvalidVehicle(name.name()))
            }
            _ => {}
        }
        // The rotor table: built-in directions scaled in float64 (not through f32), or the
        // custom table.
        let table = p.rotors();
        let (dirs, spin) = s.layout.geometry();
        let n = table.count as usize;
        let mut mix = [[0.0; 4]; MAX_ROTORS];
        for (i, m) in mix.iter_mut().enumerate().take(n) {
            let r = &table.rotor[i];
            let (x, y, sp, c, k) = if s.layout == MotorLayout::Custom {
                (
                    r.x as f64,
                    r.y as f64,
                    r.spin as f64,
                    r.thrust_scale as f64,
                    r.torque_scale as f64,
                )
            } else {
                (
                    dirs[i].0 as f64 * s.arm_length,
                    dirs[i].1 as f64 * s.arm_length,
                    spin[i] as f64,
                    1.0,
                    1.0,
                )
            };
            *m = [c, -y * c, x * c, sp * k];
        }
        Ok(Vehicle {
            mass: s.mass,
            j: s.j,
            cl: s.thrust_coeff,
            cd: s.drag_torque_coeff,
            tau_m: s.motor_time_constant,
            lin_drag: s.linear_drag,
            rot_drag: s.rotational_drag,
            gravity: s.gravity,
            mix,
            n,
            eff: [1.0; MAX_ROTORS],
            elim: None,
        }
        .refresh())
    }

    /// Number of rotors.
    pub fn rotor_count(&self) -> usize {
        self.n
    }

    /// This vehicle with motor efficiencies `eff` (each clamped to [0, 1]; non-finite -> 1).
    pub fn with_efficiency(mut self, eff: &Motors64) -> Self {
        for (e, v) in self.eff.iter_mut().zip(eff.iter()) {
            *e = if v.is_finite() {
                v.clamp(0.0, 1.0)
            } else {
                1.0
            };
        }
        self.refresh()
    }

    /// This vehicle with what follows from its mixer and efficiencies recomputed.
    fn refresh(mut self) -> Self {
        self.elim = self.elimination();
        self
    }

    /// The motor efficiencies.
    pub fn efficiency(&self) -> &Motors64 {
        &self.eff
    }

    /// Total thrust (N, along body -z) and body torque (N m) of rotor states `w`.
    #[inline]
    pub fn wrench(&self, w: &[f64]) -> (f64, [f64; 3]) {
        let mut f = 0.0;
        let mut t = [0.0; 3];
        for ((m, wi), e) in self
            .mix
            .iter()
            .zip(w.iter())
            .zip(self.eff.iter())
            .take(self.n)
        {
            let sq = e * wi * wi;
            f += m[0] * sq;
            t[0] += m[1] * sq;
            t[1] += m[2] * sq;
            t[2] += m[3] * sq;
        }
        (
            self.cl * f,
            [self.cl * t[0], self.cl * t[1], self.cd * t[2]],
        )
    }

    /// Time derivative of the state `x` under commands `u` and wind `wind` (NED, m/s).
    /// Also returns the specific force in the body frame (what an ideal accelerometer reads).
    pub fn derivative(
        &self,
        x: &[f64; NS],
        u: &Motors64,
        wind: &[f64; 3],
    ) -> ([f64; NS], [f64; 3]) {
        (self.rates(x, u, wind), self.specific_force(x, wind))
    }

    /// The forces in the world frame (N) at state `x`: thrust along body -z, drag against
    /// the air-relative velocity (no gravity); and the rotation body to world.
    #[inline]
    fn world_force(
        &self,
        x: &[f64; NS],
        wind: &[f64; 3],
        thrust: f64,
    ) -> ([f64; 3], [[f64; 3]; 3]) {
        let r = rot(x[6], x[7], x[8], x[9]);
        let mut f_world = [0.0; 3];
        for i in 0..3 {
            f_world[i] = -thrust * r[i][2] - self.lin_drag * (x[3 + i] - wind[i]);
        }
        (f_world, r)
    }

    /// The specific force (non-gravitational acceleration) in the body frame at state `x`,
    /// m/s^2: `R^T f / m`.
    pub fn specific_force(&self, x: &[f64; NS], wind: &[f64; 3]) -> [f64; 3] {
        let (thrust, _) = self.wrench(&x[ROTOR0..ROTOR0 + MAX_ROTORS]);
        let (f_world, r) = self.world_force(x, wind, thrust);
        let mut sf = [0.0; 3];
        for (k, s) in sf.iter_mut().enumerate() {
            *s = (r[0][k] * f_world[0] + r[1][k] * f_world[1] + r[2][k] * f_world[2]) / self.mass;
        }
        sf
    }

    /// Time derivative of the state `x` under commands `u` and wind `wind` (NED, m/s).
    fn rates(&self, x: &[f64; NS], u: &Motors64, wind: &[f64; 3]) -> [f64; NS] {
        let mut d = [0.0; NS];
        let (q0, q1, q2, q3) = (x[6], x[7], x[8], x[9]);
        let (p, qr, rr) = (x[10], x[11], x[12]);
        let w = &x[ROTOR0..ROTOR0 + MAX_ROTORS];
        let (thrust, tau) = self.wrench(w);
        let (f_world, _) = self.world_force(x, wind, thrust);
        for i in 0..3 {
            d[i] = x[3 + i];
            d[3 + i] = f_world[i] / self.mass;
        }
        d[5] += self.gravity;
        // q' = 0.5 q (x) [0, omega].
        d[6] = 0.5 * (-q1 * p - q2 * qr - q3 * rr);
        d[7] = 0.5 * (q0 * p + q2 * rr - q3 * qr);
        d[8] = 0.5 * (q0 * qr - q1 * rr + q3 * p);
        d[9] = 0.5 * (q0 * rr + q1 * qr - q2 * p);
        // Euler's equations with rotational drag.
        let [jx, jy, jz] = self.j;
        d[10] = ((jy - jz) * qr * rr + tau[0] - self.rot_drag * p) / jx;
        d[11] = ((jz - jx) * p * rr + tau[1] - self.rot_drag * qr) / jy;
        d[12] = ((jx - jy) * p * qr + tau[2] - self.rot_drag * rr) / jz;
        // Rotor lag.
        if self.tau_m > 0.0 {
            for i in 0..self.n {
                d[ROTOR0 + i] = (u[i] - w[i]) / self.tau_m;
            }
        }
        d
    }

    /// One RK4 step of `dt` seconds; commands are clamped to [0, 1]. Renormalises the
    /// quaternion, applies the ground (z <= 0) and returns what happened.
    pub fn step(&self, x: &mut [f64; NS], u: &Motors64, wind: &[f64; 3], dt: f64) -> StepInfo {
        let mut uc = [0.0; MAX_ROTORS];
        for i in 0..self.n {
            uc[i] = if u[i].is_finite() {
                u[i].clamp(0.0, 1.0)
            } else {
                0.0
            };
        }
        if self.tau_m == 0.0 {
            x[ROTOR0..ROTOR0 + MAX_ROTORS].copy_from_slice(&uc);
        }
        let add = |a: &[f64; NS], k: &[f64; NS], h: f64| {
            let mut o = *a;
            for i in 0..NS {
                o[i] += h * k[i];
            }
            o
        };
        let k1 = self.rates(x, &uc, wind);
        let k2 = self.rates(&add(x, &k1, 0.5 * dt), &uc, wind);
        let k3 = self.rates(&add(x, &k2, 0.5 * dt), &uc, wind);
        let k4 = self.rates(&add(x, &k3, dt), &uc, wind);
        for i in 0..NS {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        let n = (x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9]).sqrt();
        if n > 0.0 && n.is_finite() {
            for v in &mut x[6..10] {
                *v /= n;
            }
        }
        let mut info = StepInfo::default();
        // Ground: the plane z = 0 (NED). Record the impact speed, stop the descent, and hold
        // the vehicle on the ground (no sliding) while it rests there.
        if x[2] > 0.0 {
            info.on_ground = true;
            info.impact_speed = x[5].max(0.0);
            x[2] = 0.0;
            if x[5] > 0.0 {
                x[5] = 0.0;
            }
            x[3] = 0.0;
            x[4] = 0.0;
            x[10] = 0.0;
            x[11] = 0.0;
            x[12] = 0.0;
        }
        info.specific_force = self.specific_force(x, wind);
        if info.on_ground {
            // Resting on the ground: the ground reaction cancels gravity.
            let r = rot(x[6], x[7], x[8], x[9]);
            for k in 0..3 {
                info.specific_force[k] -= r[2][k] * self.gravity;
            }
        }
        info
    }

    /// Hover command (all motors equal) of this vehicle, healthy.
    pub fn hover_command(&self) -> f64 {
        let scale: f64 = self.mix.iter().take(self.n).map(|m| m[0]).sum();
        (self.mass * self.gravity / (scale * self.cl)).sqrt()
    }
}

/// What a step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// The vehicle touched or rests on the ground this step.
    pub on_ground: bool,
    /// Downward speed at contact, m/s (0 if none).
    pub impact_speed: f64,
    /// Specific force in the body frame at the end of the step, m/s^2 (ideal accelerometer).
    pub specific_force: [f64; 3],
}

/// Rotation matrix (body to world) of a unit quaternion `[w, x, y, z]`, rows.
#[inline]
pub fn rot(w: f64, x: f64, y: f64, z: f64) -> [[f64; 3]; 3] {
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// ZYX Euler angles `(roll, pitch, yaw)` of a unit quaternion (rad).
pub fn euler(q: &[f64]) -> [f64; 3] {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw]
}

/// Unit quaternion of ZYX Euler angles (rad).
pub fn quat(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
    let (sr, cr) = (0.5 * roll).sin_cos();
    let (sp, cp) = (0.5 * pitch).sin_cos();
    let (sy, cy) = (0.5 * yaw).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> VehicleSpec {
        VehicleSpec {
            mass: 0.125,
            j: [7.7e-5, 7.7e-5, 1.3e-4],
            arm_length: 0.05,
            thrust_coeff: 0.6,
            drag_torque_coeff: 0.006,
            motor_time_constant: 0.02,
            linear_drag: 0.02,
            rotational_drag: 1e-6,
            gravity: 9.80665,
            layout: MotorLayout::QuadX,
            custom: Rotors::default(),
        }
    }

    fn hover_state(v: &Vehicle) -> [f64; NS] {
        let mut x = [0.0; NS];
        x[2] = -1.0;
        x[6] = 1.0;
        let h = v.hover_command();
        x[ROTOR0..ROTOR0 + 4].copy_from_slice(&[h; 4]);
        x
    }

    fn motors(h: f64) -> Motors64 {
        let mut u = [0.0; MAX_ROTORS];
        u[..4].copy_from_slice(&[h; 4]);
        u
    }

    #[test]
    fn hover_holds_and_accelerometer_reads_minus_g() {
        let v = Vehicle::new(&spec()).unwrap();
        let mut x = hover_state(&v);
        let u = motors(v.hover_command());
        let mut info = StepInfo::default();
        for _ in 0..5000 {
            info = v.step(&mut x, &u, &[0.0; 3], 1e-3);
        }
        assert!((x[2] + 1.0).abs() < 1e-9 && x[0].abs() < 1e-9);
        assert!((info.specific_force[2] + 9.80665).abs() < 1e-9);
    }

    #[test]
    fn euler_quaternion_round_trip() {
        for &(r, p, y) in &[(0.1, -0.2, 0.3), (-1.0, 0.5, -2.5), (0.0, 1.2, 3.0)] {
            let e = euler(&quat(r, p, y));
            assert!(
                (e[0] - r).abs() < 1e-12 && (e[1] - p).abs() < 1e-12 && (e[2] - y).abs() < 1e-12
            );
            // rot agrees with R = Rz Ry Rx: the body x axis of a pure yaw points along (cos, sin, 0).
        }
        let q = quat(0.0, 0.0, 0.5);
        let r = rot(q[0], q[1], q[2], q[3]);
        assert!((r[0][0] - 0.5f64.cos()).abs() < 1e-12 && (r[1][0] - 0.5f64.sin()).abs() < 1e-12);
    }

    #[test]
    fn tilt_accelerates_the_right_way() {
        let v = Vehicle::new(&spec()).unwrap();
        let mut x = hover_state(&v);
        x[6..10].copy_from_slice(&quat(0.0, -0.1, 0.0)); // nose down
        let u = motors(v.hover_command());
        v.step(&mut x, &u, &[0.0; 3], 1e-3);
        assert!(x[3] > 0.0, "nose down accelerates north");
    }

    #[test]
    fn free_fall_hits_the_ground() {
        let v = Vehicle::new(&spec()).unwrap();
        let mut x = hover_state(&v);
        let mut impact = 0.0;
        for _ in 0..2000 {
            let i = v.step(&mut x, &[0.0; MAX_ROTORS], &[0.0; 3], 1e-3);
            if i.on_ground && impact == 0.0 {
                impact = i.impact_speed;
            }
        }
        // From 1 m: sqrt(2 g h) ~ 4.4 m/s, a little less with drag and the rotors spinning down.
        assert!(impact > 3.5 && impact < 4.5, "{impact}");
        assert_eq!(x[2], 0.0);
    }

    #[test]
    fn agrees_with_the_estimator_model() {
        // The truth (quaternion, RK4, f64) and the estimator's model (Euler angles, forward
        // Euler, f32) are written independently; without drag they must tell the same story.
        let mut s = spec();
        s.linear_drag = 0.0;
        s.rotational_drag = 0.0;
        let v = Vehicle::new(&s).unwrap();
        // The same vehicle as spec() without drag (example_125g has no drag, 20 ms lag).
        let p = svsf_core::VehicleParams::example_125g();
        let m = svsf_core::Model::new(p, 1e-4).unwrap();
        let mut x = hover_state(&v);
        x[6..10].copy_from_slice(&quat(0.05, -0.04, 0.3));
        x[10] = 0.2;
        x[11] = -0.1;
        x[12] = 0.05;
        let e0 = euler(&x[6..10]);
        let mut xe = svsf_core::State::from_iterator(
            [
                0.0, 0.0, -1.0, 0.0, 0.0, 0.0, e0[0], e0[1], e0[2], 0.2, -0.1, 0.05,
            ]
            .map(|a| a as f32),
        );
        let h = v.hover_command();
        let mut w = [0.0f32; MAX_ROTORS];
        w[..4].copy_from_slice(&[h as f32; 4]);
        for k in 0..2000 {
            let t = k as f64 * 1e-4;
            let mut u = [0.0; MAX_ROTORS];
            u[..4].copy_from_slice(&[
                h + 0.02 * (9.0 * t).sin(),
                h - 0.01,
                h + 0.01 * (5.0 * t).cos(),
                h,
            ]);
            v.step(&mut x, &u, &[0.0; 3], 1e-4);
            m.motor_step(&mut w, &u.map(|a| a as f32));
            xe = m.predict(&xe, &w).x;
        }
        let e = euler(&x[6..10]);
        let truth = [
            x[0], x[1], x[2], x[3], x[4], x[5], e[0], e[1], e[2], x[10], x[11], x[12],
        ];
        for j in 0..12 {
            assert!(
                (truth[j] - xe[j] as f64).abs() < 2e-3,
                "state {j}: truth {} model {}",
                truth[j],
                xe[j]
            );
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        let mut s = spec();
        s.mass = f64::NAN;
        assert_eq!(Vehicle::new(&s).unwrap_err(), InvalidVehicle("mass"));
        let mut s = spec();
        s.rotational_drag = -1.0;
        assert_eq!(
            Vehicle::new(&s).unwrap_err(),
            InvalidVehicle("rotational_drag")
        );
    }
}
