//! The closed loop of one vehicle, split at the two points where the flight software's
//! sensor readings exist, so that attacks (applied in Python on those readings) sit between:
//!
//! 1. [`Loop::physics`]: advance the truth one tick with the last motor commands and sample
//!    the sensors (IMU every tick; compass and motion capture on their schedules, the latter
//!    delivered after its transport delay);
//! 2. (attacks modify the readings)
//! 3. [`Loop::control`]: the flight software: attitude fusion (Mahony at its rate, compass
//!    yaw), a position/velocity filter on the delivered motion-capture fixes, and the cascade
//!    PD controller, whose attitude and rate feedback come from a source it does not know
//!    (the fusion, or an external override such as the recovered attitude).
//!
//! Units: SI, NED/FRD, rad; one tick is `dt` s.

use crate::nav::{AlphaBeta, Fix, InsNav, Nav};
use crate::sensors::{DelayLine, Imu, Mahony, NoiseSpec};
use crate::{euler, quat, rot, Motors64, Vehicle, NS, ROTOR0};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use svsf_core::MAX_ROTORS;

/// Sensor suite of one vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSpec {
    /// Gyro error model.
    pub gyro: NoiseSpec,
    /// Accelerometer error model.
    pub accel: NoiseSpec,
    /// Onboard attitude fusion rate, Hz.
    pub attitude_rate_hz: f64,
    /// Compass heading rate, Hz, and its white noise, rad.
    pub heading_rate_hz: f64,
    /// Heading noise, rad.
    pub heading_sigma: f64,
    /// Motion-capture rate, Hz.
    pub position_rate_hz: f64,
    /// Motion-capture transport delay, s.
    pub position_delay_s: f64,
    /// Motion-capture white noise per axis, m.
    pub position_sigma: f64,
    /// The position sensor's velocity noise per axis, m/s, when it reports velocity (GNSS
    /// Doppler), else None.
    pub position_vel_sigma: Option<f64>,
    /// Probability that a position fix (and its velocity) is lost, per sample.
    pub position_dropout: f64,
    /// How the flight software's position loop estimates position and velocity.
    pub nav: NavKind,
}

/// The flight software's navigation filter ([`crate::nav`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NavKind {
    /// An alpha-beta filter on the fixes alone (the paper's lab setup).
    #[default]
    Fixes,
    /// The accelerometer integrated, the fixes fused at their measurement time.
    Ins,
}

impl SensorSpec {
    /// The `paper` vehicle preset's sensor suite (python/imuguard/vehicles/presets/paper.toml:
    /// MPU-6050-class IMU with the accelerometer levelled before flight, the paper's Table I
    /// rates, 25 ms position delay), for Rust-side tests and recordings. A test checks it
    /// against the preset file.
    pub fn paper() -> Self {
        SensorSpec {
            gyro: NoiseSpec {
                noise_density: 8.7266e-5,
                bias_sigma: 0.0087266,
                bias_random_walk: 1.75e-4,
                full_scale: 34.9066,
            },
            accel: NoiseSpec {
                noise_density: 3.9227e-3,
                bias_sigma: 0.0196,
                bias_random_walk: 4.9e-3,
                full_scale: 156.906,
            },
            attitude_rate_hz: 400.0,
            heading_rate_hz: 100.0,
            heading_sigma: 0.010,
            position_rate_hz: 50.0,
            position_delay_s: 0.025,
            position_sigma: 0.0005,
            position_vel_sigma: None,
            position_dropout: 0.0,
            nav: NavKind::Fixes,
        }
    }
}

/// Cascade PD gains, in acceleration units so that they suit any vehicle size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Position proportional gain (horizontal, vertical), 1/s^2.
    pub pos_kp: [f64; 2],
    /// Position derivative gain (horizontal, vertical), 1/s.
    pub pos_kd: [f64; 2],
    /// Attitude proportional gain (roll/pitch, yaw), 1/s^2.
    pub att_kp: [f64; 2],
    /// Attitude derivative gain (roll/pitch, yaw), 1/s.
    pub att_kd: [f64; 2],
    /// Largest commanded tilt, rad.
    pub max_tilt: f64,
}

impl Default for Gains {
    /// Position 6/s^2 and 4/s (horizontal), 8/s^2 and 5/s (vertical); attitude 300/s^2 and
    /// 30/s (roll, pitch), 40/s^2 and 8/s (yaw); tilt at most 35 deg.
    fn default() -> Self {
        Gains {
            pos_kp: [6.0, 8.0],
            pos_kd: [4.0, 5.0],
            att_kp: [300.0, 40.0],
            att_kd: [30.0, 8.0],
            max_tilt: 35f64.to_radians(),
        }
    }
}

/// What the flight software was told to do at this tick (NED, rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    /// Position, m.
    pub p: [f64; 3],
    /// Velocity, m/s.
    pub v: [f64; 3],
    /// Feed-forward acceleration, m/s^2.
    pub a: [f64; 3],
    /// Yaw, rad.
    pub yaw: f64,
}

/// Readings the sensors produced this tick (before any attack).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Readings {
    /// Gyro, rad/s FRD.
    pub gyro: [f64; 3],
    /// Accelerometer (specific force), m/s^2 FRD.
    pub accel: [f64; 3],
    /// Compass heading, rad, when `heading_fresh`.
    pub heading: f64,
    /// A compass sample this tick.
    pub heading_fresh: bool,
    /// Delivered motion-capture position, m NED, when `position_fresh`.
    pub position: [f64; 3],
    /// Measurement time of the delivered position, s.
    pub position_time: f64,
    /// A motion-capture fix was delivered this tick.
    pub position_fresh: bool,
    /// The position sensor's velocity, m/s NED, measured with the position, when
    /// `velocity_fresh`.
    pub velocity: [f64; 3],
    /// A velocity was delivered this tick (with the fix).
    pub velocity_fresh: bool,
    /// Truth contact with the ground this tick, and the impact speed, m/s.
    pub on_ground: bool,
    /// Impact speed, m/s.
    pub impact_speed: f64,
}

/// Attitude and rate feedback handed to the controller instead of the fusion's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Override {
    /// Roll, pitch, yaw, rad.
    pub attitude: [f64; 3],
    /// Body rates, rad/s.
    pub rates: [f64; 3],
}

/// What the flight software did this tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOut {
    /// Motor commands, [0, 1], PX4 order (zeros past the rotor count).
    pub u: Motors64,
    /// The fused attitude (roll, pitch, yaw), rad.
    pub fused: [f64; 3],
    /// Position and velocity the controller used, NED.
    pub p_est: [f64; 3],
    /// Velocity estimate, m/s.
    pub v_est: [f64; 3],
}

/// One vehicle's closed loop.
#[derive(Clone, Debug)]
pub struct Loop {
    truth: Vehicle,
    model: Vehicle,
    pub(crate) x: [f64; NS],
    u: Motors64,
    imu: Imu,
    fusion: Mahony,
    mocap: DelayLine<([f64; 3], [f64; 3])>,
    rng: Xoshiro256PlusPlus,
    /// The draws of the velocity noise and the dropouts (their own stream, so the other
    /// sensors' draws do not depend on them).
    rng_fix: Xoshiro256PlusPlus,
    spec: SensorSpec,
    gains: Gains,
    /// `tan(gains.max_tilt)`, the tilt limit's ratio of horizontal to vertical thrust.
    tan_max_tilt: f64,
    dt: f64,
    k: u64,
    last_fusion_t: f64,
    nav: Nav,
    /// The acceleration the controller commanded last tick (thrust per unit mass along its
    /// attitude, plus gravity), NED m/s^2.
    a_cmd: [f64; 3],
    gyro_last: [f64; 3],
}

fn due(k: u64, dt: f64, rate: f64) -> bool {
    // A sample of a `rate` Hz sensor falls in tick k when floor(k dt rate) steps.
    let a = ((k as f64) * dt * rate + 1e-9).floor();
    let b = (((k as f64) - 1.0) * dt * rate + 1e-9).floor();
    k == 0 || a != b
}

impl Loop {
    /// A vehicle hovering at `p0` (NED) with yaw `yaw0`. `truth` is the simulated physics,
    /// `model` the flight software's nominal vehicle (mass, inertia, mixer), `seed` draws the
    /// sensor errors.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        truth: Vehicle,
        model: Vehicle,
        spec: SensorSpec,
        gains: Gains,
        dt: f64,
        p0: [f64; 3],
        yaw0: f64,
        seed: u64,
    ) -> Result<Self, crate::InvalidVehicle> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(crate::InvalidVehicle("dt"));
        }
        for (name, v) in [
            ("attitude_rate_hz", spec.attitude_rate_hz),
            ("heading_rate_hz", spec.heading_rate_hz),
            ("position_rate_hz", spec.position_rate_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(crate::InvalidVehicle(name));
            }
        }
        if !(spec.position_dropout >= 0.0 && spec.position_dropout < 1.0) {
            return Err(crate::InvalidVehicle("position_dropout"));
        }
        if !(spec.position_sigma.is_finite() && spec.position_sigma >= 0.0) {
            return Err(crate::InvalidVehicle("position_sigma"));
        }
        if !(spec.position_delay_s.is_finite() && (0.0..=1.0).contains(&spec.position_delay_s)) {
            return Err(crate::InvalidVehicle("position_delay_s"));
        }
        if let Some(v) = spec.position_vel_sigma {
            if !(v.is_finite() && v >= 0.0) {
                return Err(crate::InvalidVehicle("position_vel_sigma"));
            }
        }
        let imu = Imu::new(spec.gyro, spec.accel, 1.0 / dt, seed)?;
        let mut x = [0.0; NS];
        x[..3].copy_from_slice(&p0);
        x[6..10].copy_from_slice(&quat(0.0, 0.0, yaw0));
        let h = truth.hover_command();
        for w in &mut x[ROTOR0..ROTOR0 + truth.rotor_count()] {
            *w = h;
        }
        let mut u = [0.0; MAX_ROTORS];
        u[..model.rotor_count()].fill(model.hover_command());
        Ok(Loop {
            truth,
            model,
            x,
            u,
            imu,
            fusion: Mahony::new(quat(0.0, 0.0, yaw0), 2.0, 0.3, 1.0),
            mocap: DelayLine::new(spec.position_delay_s),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15),
            rng_fix: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5851_F42D_4C95_7F2D),
            nav: match spec.nav {
                NavKind::Fixes => Nav::Fixes(AlphaBeta::new(p0)),
                NavKind::Ins => Nav::Ins(Box::new(InsNav::new(
                    p0,
                    dt,
                    spec.position_rate_hz,
                    spec.position_sigma,
                    spec.position_vel_sigma,
                ))),
            },
            a_cmd: [0.0; 3],
            spec,
            tan_max_tilt: gains.max_tilt.tan(),
            gains,
            dt,
            k: 0,
            last_fusion_t: 0.0,
            gyro_last: [0.0; 3],
        })
    }

    /// Set the truth motors' efficiencies (a motor fault: thrust and torque of motor `i`
    /// scaled by `eff[i]` in [0, 1]); the flight software does not know.
    pub fn set_efficiency(&mut self, eff: &Motors64) {
        self.truth = self.truth.with_efficiency(eff);
    }

    /// Tell the flight software's mixer the motor efficiencies `eff` (the guard's estimate
    /// of a weak motor): its allocation then distributes the wrench over the motors as they
    /// are (re-allocation, the fault-tolerant controller's part).
    pub fn set_model_efficiency(&mut self, eff: &Motors64) {
        self.model = self.model.with_efficiency(eff);
    }

    /// The truth state `[p, v, q, omega, rotors]`.
    pub fn truth(&self) -> &[f64; NS] {
        &self.x
    }

    /// Time of the current tick, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.dt
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// Advance the truth one tick under the last commands and wind (NED, m/s), then sample
    /// the sensors at the new time.
    pub fn physics(&mut self, wind: &[f64; 3]) -> Readings {
        let info = self.truth.step(&mut self.x, &self.u, wind, self.dt);
        self.k += 1;
        let t = self.time();
        let omega = [self.x[10], self.x[11], self.x[12]];
        let (gyro, accel) = self.imu.sample(&omega, &info.specific_force);
        let mut r = Readings {
            gyro,
            accel,
            on_ground: info.on_ground,
            impact_speed: info.impact_speed,
            ..Readings::default()
        };
        if due(self.k, self.dt, self.spec.heading_rate_hz) {
            let yaw = euler(&self.x[6..10])[2];
            r.heading = yaw + self.spec.heading_sigma * self.normal();
            r.heading_fresh = true;
        }
        if due(self.k, self.dt, self.spec.position_rate_hz) {
            let mut p = [0.0; 3];
            for (i, v) in p.iter_mut().enumerate() {
                *v = self.x[i] + self.spec.position_sigma * self.normal();
            }
            let mut v = [0.0; 3];
            if let Some(sv) = self.spec.position_vel_sigma {
                for (i, vi) in v.iter_mut().enumerate() {
                    let n: f64 = StandardNormal.sample(&mut self.rng_fix);
                    *vi = self.x[3 + i] + sv * n;
                }
            }
            let lost = self.spec.position_dropout > 0.0
                && rand::RngExt::random::<f64>(&mut self.rng_fix) < self.spec.position_dropout;
            if !lost {
                self.mocap.push(t, (p, v));
            }
        }
        if let Some((tm, (p, v))) = self.mocap.pop_ready(t) {
            r.position = p;
            r.position_time = tm;
            r.position_fresh = true;
            if self.spec.position_vel_sigma.is_some() {
                r.velocity = v;
                r.velocity_fresh = true;
            }
        }
        r
    }

    /// The flight software for this tick, with the (possibly attacked) readings `r`,
    /// the reference, and optionally an attitude/rate source replacing the fusion's.
    pub fn control(
        &mut self,
        r: &Readings,
        reference: &Reference,
        over: Option<&Override>,
    ) -> ControlOut {
        let t = self.time();
        // Attitude fusion at its rate, over the time since its last update.
        // With an INS the tilt comes from the fixes (below), not from the accelerometer: a
        // multirotor's accelerometer sees the thrust, along the body's z in any manoeuvre.
        let ins = matches!(self.nav, Nav::Ins(_));
        if due(self.k, self.dt, self.spec.attitude_rate_hz) {
            let h = (t - self.last_fusion_t).max(self.dt);
            if ins {
                self.fusion.propagate(&r.gyro, h);
            } else {
                self.fusion.update(&r.gyro, &r.accel, h);
            }
            self.last_fusion_t = t;
        }
        if r.heading_fresh && r.heading.is_finite() {
            self.fusion
                .correct_yaw(r.heading, 1.0 / self.spec.heading_rate_hz);
        }
        let fused = euler(&self.fusion.quaternion());
        let fix = (r.position_fresh && r.position.iter().all(|v| v.is_finite())).then_some(Fix {
            t: r.position_time,
            p: r.position,
            v: r.velocity_fresh.then_some(r.velocity),
        });
        let gyro = if r.gyro.iter().all(|v| v.is_finite()) {
            r.gyro
        } else {
            self.gyro_last
        };
        self.gyro_last = gyro;
        let (att, rates) = match over {
            Some(o) => (o.attitude, o.rates),
            None => (fused, gyro),
        };
        match &mut self.nav {
            Nav::Fixes(f) => f.tick(t, fix.as_ref()),
            Nav::Ins(f) => {
                // The specific force to NED along the attitude the controller flies on, plus
                // gravity; without the IMU (an override), the commanded acceleration.
                let from_imu = over.is_none() && r.accel.iter().all(|v| v.is_finite());
                let a = if from_imu {
                    let q = quat(att[0], att[1], att[2]);
                    let m = rot(q[0], q[1], q[2], q[3]);
                    let mut a = [0.0, 0.0, self.model.gravity];
                    for (i, ai) in a.iter_mut().enumerate() {
                        *ai += m[i][0] * r.accel[0] + m[i][1] * r.accel[1] + m[i][2] * r.accel[2];
                    }
                    a
                } else {
                    self.a_cmd
                };
                f.tick(t, self.dt, &a, from_imu, fix.as_ref());
                // The horizontal acceleration error the fixes revealed is the tilt error
                // times g: rotate the attitude by phi = (b x s) / |s|^2, s the specific
                // force in NED (in hover phi = [-b_e, b_n] / g), spread over a fix interval
                // (a share dt / h each tick, as EKF2's output predictor smooths its
                // attitude corrections) so that the attitude does not step at each fix.
                // (Driven by the commanded acceleration, the attitude is not the fusion's:
                // what drains then is dropped.)
                let b = f.take_tilt(self.dt * self.spec.position_rate_hz);
                if from_imu && b != [0.0; 2] {
                    let sf = [a[0], a[1], a[2] - self.model.gravity];
                    let n2 = sf[0] * sf[0] + sf[1] * sf[1] + sf[2] * sf[2];
                    if n2 > 1.0 {
                        self.fusion
                            .correct_tilt([(b[1] * sf[2]) / n2, (-b[0] * sf[2]) / n2]);
                    }
                }
            }
        }
        let (p_est, v_est) = self.nav.state();
        let (u, a_cmd) = self.pd(reference, &att, &rates, &p_est, &v_est);
        self.u = u;
        self.a_cmd = a_cmd;
        ControlOut {
            u: self.u,
            fused,
            p_est,
            v_est,
        }
    }

    /// The cascade PD law: position -> desired thrust vector -> roll/pitch set points ->
    /// attitude PD -> torques -> inverse mixer (nominal model).
    /// Also returns the commanded acceleration: the limited thrust vector per unit mass, plus
    /// gravity (NED m/s^2).
    fn pd(
        &self,
        rf: &Reference,
        att: &[f64; 3],
        rates: &[f64; 3],
        p_est: &[f64; 3],
        v_est: &[f64; 3],
    ) -> (Motors64, [f64; 3]) {
        let g = &self.gains;
        let m = &self.model;
        let mut a = [0.0; 3];
        for i in 0..3 {
            let (kp, kd) = if i < 2 {
                (g.pos_kp[0], g.pos_kd[0])
            } else {
                (g.pos_kp[1], g.pos_kd[1])
            };
            a[i] = rf.a[i] + kp * (rf.p[i] - p_est[i]) + kd * (rf.v[i] - v_est[i]);
        }
        // Thrust vector per unit mass (NED): a - g; limit its tilt.
        let mut f = [a[0], a[1], a[2] - m.gravity];
        if f[2] > -0.2 * m.gravity {
            f[2] = -0.2 * m.gravity; // never command thrust downwards
        }
        let horiz = (f[0] * f[0] + f[1] * f[1]).sqrt();
        let max_h = -f[2] * self.tan_max_tilt;
        if horiz > max_h && horiz > 0.0 {
            f[0] *= max_h / horiz;
            f[1] *= max_h / horiz;
        }
        let (sy, cy) = rf.yaw.sin_cos();
        // Roll and pitch of the thrust direction at the reference yaw (NED/FRD, as
        // attitude_recover derives): d = -f/|f| is the body z axis.
        let (d1, d2, d3) = (-f[0], -f[1], -f[2]);
        let e1 = cy * d1 + sy * d2;
        let e2 = -sy * d1 + cy * d2;
        let roll_d = (-e2).atan2((e1 * e1 + d3 * d3).sqrt());
        let pitch_d = e1.atan2(d3);
        let thrust = m.mass * (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        let yaw_err = ((rf.yaw - att[2]) + std::f64::consts::PI)
            .rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        let alpha = [
            g.att_kp[0] * (roll_d - att[0]) - g.att_kd[0] * rates[0],
            g.att_kp[0] * (pitch_d - att[1]) - g.att_kd[0] * rates[1],
            g.att_kp[1] * yaw_err - g.att_kd[1] * rates[2],
        ];
        let tau = [m.j[0] * alpha[0], m.j[1] * alpha[1], m.j[2] * alpha[2]];
        (m.allocate(thrust, &tau), [f[0], f[1], f[2] + m.gravity])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VehicleSpec;
    use svsf_core::MotorLayout;

    pub(crate) fn small() -> Vehicle {
        Vehicle::new(&VehicleSpec {
            mass: 0.125,
            j: [6.0e-5, 6.5e-5, 1.02e-4],
            arm_length: 0.05,
            thrust_coeff: 0.8,
            drag_torque_coeff: 0.0064,
            motor_time_constant: 0.02,
            linear_drag: 0.046,
            rotational_drag: 1e-4,
            gravity: 9.80665,
            layout: MotorLayout::QuadX,
            custom: Default::default(),
        })
        .unwrap()
    }

    pub(crate) fn sensors() -> SensorSpec {
        SensorSpec {
            gyro: NoiseSpec {
                noise_density: 8.7266e-5,
                bias_sigma: 0.0087,
                bias_random_walk: 1.75e-4,
                full_scale: 34.9066,
            },
            accel: NoiseSpec {
                noise_density: 3.9227e-3,
                bias_sigma: 0.196,
                bias_random_walk: 4.9e-3,
                full_scale: 156.906,
            },
            attitude_rate_hz: 400.0,
            heading_rate_hz: 100.0,
            heading_sigma: 0.01,
            position_rate_hz: 50.0,
            position_delay_s: 0.025,
            position_sigma: 5e-4,
            position_vel_sigma: None,
            position_dropout: 0.0,
            nav: NavKind::Fixes,
        }
    }

    fn hover_loop(seed: u64) -> Loop {
        hover_loop_with(sensors(), seed)
    }

    /// The small vehicle at rest 1 m up, with the sensors `sp`.
    fn hover_loop_with(sp: SensorSpec, seed: u64) -> Loop {
        let v = small();
        Loop::new(
            v,
            v,
            sp,
            Gains::default(),
            1e-3,
            [0.0, 0.0, -1.0],
            0.0,
            seed,
        )
        .unwrap()
    }

    #[test]
    fn hover_holds_with_noisy_sensors() {
        let mut l = hover_loop(3);
        let rf = Reference {
            p: [0.0, 0.0, -1.0],
            ..Default::default()
        };
        let mut worst: f64 = 0.0;
        for k in 0..10_000 {
            let r = l.physics(&[0.0; 3]);
            l.control(&r, &rf, None);
            if k > 2000 {
                let x = l.truth();
                let e = ((x[0]).powi(2) + x[1].powi(2) + (x[2] + 1.0).powi(2)).sqrt();
                worst = worst.max(e);
            }
        }
        // A PD position loop has no integrator: the accelerometer's residual turn-on bias
        // (here up to ~0.2 m/s^2, 20 mg) tilts the fused attitude by b/g and leaves a steady
        // offset of about b / pos_kp (~3 cm). Bound it with margin; the noise part is small.
        assert!(worst < 0.1, "hover error {worst}");
    }

    #[test]
    fn hover_without_biases_is_tight() {
        let mut sp = sensors();
        sp.gyro.bias_sigma = 0.0;
        sp.accel.bias_sigma = 0.0;
        let mut l = hover_loop_with(sp, 5);
        let rf = Reference {
            p: [0.0, 0.0, -1.0],
            ..Default::default()
        };
        let (mut s2, mut n) = (0.0, 0.0);
        for k in 0..10_000 {
            let r = l.physics(&[0.0; 3]);
            l.control(&r, &rf, None);
            if k > 2000 {
                let x = l.truth();
                s2 += x[0].powi(2) + x[1].powi(2) + (x[2] + 1.0).powi(2);
                n += 1.0;
            }
        }
        let rms = (s2 / n).sqrt();
        assert!(rms < 0.01, "rms {rms}");
    }

    /// A GNSS-class hover on the INS (10 Hz, 0.5 m, 0.05 m/s, 150 ms): the RMS of the fused
    /// roll/pitch error after 10 s (rad) and the worst position error (m).
    fn gnss_hover(seed: u64) -> (f64, f64) {
        let mut sp = sensors();
        sp.position_rate_hz = 10.0;
        sp.position_sigma = 0.5;
        sp.position_vel_sigma = Some(0.05);
        sp.position_delay_s = 0.15;
        sp.nav = NavKind::Ins;
        // (A horizontal accelerometer bias b cannot be told from a tilt of b / g in hover: the
        // fused attitude then carries it. The gyro's bias stays.)
        sp.accel.bias_sigma = 0.0;
        let mut l = hover_loop_with(sp, seed);
        let rf = Reference {
            p: [0.0, 0.0, -1.0],
            ..Default::default()
        };
        let (mut s2, mut n, mut worst) = (0.0, 0.0, 0.0f64);
        for k in 0..40_000 {
            let r = l.physics(&[0.0; 3]);
            let out = l.control(&r, &rf, None);
            if k > 10_000 {
                let x = l.truth();
                let e = euler(&[x[6], x[7], x[8], x[9]]);
                s2 += (out.fused[0] - e[0]).powi(2) + (out.fused[1] - e[1]).powi(2);
                n += 1.0;
                worst = worst.max((x[0].powi(2) + x[1].powi(2) + (x[2] + 1.0).powi(2)).sqrt());
            }
        }
        ((s2 / n).sqrt(), worst)
    }

    #[test]
    fn on_gnss_the_fixes_correct_the_tilt() {
        // The horizontal acceleration error the INS learns is handed to the attitude as a
        // tilt correction; the accelerometer (which sees the thrust) is not used for it.
        // Measured: 0.24 and 0.41 deg RMS, 0.14 and 0.18 m; with the correction's sign
        // reversed the vehicle is lost (14 m off), without the correction the 0.5 deg/s gyro
        // bias tilts the estimate by 15 deg RMS.
        for seed in [1, 2] {
            let (tilt, worst) = gnss_hover(seed);
            assert!(
                tilt < 1.0f64.to_radians(),
                "seed {seed}: tilt error {} deg",
                tilt.to_degrees()
            );
            assert!(worst < 1.0, "seed {seed}: position error {worst} m");
        }
    }

    #[test]
    fn steps_to_a_new_position() {
        let mut l = hover_loop(4);
        let rf = Reference {
            p: [0.5, -0.3, -1.5],
            yaw: 0.5,
            ..Default::default()
        };
        for _ in 0..8000 {
            let r = l.physics(&[0.0; 3]);
            l.control(&r, &rf, None);
        }
        let x = l.truth();
        assert!(
            (x[0] - 0.5).abs() < 0.05 && (x[1] + 0.3).abs() < 0.05 && (x[2] + 1.5).abs() < 0.05,
            "{:?}",
            &x[..3]
        );
        assert!((euler(&x[6..10])[2] - 0.5).abs() < 0.05);
    }

    #[test]
    fn allocate_inverts_wrench() {
        let v = small();
        let u = v.allocate(1.0, &[1e-3, -5e-4, 2e-4]);
        let (t, tau) = v.wrench(&u);
        assert!((t - 1.0).abs() < 1e-9);
        assert!(
            (tau[0] - 1e-3).abs() < 1e-9
                && (tau[1] + 5e-4).abs() < 1e-9
                && (tau[2] - 2e-4).abs() < 1e-9
        );
    }
}

#[cfg(test)]
mod paper_spec_tests {
    use super::SensorSpec;

    #[test]
    fn paper_sensor_spec_is_the_presets() {
        let toml = include_str!("../../../python/imuguard/vehicles/presets/paper.toml");
        // The value of `key` in table `[sensors.<table>]`.
        let get = |table: &str, key: &str| -> f64 {
            let head = format!("[sensors.{table}]");
            let body = &toml[toml.find(&head).unwrap_or_else(|| panic!("{head}")) + head.len()..];
            let body = &body[..body.find("\n[").unwrap_or(body.len())];
            let line = body
                .lines()
                .find(|l| l.starts_with(&format!("{key} = ")))
                .unwrap_or_else(|| panic!("{table}.{key}"));
            line.split('=')
                .nth(1)
                .unwrap()
                .split('#')
                .next()
                .unwrap()
                .trim()
                .parse()
                .unwrap()
        };
        let s = SensorSpec::paper();
        assert_eq!(s.gyro.noise_density, get("gyro", "noise_density"));
        assert_eq!(s.gyro.bias_sigma, get("gyro", "bias_initial_sigma"));
        assert_eq!(s.gyro.bias_random_walk, get("gyro", "bias_random_walk"));
        assert_eq!(s.gyro.full_scale, get("gyro", "full_scale"));
        assert_eq!(s.accel.noise_density, get("accel", "noise_density"));
        assert_eq!(s.accel.bias_sigma, get("accel", "calibrated_bias_sigma"));
        assert_eq!(s.accel.bias_random_walk, get("accel", "bias_random_walk"));
        assert_eq!(s.accel.full_scale, get("accel", "full_scale"));
        assert_eq!(s.attitude_rate_hz, get("attitude", "rate_hz"));
        assert_eq!(s.heading_rate_hz, get("heading", "rate_hz"));
        assert_eq!(s.heading_sigma, get("heading", "noise_sigma"));
        assert_eq!(s.position_rate_hz, get("position", "rate_hz"));
        assert_eq!(s.position_delay_s, get("position", "delay_s"));
        assert_eq!(s.position_sigma, get("position", "noise_sigma"));
    }
}
