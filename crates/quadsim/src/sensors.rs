//! Sensor models of the simulator: a MEMS IMU (gyro and accelerometer with white noise,
//! turn-on bias, bias random walk and full-scale clipping), the onboard attitude fusion
//! (Mahony complementary filter on the possibly attacked IMU samples, with the compass
//! correcting yaw) and a delay line for the motion-capture position.
//!
//! Units: rad/s, m/s^2 (specific force, FRD), rad, s.

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::collections::VecDeque;

/// Error model of one 3-axis inertial channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseSpec {
    /// White-noise density, unit/sqrt(Hz) (rad/s/sqrt(Hz) or m/s^2/sqrt(Hz)).
    pub noise_density: f64,
    /// Standard deviation of the turn-on bias, unit.
    pub bias_sigma: f64,
    /// Bias random walk, unit/s/sqrt(Hz) (i.e. per sqrt(s)).
    pub bias_random_walk: f64,
    /// Full-scale range: readings clip at +-this, unit.
    pub full_scale: f64,
}

impl NoiseSpec {
    fn validate(&self, name: &'static str) -> Result<(), crate::InvalidVehicle> {
        let ok = [self.noise_density, self.bias_sigma, self.bias_random_walk]
            .iter()
            .all(|v| v.is_finite() && *v >= 0.0)
            && self.full_scale.is_finite()
            && self.full_scale > 0.0;
        if ok {
            Ok(())
        } else {
            Err(crate::InvalidVehicle(name))
        }
    }
}

/// A gyro + accelerometer pair sampled at `rate_hz`.
#[derive(Clone, Debug)]
pub struct Imu {
    gyro: NoiseSpec,
    accel: NoiseSpec,
    dt: f64,
    gyro_bias: [f64; 3],
    accel_bias: [f64; 3],
    rng: Xoshiro256PlusPlus,
}

impl Imu {
    /// A new IMU; its turn-on biases are drawn from `seed`.
    pub fn new(
        gyro: NoiseSpec,
        accel: NoiseSpec,
        rate_hz: f64,
        seed: u64,
    ) -> Result<Self, crate::InvalidVehicle> {
        gyro.validate("gyro")?;
        accel.validate("accel")?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(crate::InvalidVehicle("imu rate_hz"));
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut draw = |s: f64| -> [f64; 3] {
            let mut b = [0.0; 3];
            for v in &mut b {
                let n: f64 = StandardNormal.sample(&mut rng);
                *v = s * n;
            }
            b
        };
        let gyro_bias = draw(gyro.bias_sigma);
        let accel_bias = draw(accel.bias_sigma);
        Ok(Imu {
            gyro,
            accel,
            dt: 1.0 / rate_hz,
            gyro_bias,
            accel_bias,
            rng,
        })
    }

    /// Current biases `(gyro, accel)`.
    pub fn biases(&self) -> ([f64; 3], [f64; 3]) {
        (self.gyro_bias, self.accel_bias)
    }

    fn channel(
        rng: &mut Xoshiro256PlusPlus,
        spec: &NoiseSpec,
        bias: &mut [f64; 3],
        truth: &[f64; 3],
        dt: f64,
    ) -> [f64; 3] {
        let white = spec.noise_density / dt.sqrt();
        let walk = spec.bias_random_walk * dt.sqrt();
        let mut out = [0.0; 3];
        for k in 0..3 {
            let n1: f64 = StandardNormal.sample(&mut *rng);
            let n2: f64 = StandardNormal.sample(&mut *rng);
            bias[k] += walk * n1;
            out[k] = (truth[k] + bias[k] + white * n2).clamp(-spec.full_scale, spec.full_scale);
        }
        out
    }

    /// One sample from the true body rate (rad/s) and specific force (m/s^2), FRD.
    pub fn sample(&mut self, omega: &[f64; 3], specific_force: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
        let g = Self::channel(
            &mut self.rng,
            &self.gyro,
            &mut self.gyro_bias,
            omega,
            self.dt,
        );
        let a = Self::channel(
            &mut self.rng,
            &self.accel,
            &mut self.accel_bias,
            specific_force,
            self.dt,
        );
        (g, a)
    }
}

/// Onboard attitude fusion: Mahony's explicit complementary filter on SO(3) (Mahony, Hamel,
/// Pflimlin 2008) with a unit quaternion. The accelerometer's direction corrects roll and
/// pitch (proportional gain `kp`, integral gain `ki` estimating the gyro bias); the compass
/// heading corrects yaw with gain `k_yaw`. Its inputs are the flight software's readings, so
/// an attacked gyro or accelerometer corrupts its output as on a real vehicle.
#[derive(Clone, Debug)]
pub struct Mahony {
    q: [f64; 4],
    bias: [f64; 3],
    kp: f64,
    ki: f64,
    k_yaw: f64,
}

impl Mahony {
    /// Start at attitude `q0` with gains (1/s).
    pub fn new(q0: [f64; 4], kp: f64, ki: f64, k_yaw: f64) -> Self {
        Mahony {
            q: q0,
            bias: [0.0; 3],
            kp,
            ki,
            k_yaw,
        }
    }

    /// Current attitude estimate.
    pub fn quaternion(&self) -> [f64; 4] {
        self.q
    }

    /// Current gyro-bias estimate, rad/s.
    pub fn gyro_bias(&self) -> [f64; 3] {
        self.bias
    }

    /// One update over `dt` s with gyro (rad/s) and accelerometer (m/s^2) readings, FRD.
    pub fn update(&mut self, gyro: &[f64; 3], accel: &[f64; 3], dt: f64) {
        let [w, x, y, z] = self.q;
        let r = crate::rot(w, x, y, z);
        // Measured "up" in the body frame: accel/|accel| (at rest the specific force is
        // R^T [0, 0, -g], pointing up); the estimate's up is R^T [0, 0, -1]. Mahony's
        // correction is measured x estimated.
        let n = (accel[0] * accel[0] + accel[1] * accel[1] + accel[2] * accel[2]).sqrt();
        let mut e = [0.0; 3];
        if n > 1e-6 && n.is_finite() {
            let m = [accel[0] / n, accel[1] / n, accel[2] / n];
            let v = [-r[2][0], -r[2][1], -r[2][2]];
            e = [
                m[1] * v[2] - m[2] * v[1],
                m[2] * v[0] - m[0] * v[2],
                m[0] * v[1] - m[1] * v[0],
            ];
        }
        let mut om = [0.0; 3];
        for k in 0..3 {
            if self.ki > 0.0 {
                self.bias[k] -= self.ki * e[k] * dt;
            }
            om[k] = gyro[k] - self.bias[k] + self.kp * e[k];
        }
        self.integrate(&om, dt);
    }

    /// One update over `dt` s on the gyro alone (the tilt corrected from elsewhere,
    /// [`Mahony::correct_tilt`]).
    pub fn propagate(&mut self, gyro: &[f64; 3], dt: f64) {
        let om = [
            gyro[0] - self.bias[0],
            gyro[1] - self.bias[1],
            gyro[2] - self.bias[2],
        ];
        self.integrate(&om, dt);
    }

    /// Rotate the estimate by the world-frame tilt correction `phi` (rad, about north and
    /// east), and move the gyro-bias estimate as the accelerometer's correction would
    /// (by `ki / kp` of the rotation, per second).
    pub fn correct_tilt(&mut self, phi: [f64; 2]) {
        if !(phi[0].is_finite() && phi[1].is_finite()) {
            return;
        }
        let [w, x, y, z] = self.q;
        let r = crate::rot(w, x, y, z);
        // The rotation in the body frame: R^T phi.
        let k = if self.kp > 0.0 {
            self.ki / self.kp
        } else {
            0.0
        };
        for i in 0..3 {
            let pb = r[0][i] * phi[0] + r[1][i] * phi[1];
            self.bias[i] -= k * pb;
        }
        // q <- [1, phi / 2] (x) q (world frame), normalised.
        let (a, b) = (0.5 * phi[0], 0.5 * phi[1]);
        self.set_normalised([
            w - a * x - b * y,
            x + a * w + b * z,
            y + b * w - a * z,
            z + a * y - b * x,
        ]);
    }

    /// A compass heading `yaw` (rad): pull the estimate's yaw towards it with gain `k_yaw`
    /// over `dt` s, a rotation about the world vertical.
    pub fn correct_yaw(&mut self, yaw: f64, dt: f64) {
        let cur = crate::euler(&self.q)[2];
        let mut d = yaw - cur;
        d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        let a = (self.k_yaw * dt).min(1.0) * d;
        let (s, c) = (0.5 * a).sin_cos();
        // World-frame rotation about z: q <- [c, 0, 0, s] (x) q.
        let [w, x, y, z] = self.q;
        self.q = [c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w];
    }

    fn integrate(&mut self, om: &[f64; 3], dt: f64) {
        let [w, x, y, z] = self.q;
        let (p, q, r) = (om[0], om[1], om[2]);
        let n = [
            w + 0.5 * dt * (-x * p - y * q - z * r),
            x + 0.5 * dt * (w * p + y * r - z * q),
            y + 0.5 * dt * (w * q - x * r + z * p),
            z + 0.5 * dt * (w * r + x * q - y * p),
        ];
        self.set_normalised(n);
    }

    /// Take `n` as the attitude, normalised; a zero or non-finite one (an attack can send
    /// any reading) keeps the last good attitude.
    fn set_normalised(&mut self, mut n: [f64; 4]) {
        let norm = n.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.0 && norm.is_finite() {
            for v in &mut n {
                *v /= norm;
            }
            self.q = n;
        }
    }
}

/// A transport delay: values go in with their time and come out `delay` s later.
#[derive(Clone, Debug)]
pub struct DelayLine<T> {
    delay: f64,
    queue: VecDeque<(f64, T)>,
}

impl<T: Clone> DelayLine<T> {
    /// A delay of `delay` s (>= 0).
    pub fn new(delay: f64) -> Self {
        DelayLine {
            delay: delay.max(0.0),
            queue: VecDeque::new(),
        }
    }

    /// Enqueue `value` measured at `t`.
    pub fn push(&mut self, t: f64, value: T) {
        self.queue.push_back((t, value));
    }

    /// The newest value measured at or before `now - delay`, with its measurement time, and
    /// drop older ones. `None` until the first value is old enough.
    pub fn pop_ready(&mut self, now: f64) -> Option<(f64, T)> {
        let mut out = None;
        while let Some((t, _)) = self.queue.front() {
            if *t <= now - self.delay + 1e-12 {
                out = self.queue.pop_front();
            } else {
                break;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{euler, quat};

    fn mpu6050() -> (NoiseSpec, NoiseSpec) {
        (
            NoiseSpec {
                noise_density: 8.7266e-5,
                bias_sigma: 0.0087,
                bias_random_walk: 1.75e-4,
                full_scale: 34.9066,
            },
            NoiseSpec {
                noise_density: 3.9227e-3,
                bias_sigma: 0.196,
                bias_random_walk: 4.9e-3,
                full_scale: 156.906,
            },
        )
    }

    #[test]
    fn imu_noise_matches_its_density_and_clips() {
        let (g, mut a) = mpu6050();
        a.bias_sigma = 0.0;
        a.bias_random_walk = 0.0;
        let mut imu = Imu::new(g, a, 1000.0, 1).unwrap();
        let n = 100_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let (_, acc) = imu.sample(&[0.0; 3], &[0.0, 0.0, -9.80665]);
            s += acc[0];
            s2 += acc[0] * acc[0];
        }
        let sd = (s2 / n as f64 - (s / n as f64).powi(2)).sqrt();
        let want = 3.9227e-3 * 1000f64.sqrt();
        assert!((sd / want - 1.0).abs() < 0.02, "{sd} vs {want}");
        let (gy, _) = imu.sample(&[100.0, -100.0, 0.0], &[0.0; 3]);
        assert_eq!(gy[0], 34.9066);
        assert_eq!(gy[1], -34.9066);
    }

    #[test]
    fn mahony_converges_to_a_static_tilt_and_tracks_yaw() {
        let truth = quat(0.2, -0.1, 0.7);
        let r = crate::rot(truth[0], truth[1], truth[2], truth[3]);
        // Specific force at rest: R^T [0, 0, -g].
        let sf = [-9.80665 * r[2][0], -9.80665 * r[2][1], -9.80665 * r[2][2]];
        let mut f = Mahony::new([1.0, 0.0, 0.0, 0.0], 2.0, 0.3, 1.0);
        // 40 s at 400 Hz: the integral term needs tens of seconds to learn the bias.
        for k in 0..16_000 {
            f.update(&[0.01, -0.02, 0.0], &sf, 2.5e-3); // biased gyro, vehicle at rest
            if k % 4 == 0 {
                f.correct_yaw(0.7, 1e-2);
            }
        }
        let e = euler(&f.quaternion());
        assert!(
            (e[0] - 0.2).abs() < 2e-3 && (e[1] + 0.1).abs() < 2e-3 && (e[2] - 0.7).abs() < 1e-2,
            "{e:?}"
        );
        let b = f.gyro_bias();
        assert!(
            (b[0] - 0.01).abs() < 2e-3 && (b[1] + 0.02).abs() < 2e-3,
            "{b:?}"
        );
    }

    #[test]
    fn delay_line_releases_after_the_delay() {
        let mut d = DelayLine::new(0.025);
        d.push(0.0, 1);
        d.push(0.02, 2);
        assert_eq!(d.pop_ready(0.02), None);
        assert_eq!(d.pop_ready(0.025), Some((0.0, 1)));
        assert_eq!(d.pop_ready(0.044), None);
        assert_eq!(d.pop_ready(0.045), Some((0.02, 2)));
    }
}
