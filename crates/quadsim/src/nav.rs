//! The simulated flight software's position and velocity estimate, the input of its
//! position loop (NED, m and m/s).
//!
//! - [`Nav::Fixes`]: an alpha-beta filter on the delivered fixes, extrapolated at constant
//!   velocity between them (the fix's own age included). No IMU: what the paper's lab setup
//!   flies on (100 Hz-class motion capture, a few ms old). The default for `mocap`.
//! - [`Nav::Ins`]: what an autopilot flies on outdoors: the accelerometer, rotated by the
//!   attitude the controller uses, integrated at every tick, and corrected by each fix at
//!   its measurement time (a delayed-fusion horizon, as PX4's EKF2 and ArduPilot's EKF3 do):
//!   the state at the fix's time is taken from a history, the correction is applied to the
//!   current state. Three states per axis (position, velocity, accelerometer bias), a
//!   steady-state Kalman gain for the fix interval and the sensor's noise, with its velocity
//!   when it reports one. On the horizontal axes the bias is the attitude's tilt error times
//!   g: after each fix it is handed to the attitude, which rotates by it (an error-state
//!   reset; the attitude filter then integrates the gyro only, as an autopilot's EKF does
//!   once it has GNSS). While the controller's attitude comes from elsewhere (the guard's
//!   recovery, after an IMU isolation) the accelerometer is not used: the filter is driven
//!   by the acceleration the controller commanded (thrust along the attitude it flies on,
//!   plus gravity), with a process noise to match.

use std::collections::VecDeque;

/// Acceleration uncertainty of the INS prediction, m/s^2 per sqrt(s) (white). Not the
/// accelerometer's noise (0.004): the drag, the wind's gusts and the vibration the
/// accelerometer does not measure as the model expects. Measured on the paper vehicle in
/// hover, 0.5 m/s gusts, `gnss` (fused tilt error RMS / position error RMS, median of 10):
/// 0.1 gives 0.35 deg / 0.12 m with [`TILT_WALK`] 0.1; 0.35 gives 0.48 deg; with 0.03 of
/// tilt walk, 1.3 deg. Before the filter corrected the tilt (the attitude from a
/// complementary filter on the accelerometer, which on a multirotor sees the thrust), 0.35
/// was needed, the fused tilt was 1.5 deg off, and some flights fell into a 0.5 Hz
/// oscillation of 15 deg.
pub const INS_ACCEL_NOISE: f64 = 0.1;
/// The same while the filter is driven by the commanded acceleration (no accelerometer):
/// the thrust model's and the wind's errors, m/s^2 per sqrt(s) (an estimate: 0.5 m/s gusts
/// through the paper vehicle's drag give about 0.2 m/s^2).
pub const MODEL_ACCEL_NOISE: f64 = 1.0;
/// Accelerometer bias random walk of the filter, m/s^3 per sqrt(s) (PX4 EKF2's
/// `EKF2_ABL_NOISE` default is 3e-3).
pub const BIAS_WALK: f64 = 3.0e-3;
/// The horizontal axes' bias walk, m/s^3 per sqrt(s): there the bias state is the tilt error
/// of the attitude the accelerometer is rotated with (times g), which the attitude takes
/// after each fix ([`InsNav::take_tilt`]); it wanders with the gyro's bias and noise as the
/// attitude integrates them (0.01 rad per sqrt(s); the tilt settles in about 3 s).
pub const TILT_WALK: f64 = 0.1;
/// The history kept for the fixes' delays, s.
pub const HISTORY_S: f64 = 0.5;

/// One fix as the flight software receives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    /// Measurement time, s.
    pub t: f64,
    /// Position, m NED.
    pub p: [f64; 3],
    /// Velocity, m/s NED, when the sensor reports one.
    pub v: Option<[f64; 3]>,
}

/// The estimate the position loop uses.
#[derive(Clone, Debug)]
pub enum Nav {
    /// Alpha-beta filter on the fixes, no IMU.
    Fixes(AlphaBeta),
    /// Accelerometer integrated, fixes fused at their measurement time.
    Ins(Box<InsNav>),
}

impl Nav {
    /// Position and velocity at the current tick.
    pub fn state(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Nav::Fixes(f) => (f.p_est, f.v_est),
            Nav::Ins(f) => (f.p, f.v),
        }
    }
}

/// The alpha-beta filter (gains 0.6 and 0.25 per fix).
#[derive(Clone, Debug)]
pub struct AlphaBeta {
    p_est: [f64; 3],
    v_est: [f64; 3],
    last_fix_t: Option<f64>,
    last_fix: [f64; 3],
}

impl AlphaBeta {
    /// At rest at `p0`.
    pub fn new(p0: [f64; 3]) -> Self {
        AlphaBeta {
            p_est: p0,
            v_est: [0.0; 3],
            last_fix_t: None,
            last_fix: p0,
        }
    }

    /// A tick at time `t`, with the fix delivered on it (if any).
    pub fn tick(&mut self, t: f64, fix: Option<&Fix>) {
        if let Some(fx) = fix {
            if let Some(t0) = self.last_fix_t {
                let h = fx.t - t0;
                if h > 0.0 {
                    for i in 0..3 {
                        let pred = self.last_fix[i] + self.v_est[i] * h;
                        let e = fx.p[i] - pred;
                        self.last_fix[i] = pred + 0.6 * e;
                        self.v_est[i] += 0.25 * e / h;
                    }
                }
            } else {
                self.last_fix = fx.p;
            }
            self.last_fix_t = Some(fx.t);
        }
        if let Some(t0) = self.last_fix_t {
            for i in 0..3 {
                self.p_est[i] = self.last_fix[i] + self.v_est[i] * (t - t0);
            }
        }
    }
}

/// Steady-state gains of the three-state filter (position, velocity, bias) per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains3 {
    /// Gain of a position innovation on (p, v, b).
    pub pos: [f64; 3],
    /// Gains of a (position, velocity) innovation pair on (p, v, b), when the sensor
    /// reports velocity: `[state][measurement]`.
    pub pos_vel: [[f64; 2]; 3],
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn transpose(a: &M3) -> M3 {
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = a[j][i];
        }
    }
    t
}

impl Gains3 {
    /// The steady-state Kalman gains for fixes every `h` s with white position noise
    /// `sigma_p` (m) and velocity noise `sigma_v` (m/s; None: position only), for an
    /// acceleration uncertainty `q_acc` (m/s^2 per sqrt(s)) and a bias walk `q_bias`
    /// (m/s^3 per sqrt(s)). The Riccati recursion is iterated until it settles.
    pub fn steady(h: f64, sigma_p: f64, sigma_v: Option<f64>, q_acc: f64, q_bias: f64) -> Self {
        let f: M3 = [[1.0, h, -0.5 * h * h], [0.0, 1.0, -h], [0.0, 0.0, 1.0]];
        let qa = q_acc * q_acc;
        let qb = q_bias * q_bias;
        // White acceleration noise integrated over h, and the bias walk.
        let q: M3 = [
            [qa * h * h * h / 3.0, qa * h * h / 2.0, 0.0],
            [qa * h * h / 2.0, qa * h, 0.0],
            [0.0, 0.0, qb * h],
        ];
        let rp = sigma_p * sigma_p;
        let ft = transpose(&f);
        let run = |with_vel: Option<f64>| -> [[f64; 2]; 3] {
            let mut p: M3 = [[rp, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.1]];
            let mut k = [[0.0; 2]; 3];
            for _ in 0..5000 {
                // Predict.
                let fp = mul(&f, &p);
                let mut pp = mul(&fp, &ft);
                for i in 0..3 {
                    for j in 0..3 {
                        pp[i][j] += q[i][j];
                    }
                }
                // Update with H = [1 0 0] (and [0 1 0]).
                match with_vel {
                    None => {
                        let s = pp[0][0] + rp;
                        for i in 0..3 {
                            k[i] = [pp[i][0] / s, 0.0];
                        }
                    }
                    Some(sv) => {
                        let rv = sv * sv;
                        let (a, b, c, d) = (pp[0][0] + rp, pp[0][1], pp[1][0], pp[1][1] + rv);
                        let det = a * d - b * c;
                        let inv = [[d / det, -b / det], [-c / det, a / det]];
                        for i in 0..3 {
                            let (x, y) = (pp[i][0], pp[i][1]);
                            k[i] = [x * inv[0][0] + y * inv[1][0], x * inv[0][1] + y * inv[1][1]];
                        }
                    }
                }
                // P = (I - K H) P-.
                let mut next = pp;
                for i in 0..3 {
                    for j in 0..3 {
                        next[i][j] = pp[i][j] - k[i][0] * pp[0][j] - k[i][1] * pp[1][j];
                    }
                }
                p = next;
            }
            k
        };
        let kp = run(None);
        let pos_vel = match sigma_v {
            Some(sv) => run(Some(sv)),
            None => [[0.0; 2]; 3],
        };
        Gains3 {
            pos: [kp[0][0], kp[1][0], kp[2][0]],
            pos_vel,
        }
    }
}

/// The INS filter.
#[derive(Clone, Debug)]
pub struct InsNav {
    p: [f64; 3],
    v: [f64; 3],
    /// Accelerometer bias estimate, NED m/s^2.
    b: [f64; 3],
    /// (time, p, v) of the recent ticks, oldest first.
    history: VecDeque<(f64, [f64; 3], [f64; 3])>,
    cap: usize,
    /// Gains with the accelerometer (horizontal axes: the bias is the attitude's tilt error
    /// times g; vertical: the accelerometer's bias), and with the commanded acceleration.
    imu: Gains3,
    imu_z: Gains3,
    model: Gains3,
    /// The horizontal bias not yet handed to the attitude, NED m/s^2 (removed from the input
    /// until it is).
    tilt: [f64; 2],
    has_velocity: bool,
}

impl InsNav {
    /// At rest at `p0`, for a loop of `dt` s and fixes at `rate_hz` with noises `sigma_p`
    /// (m) and `sigma_v` (m/s, None without velocity).
    pub fn new(p0: [f64; 3], dt: f64, rate_hz: f64, sigma_p: f64, sigma_v: Option<f64>) -> Self {
        let h = 1.0 / rate_hz;
        // A noise-free sensor would make the gains singular: floor it at 0.1 mm, 1 mm/s.
        let sp = sigma_p.max(1e-4);
        let sv = sigma_v.map(|s| s.max(1e-3));
        InsNav {
            p: p0,
            v: [0.0; 3],
            b: [0.0; 3],
            history: VecDeque::new(),
            cap: ((HISTORY_S / dt).ceil() as usize).max(1),
            imu: Gains3::steady(h, sp, sv, INS_ACCEL_NOISE, TILT_WALK),
            imu_z: Gains3::steady(h, sp, sv, INS_ACCEL_NOISE, BIAS_WALK),
            model: Gains3::steady(h, sp, sv, MODEL_ACCEL_NOISE, 0.0),
            tilt: [0.0; 2],
            has_velocity: sv.is_some(),
        }
    }

    /// The gains in use with the accelerometer.
    pub fn gains(&self) -> &Gains3 {
        &self.imu
    }

    /// One tick of `dt` s to time `t`: `accel` is the acceleration in NED with gravity
    /// (m/s^2), from the accelerometer (`from_imu`, its bias then removed) or the commanded
    /// one; then the fix delivered on this tick, if any.
    pub fn tick(&mut self, t: f64, dt: f64, accel: &[f64; 3], from_imu: bool, fix: Option<&Fix>) {
        for i in 0..3 {
            let a = if from_imu {
                accel[i] - self.b[i] - if i < 2 { self.tilt[i] } else { 0.0 }
            } else {
                accel[i]
            };
            if a.is_finite() {
                self.p[i] += self.v[i] * dt + 0.5 * a * dt * dt;
                self.v[i] += a * dt;
            }
        }
        if self.history.len() == self.cap {
            self.history.pop_front();
        }
        self.history.push_back((t, self.p, self.v));
        let Some(fx) = fix else {
            return;
        };
        if !fx.p.iter().all(|x| x.is_finite()) {
            return;
        }
        // The state at the fix's time: the newest history entry not after it.
        let (ph, vh) = match self.history.iter().rev().find(|e| e.0 <= fx.t + 1e-9) {
            Some(e) => (e.1, e.2),
            None => match self.history.front() {
                Some(e) => (e.1, e.2),
                None => (self.p, self.v),
            },
        };
        let gains = |i: usize| match (from_imu, i) {
            (false, _) => &self.model,
            (true, 2) => &self.imu_z,
            (true, _) => &self.imu,
        };
        let vel =
            fx.v.filter(|v| self.has_velocity && v.iter().all(|x| x.is_finite()));
        // The corrections at the fix's time, then carried to each later time `s` after it as
        // the filter's own dynamics carry them: position `dp + dv s - db s^2 / 2`, velocity
        // `dv - db s` (the bias is subtracted from the input).
        let mut dp = [0.0; 3];
        let mut dv = [0.0; 3];
        let mut db = [0.0; 3];
        for i in 0..3 {
            let ep = fx.p[i] - ph[i];
            let g = gains(i);
            let (kp, kv, kb) = match vel {
                Some(v) => {
                    let ev = v[i] - vh[i];
                    (
                        g.pos_vel[0][0] * ep + g.pos_vel[0][1] * ev,
                        g.pos_vel[1][0] * ep + g.pos_vel[1][1] * ev,
                        g.pos_vel[2][0] * ep + g.pos_vel[2][1] * ev,
                    )
                }
                None => (g.pos[0] * ep, g.pos[1] * ep, g.pos[2] * ep),
            };
            dp[i] = kp;
            dv[i] = kv;
            // (Driven by the commanded acceleration there is no bias to learn.)
            db[i] = if from_imu { kb } else { 0.0 };
        }
        for i in 0..3 {
            self.b[i] += db[i];
        }
        // The horizontal bias is the attitude's tilt error: handed to the attitude (which
        // rotates by it, [`InsNav::take_tilt`]) and cleared here, an error-state reset.
        for i in 0..2 {
            self.tilt[i] += self.b[i];
            self.b[i] = 0.0;
        }
        let carry = |s: f64, i: usize| (dp[i] + dv[i] * s - 0.5 * db[i] * s * s, dv[i] - db[i] * s);
        let s = (t - fx.t).max(0.0);
        for i in 0..3 {
            let (cp, cv) = carry(s, i);
            self.p[i] += cp;
            self.v[i] += cv;
        }
        // The history after the fix moves with the correction, so a later fix compares with
        // it (entries before it are not read again: fixes arrive in order).
        for e in self.history.iter_mut().filter(|e| e.0 >= fx.t) {
            let se = e.0 - fx.t;
            for i in 0..3 {
                let (cp, cv) = carry(se, i);
                e.1[i] += cp;
                e.2[i] += cv;
            }
        }
    }

    /// The share `frac` (0 to 1) of the horizontal acceleration error learned and not yet
    /// taken (NED m/s^2, north and east): the tilt error of the attitude the accelerometer
    /// is rotated with, times g (and the accelerometer's horizontal bias, which in hover
    /// cannot be told from it). The caller rotates its attitude by it
    /// ([`crate::sensors::Mahony::correct_tilt`]); the rest stays removed from the input.
    pub fn take_tilt(&mut self, frac: f64) -> [f64; 2] {
        let f = frac.clamp(0.0, 1.0);
        let out = [f * self.tilt[0], f * self.tilt[1]];
        self.tilt[0] -= out[0];
        self.tilt[1] -= out[1];
        out
    }

    /// Position, velocity and accelerometer bias estimates (the filter's, every correction
    /// applied).
    pub fn estimate(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let b = [
            self.b[0] + self.tilt[0],
            self.b[1] + self.tilt[1],
            self.b[2],
        ];
        (self.p, self.v, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_are_those_of_a_stable_filter_and_trust_a_better_sensor_more() {
        let rtk = Gains3::steady(0.1, 0.01, None, INS_ACCEL_NOISE, BIAS_WALK);
        let gnss = Gains3::steady(0.1, 0.5, None, INS_ACCEL_NOISE, BIAS_WALK);
        for g in [rtk, gnss] {
            assert!(g.pos.iter().all(|k| k.is_finite()));
            assert!(g.pos[0] > 0.0 && g.pos[0] < 1.0, "{:?}", g);
            assert!(g.pos[1] > 0.0, "{:?}", g);
        }
        assert!(rtk.pos[0] > 2.0 * gnss.pos[0], "{rtk:?} {gnss:?}");
        // With a velocity measurement the velocity follows it.
        let v = Gains3::steady(0.1, 0.5, Some(0.05), INS_ACCEL_NOISE, BIAS_WALK);
        assert!(v.pos_vel[1][1] > 0.2 && v.pos_vel[1][1] < 1.0, "{v:?}");
    }

    /// A flight of sinusoidal acceleration with delayed, noise-free fixes every 0.1 s and a
    /// 0.2 m/s^2 accelerometer bias: the worst position error after 40 s and the bias
    /// estimate at 60 s.
    fn fly(delay: f64, with_vel: bool, stamp_on_arrival: bool) -> (f64, f64) {
        let dt = 1e-3;
        let rate = 10.0;
        let mut nav = InsNav::new(
            [0.0; 3],
            dt,
            rate,
            0.01,
            if with_vel { Some(0.05) } else { None },
        );
        let bias = 0.2;
        let mut worst = 0.0f64;
        let mut fixes: VecDeque<Fix> = VecDeque::new();
        for k in 1..=60_000 {
            let t = k as f64 * dt;
            let a_true = 0.3 * (0.5 * t).sin();
            // Truth: x(t) with acceleration a_true (starting at rest).
            let x = 0.6 * t - 1.2 * (0.5 * t).sin();
            let vx = 0.3 / 0.5 * (1.0 - (0.5 * t).cos());
            if k % 100 == 0 {
                fixes.push_back(Fix {
                    t,
                    p: [x, 0.0, 0.0],
                    v: Some([vx, 0.0, 0.0]),
                });
            }
            let mut fix = match fixes.front() {
                Some(f) if f.t <= t - delay + 1e-9 => fixes.pop_front(),
                _ => None,
            };
            if stamp_on_arrival {
                if let Some(f) = fix.as_mut() {
                    f.t = t;
                }
            }
            nav.tick(t, dt, &[a_true + bias, 0.0, 0.0], true, fix.as_ref());
            if t > 40.0 {
                worst = worst.max((nav.p[0] - x).abs());
            }
        }
        (worst, nav.estimate().2[0])
    }

    #[test]
    fn follows_the_truth_through_a_delay_and_learns_the_bias() {
        for with_vel in [false, true] {
            let (err, b) = fly(0.15, with_vel, false);
            // (Measured: 6 mm, and the bias 0.08 of 0.2 after 60 s: its walk is small
            // beside the acceleration noise, so it is learned slowly, in the right sense.)
            assert!(err < 0.015, "with velocity {with_vel}: error {err}");
            assert!(b > 0.04 && b < 0.22, "with velocity {with_vel}: bias {b}");
        }
    }

    #[test]
    fn the_fix_is_fused_at_its_measurement_time() {
        // The same flight, each fix taken as measured on its arrival: the 0.15 s delay
        // turns into errors of velocity x delay (up to 0.18 m here), far beyond the ones
        // with the history.
        let (good, _) = fly(0.15, false, false);
        let (late, _) = fly(0.15, false, true);
        assert!(late > 5.0 * good && late > 0.02, "{good} {late}");
    }
}
