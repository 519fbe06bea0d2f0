//! The RotorPy engine's compiled closed loop (`RotorpySim`): RotorPy's dynamics, sensors and
//! SE(3) controller as ported in `quadsim::rotorpy`, the engine's onboard fusion and fix
//! delay, the compiled attacks and the guard, a block of ticks per call with the GIL released.
//!
//! One tick, in the order of the Python engine (`imuguard.rotorpy.engine`), which it
//! reproduces (`tests/test_rotorpy_compiled.py`): the wind into RotorPy's state -> motor
//! faults -> RK4 of RotorPy's dynamics -> its IMU, and its motion capture at the fix rate into
//! the delay -> the delivered fix, heading and time on the bus -> the attacks -> the fusion
//! (published at the attitude rate, on the guard clock's ticks) -> the guard -> `SE3Control`
//! on what the flight software knows -> impact -> the log row.
//!
//! RotorPy's frames stop at this file's edge: everything on the bus, the log and the guard is
//! NED/FRD (the map `(x, y, z) -> (x, -y, -z)` of `imuguard.rotorpy.frames`, its own inverse),
//! quaternions Hamilton scalar-first; motor commands normalised, PX4 order.

use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use quadsim::attacks::{Attacks, Channel};
use quadsim::rotorpy::multirotor::{self, Params};
use quadsim::rotorpy::onboard::{self, Delay, Fusion};
use quadsim::rotorpy::se3::{self, Estimate, Flat, Gains};
use quadsim::rotorpy::sensors::{Imu, Mocap};
use quadsim::rotorpy::{quat, rotors, three, State, M3, NSTATE, ROTORS, V3, W, WIND};

use crate::convert::{check_rows, out_rows, XYZ};
use crate::errors;
use crate::flight::{attack_of, CompiledAttack};
use crate::guard::{attitude_due, AttitudeClock, GuardTick, PyGuard};
use crate::layout::{bus, cols, control, diag, feedback, record, reference, truth};
use crate::sim::{check_block, logged};

/// Standard normals a tick draws: the IMU's 12 (bias walks, then noise), and on a fix tick
/// the motion capture's 12 (position, velocity, rates, attitude).
const IMU_NORMALS: usize = 12;
const MOCAP_NORMALS: usize = 12;

/// RotorPy's frames to ours and back: `(x, y, z) -> (x, -y, -z)`.
fn flip(v: V3) -> V3 {
    [v[0], -v[1], -v[2]]
}

/// Hamilton scalar-first quaternion of ZYX Euler angles (the engine's `_quat_ned_of_euler`).
fn quat_of_euler(e: V3) -> [f64; 4] {
    let (cr, sr) = ((e[0] / 2.0).cos(), (e[0] / 2.0).sin());
    let (cp, sp) = ((e[1] / 2.0).cos(), (e[1] / 2.0).sin());
    let (cy, sy) = ((e[2] / 2.0).cos(), (e[2] / 2.0).sin());
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// RotorPy's `[x, y, z, w]` to ours, `[w, x, y, z]` FRD to NED.
fn quat_to_ned(q: [f64; 4]) -> [f64; 4] {
    [q[3], q[0], -q[1], -q[2]]
}

/// Ours to RotorPy's.
fn quat_from_ned(q: [f64; 4]) -> [f64; 4] {
    [q[1], -q[2], -q[3], q[0]]
}

/// The ZYX yaw of a Hamilton quaternion (`imuguard.sim.runner.euler_of`).
fn yaw_of(q: [f64; 4]) -> f64 {
    let [w, x, y, z] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// The engine's settings beside RotorPy's.
struct Engine {
    /// For each PX4 motor, the RotorPy rotor that is it; and for each rotor, its motor.
    order: [usize; ROTORS],
    rotor_of: [usize; ROTORS],
    /// `rotor_speed_max`, rad/s: a command `u = w / w_max`.
    w_max: f64,
    /// Ticks between fixes; the rate the fused attitude is published at, Hz (on the ticks
    /// the guard's `AttitudeClock` marks fresh: the same rule); the fixes' delay, s.
    pos_every: usize,
    att_rate_hz: f64,
    delay: f64,
    dt: f64,
    /// A log row tilted past this cosine, off the reference by more than `geofence` m, or
    /// after an impact ends the flight (`imuguard.sim.runner`'s crash rules).
    cos_crash_tilt: f64,
    geofence: f64,
}

impl Engine {
    /// Rotor speeds (rad/s, RotorPy's rotor order) as our commands: `w / w_max`, PX4 order.
    fn commands(&self, speeds: &[f64; ROTORS]) -> [f64; ROTORS] {
        self.order.map(|r| speeds[r] / self.w_max)
    }
}

/// One RotorPy flight: the world, the flight software's state, the attacks.
struct Flight {
    p: Params,
    gains: Gains,
    imu: Imu,
    mocap: Mocap,
    e: Engine,
    s: State,
    cmd: [f64; ROTORS],
    bus: [f64; bus::WIDTH],
    out: [f64; control::WIDTH],
    feedback: [f64; feedback::WIDTH],
    diag: [f64; diag::WIDTH],
    fusion: Fusion,
    delay: Delay,
    held: Option<onboard::Fix>,
    attacks: Attacks,
    impact_time: f64,
}

impl Flight {
    /// Tick `k` (ending at `(k + 1) dt`) under the wind `wind` (m/s NED) and the reference
    /// row `rf`; `normal()` gives the sensors' standard normals.
    fn tick(
        &mut self,
        k: usize,
        wind: V3,
        rf: &[f64],
        guard: Option<(&mut GuardTick<'_>, AttitudeClock)>,
        normal: &mut impl FnMut() -> f64,
    ) {
        let (e, p) = (&self.e, &self.p);
        let t = (k + 1) as f64 * e.dt;
        // 1. The truth (RotorPy's world, its wind in its frame); a motor fault scales the
        // rotor's commanded speed by sqrt(E), so its thrust and torque settle at E.
        self.s[WIND..WIND + 3].copy_from_slice(&flip(wind));
        let mut cmd = self.cmd;
        if self.attacks.has(Channel::Motors) {
            let eff = self.attacks.efficiency(t);
            for r in 0..ROTORS {
                cmd[r] *= eff[e.rotor_of[r]].sqrt();
            }
        }
        self.s = multirotor::rk4(p, &self.s, &cmd, e.dt);
        let (vdot, wdot) = multirotor::accelerations(p, &self.s, &cmd);
        // 2. RotorPy's sensors, converted; the fix into the delay, the due one onto the bus.
        let (accel, gyro) = self.imu.measurement(&self.s, vdot, wdot, normal);
        let b = &mut self.bus;
        b[cols(bus::GYRO, XYZ)].copy_from_slice(&flip(gyro));
        b[cols(bus::ACCEL, XYZ)].copy_from_slice(&flip(accel));
        b[bus::HEADING_FRESH] = 0.0;
        b[bus::POSITION_FRESH] = 0.0;
        if k.is_multiple_of(e.pos_every) {
            let m = self.mocap.measurement(&self.s, normal);
            self.delay.push(onboard::Fix {
                deliver: t + e.delay,
                time: t,
                position: flip(m.x),
                velocity: flip(m.v),
                yaw: yaw_of(quat_to_ned(m.q)),
            });
        }
        if let Some(f) = self.delay.due(t) {
            self.held = Some(f);
            b[cols(bus::POSITION, XYZ)].copy_from_slice(&f.position);
            b[bus::POSITION_TIME] = f.time;
            b[bus::HEADING] = f.yaw;
            b[bus::POSITION_FRESH] = 1.0;
            b[bus::HEADING_FRESH] = 1.0;
        }
        b[bus::TIME] = t;
        // 3. The attacks, on the bus: gyro and accelerometer, a fresh heading and fix.
        let fresh = b[bus::HEADING_FRESH] != 0.0;
        for (ch, at, on) in [
            (Channel::Gyro, bus::GYRO, true),
            (Channel::Accel, bus::ACCEL, true),
            (
                Channel::Heading,
                bus::HEADING,
                fresh && self.attacks.has(Channel::Heading),
            ),
            (
                Channel::Position,
                bus::POSITION,
                b[bus::POSITION_FRESH] != 0.0,
            ),
        ] {
            if on {
                // (The heading is one column: its attack reads and writes the first of three.)
                let n = if ch == Channel::Heading { 1 } else { XYZ };
                let mut v = [0.0; XYZ];
                v[..n].copy_from_slice(&b[cols(at, n)]);
                self.attacks.apply(ch, t, &mut v);
                b[cols(at, n)].copy_from_slice(&v[..n]);
            }
        }
        // 4. The onboard fusion, published at its rate.
        let heading = fresh.then_some(b[bus::HEADING]);
        let fused = self
            .fusion
            .step(three(b, bus::GYRO), three(b, bus::ACCEL), heading, e.dt);
        if attitude_due(t, e.dt, e.att_rate_hz) {
            self.out[cols(control::FUSED, XYZ)].copy_from_slice(&fused);
        }
        // 5. The guard.
        let fb = &mut self.feedback;
        let o = &self.out;
        let (mut att, mut rates) = (three(o, control::FUSED), three(b, bus::GYRO));
        if let Some((g, clock)) = guard {
            g.step(t, clock.due(t), b, o, fb, &mut self.diag);
            if fb[feedback::USE] > 0.0 {
                (att, rates) = (three(fb, feedback::ATTITUDE), three(fb, feedback::RATES));
            }
        }
        // 6. RotorPy's controller on what the flight software knows: the delivered fix as it
        // reads it (attacked, held between fixes), the fix's velocity.
        let (x, v) = match &self.held {
            Some(f) => (three(b, bus::POSITION), f.velocity),
            None => ([0.0, 0.0, -1.0], [0.0; 3]),
        };
        let est = Estimate {
            x: flip(x),
            v: flip(v),
            q: quat_from_ned(quat_of_euler(att)),
            w: flip(rates),
        };
        let r3 = |at: usize| flip(three(rf, at));
        let flat = Flat {
            x: r3(reference::P),
            x_dot: r3(reference::V),
            x_ddot: r3(reference::A),
            yaw: -rf[reference::YAW],
            yaw_dot: 0.0,
        };
        self.cmd = se3::update(&self.gains, &est, &flat).map(|c| c.clamp(p.speed_min, e.w_max));
        self.out[cols(control::U, ROTORS)].copy_from_slice(&e.commands(&self.cmd));
        if self.s[2] < 0.0 && self.impact_time.is_nan() {
            self.impact_time = t;
        }
    }

    /// The log row of the tick just run (the layout `record`): the truth in NED/FRD (rotor
    /// states as speed over `w_max`, PX4 order), the bus, control, `rf`, diagnostics and
    /// feedback. Returns whether a crash rule trips on it.
    fn record(&self, rf: &[f64], row: &mut [f64]) -> bool {
        let s = &self.s;
        let tr = &mut row[cols(record::TRUTH, truth::WIDTH)];
        let pos = flip(three(s, 0));
        tr[cols(truth::P, XYZ)].copy_from_slice(&pos);
        tr[cols(truth::V, XYZ)].copy_from_slice(&flip(three(s, 3)));
        let q = quat_to_ned(quat(s));
        tr[cols(truth::Q, 4)].copy_from_slice(&q);
        tr[cols(truth::OMEGA, XYZ)].copy_from_slice(&flip(three(s, W)));
        tr[cols(truth::ROTORS, ROTORS)].copy_from_slice(&self.e.commands(&rotors(s)));
        row[cols(record::BUS, bus::WIDTH)].copy_from_slice(&self.bus);
        row[cols(record::CONTROL, control::WIDTH)].copy_from_slice(&self.out);
        row[cols(record::REFERENCE, rf.len())].copy_from_slice(rf);
        row[cols(record::DIAG, diag::WIDTH)].copy_from_slice(&self.diag);
        row[cols(record::FEEDBACK, feedback::WIDTH)].copy_from_slice(&self.feedback);
        let cos_tilt = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
        let off = (0..3)
            .map(|k| (pos[k] - rf[reference::P + k]).powi(2))
            .sum::<f64>()
            .sqrt();
        cos_tilt < self.e.cos_crash_tilt || off > self.e.geofence || !self.impact_time.is_nan()
    }
}

/// The value of `key` in `d`, or a `ValueError` naming it.
fn item<'py, T: for<'a> FromPyObject<'a, 'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<T>()
            .map_err(|_| errors::value(format!("{key}: not the expected number or array"))),
        None => Err(errors::value(format!("missing {key}"))),
    }
}

/// `n` numbers of `key` in `d` as an array.
fn numbers<'py, const N: usize>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<[f64; N]> {
    let v: Vec<f64> = item(d, key)?;
    v.try_into()
        .map_err(|v: Vec<f64>| errors::value(format!("{key}: {N} numbers, got {}", v.len())))
}

/// A 3 x 3 matrix of `key` in `d` (nine numbers, rows).
fn matrix<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<M3> {
    let m: [f64; 9] = numbers(d, key)?;
    Ok([[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]])
}

/// RotorPy's closed loop with the guard, compiled: the RotorPy engine's fast path.
#[pyclass(name = "RotorpySim", module = "imuguard._core")]
pub struct PyRotorpySim {
    flight: Flight,
}

#[pymethods]
impl PyRotorpySim {
    /// One flight. The dicts hold RotorPy's own numbers, read from its objects
    /// (`imuguard.rotorpy.engine._compiled_settings`; matrices as nine numbers, rows):
    /// `vehicle` (`Multirotor`), `controller` (`SE3Control`), `imu` (`Imu`), `mocap`
    /// (`MotionCapture`), and `engine`: `s0` (RotorPy's packed state, 20), `order` (per PX4
    /// motor its rotor), `pos_every`, `att_rate_hz`, `delay_s`, `dt`, `cos_crash_tilt`,
    /// `geofence`. `attacks`: `AttackSet.compiled()`'s tuples for the one vehicle; `seed`
    /// seeds their noise.
    #[new]
    fn new(
        vehicle: &Bound<'_, PyDict>,
        controller: &Bound<'_, PyDict>,
        imu: &Bound<'_, PyDict>,
        mocap: &Bound<'_, PyDict>,
        engine: &Bound<'_, PyDict>,
        attacks: Vec<CompiledAttack>,
        seed: u64,
    ) -> PyResult<Self> {
        let v = vehicle;
        let rotor_pos: [f64; 12] = numbers(v, "rotor_geometry")?;
        let p = Params {
            mass: item(v, "mass")?,
            inertia: matrix(v, "inertia")?,
            inv_inertia: matrix(v, "inv_inertia")?,
            drag: numbers(v, "drag")?,
            rotor_pos: core::array::from_fn(|i| {
                [rotor_pos[3 * i], rotor_pos[3 * i + 1], rotor_pos[3 * i + 2]]
            }),
            rotor_dir: numbers(v, "rotor_dir")?,
            k_eta: item(v, "k_eta")?,
            k_m: item(v, "k_m")?,
            k_d: item(v, "k_d")?,
            k_z: item(v, "k_z")?,
            k_h: item(v, "k_h")?,
            k_flap: item(v, "k_flap")?,
            tau_m: item(v, "tau_m")?,
            speed_min: item(v, "rotor_speed_min")?,
            speed_max: item(v, "rotor_speed_max")?,
            g: item(v, "g")?,
        };
        let c = controller;
        let tm: [f64; 16] = numbers(c, "TM_to_f")?;
        let gains = Gains {
            mass: item(c, "mass")?,
            inertia: matrix(c, "inertia")?,
            g: item(c, "g")?,
            kp_pos: numbers(c, "kp_pos")?,
            kd_pos: numbers(c, "kd_pos")?,
            kp_att: item(c, "kp_att")?,
            kd_att: item(c, "kd_att")?,
            tm_to_f: core::array::from_fn(|i| {
                [tm[4 * i], tm[4 * i + 1], tm[4 * i + 2], tm[4 * i + 3]]
            }),
            k_eta: item(c, "k_eta")?,
        };
        let imu = Imu {
            r_bs: matrix(imu, "R_BS")?,
            p_bs: numbers(imu, "p_BS")?,
            rate_scale: item(imu, "rate_scale")?,
            gravity: numbers(imu, "gravity_vector")?,
            accel_density: numbers(imu, "accel_variance")?,
            gyro_density: numbers(imu, "gyro_variance")?,
            accel_walk: numbers(imu, "accel_random_walk")?,
            gyro_walk: numbers(imu, "gyro_random_walk")?,
            accel_bias: numbers(imu, "accel_bias")?,
            gyro_bias: numbers(imu, "gyro_bias")?,
        };
        let m = mocap;
        let mocap = Mocap {
            rate_scale: item(m, "rate_scale")?,
            pos_density: numbers(m, "pos_density")?,
            vel_density: numbers(m, "vel_density")?,
            att_density: numbers(m, "att_density")?,
            rate_density: numbers(m, "rate_density")?,
        };
        let en = engine;
        let order: [usize; ROTORS] = item::<Vec<usize>>(en, "order")?
            .try_into()
            .map_err(|_| errors::value("order: 4 rotor indices"))?;
        let mut rotor_of = [usize::MAX; ROTORS];
        for (motor, &r) in order.iter().enumerate() {
            match rotor_of.get_mut(r) {
                Some(slot) if *slot == usize::MAX => *slot = motor,
                _ => {
                    return Err(errors::value(format!(
                        "order: {order:?} is not a permutation of 0..4"
                    )))
                }
            }
        }
        let every = |key: &str| -> PyResult<usize> {
            let n: usize = item(en, key)?;
            if n == 0 {
                return Err(errors::value(format!("{key} must be >= 1")));
            }
            Ok(n)
        };
        let e = Engine {
            order,
            rotor_of,
            w_max: p.speed_max,
            pos_every: every("pos_every")?,
            att_rate_hz: item(en, "att_rate_hz")?,
            delay: item(en, "delay_s")?,
            dt: item(en, "dt")?,
            cos_crash_tilt: item(en, "cos_crash_tilt")?,
            geofence: item(en, "geofence")?,
        };
        if !(e.dt > 0.0
            && e.w_max > 0.0
            && p.tau_m > 0.0
            && p.mass > 0.0
            && e.delay >= 0.0
            && e.att_rate_hz > 0.0
            && e.att_rate_hz.is_finite())
        {
            return Err(errors::value(
                "dt, rotor_speed_max, tau_m and mass must be > 0, att_rate_hz finite and > 0, delay_s >= 0",
            ));
        }
        let s: State = numbers::<NSTATE>(en, "s0")?;
        let cmd = rotors(&s);
        let list = attacks
            .iter()
            .map(attack_of)
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| errors::value(format!("attacks: {e}")))?;
        let mut out = [0.0; control::WIDTH];
        out[cols(control::U, ROTORS)].copy_from_slice(&e.commands(&cmd));
        let flight = Flight {
            p,
            gains,
            imu,
            mocap,
            e,
            s,
            cmd,
            bus: [0.0; bus::WIDTH],
            out,
            feedback: [0.0; feedback::WIDTH],
            diag: [0.0; diag::WIDTH],
            fusion: Fusion::default(),
            delay: Delay::default(),
            held: None,
            attacks: Attacks::new(&list, seed),
            impact_time: f64::NAN,
        };
        Ok(PyRotorpySim { flight })
    }

    /// The standard normals ticks `k0 .. k0 + k` draw (12 per tick, 12 more per fix tick),
    /// in the order RotorPy's `Imu` and `MotionCapture` draw them.
    fn normals_needed(&self, k0: usize, k: usize) -> usize {
        let pe = self.flight.e.pos_every;
        let fixes = (k0 + k).div_ceil(pe) - k0.div_ceil(pe);
        IMU_NORMALS * k + MOCAP_NORMALS * fixes
    }

    /// The first time (s) the vehicle went below the ground, NaN for none.
    fn impact_time(&self) -> f64 {
        self.flight.impact_time
    }

    /// Run ticks `k0 .. k0 + K` (tick `k` ends at `(k + 1) dt`). `wind` (K or 1, 3) m/s NED
    /// per tick; `reference` (K, 10) rows of `LAYOUTS["reference"]`; `normals`: the
    /// `normals_needed(k0, K)` standard normals. Writes the log row of every tick `k` with
    /// `(k + 1) % record_every == 0` or `k == ticks - 1` into row `k // record_every` of
    /// `record` (R, 1, record width), and when given every tick's diagnostics into `diag`
    /// (K, 1, width). With `stop_at_crash`, stops after the first log row a crash rule trips
    /// on. Returns `(ticks run, log rows written so far, crashed)`. GIL released.
    #[pyo3(signature = (k0, wind, reference, normals, record, ticks, record_every, guard=None, diag=None, stop_at_crash=true))]
    #[allow(clippy::too_many_arguments)]
    fn run_block<'py>(
        &mut self,
        py: Python<'py>,
        k0: usize,
        wind: PyReadonlyArray2<'py, f64>,
        reference: PyReadonlyArray2<'py, f64>,
        normals: PyReadonlyArray1<'py, f64>,
        mut record: PyReadwriteArray3<'py, f64>,
        ticks: usize,
        record_every: usize,
        mut guard: Option<PyRefMut<'py, PyGuard>>,
        mut diag: Option<PyReadwriteArray3<'py, f64>>,
        stop_at_crash: bool,
    ) -> PyResult<(usize, usize, bool)> {
        let rf = reference.as_array();
        check_rows("reference", &rf, reference::WIDTH, None)?;
        let k = rf.shape()[0];
        let w = wind.as_array();
        check_rows("wind", &w, XYZ, None)?;
        if !(w.shape()[0] == k || w.shape()[0] == 1) {
            return Err(errors::value(format!(
                "wind must have {k} or 1 rows, got {}",
                w.shape()[0]
            )));
        }
        check_block(k0, k, ticks, record_every)?;
        let need = self.normals_needed(k0, k);
        let z = normals.as_array();
        let z = z
            .as_slice()
            .ok_or_else(|| errors::value("normals must be contiguous"))?;
        if z.len() != need {
            return Err(errors::value(format!(
                "normals: {need} needed for this block, got {}",
                z.len()
            )));
        }
        let rows = ticks.div_ceil(record_every);
        let rec = out_rows("record", record.as_slice_mut(), rows, record::WIDTH)?;
        let dg = match diag.as_mut() {
            Some(d) => Some(out_rows("diag", d.as_slice_mut(), k, diag::WIDTH)?),
            None => None,
        };
        let mut tickers = match guard.as_mut() {
            Some(g) if g.vehicles() != 1 => {
                return Err(errors::value(format!(
                    "guard has {} vehicles, the RotorPy engine 1",
                    g.vehicles()
                )))
            }
            Some(g) => Some(g.tickers()),
            None => None,
        };
        let rf = rf.as_standard_layout();
        let f = &mut self.flight;
        let result = py.detach(|| {
            let mut at = 0;
            let mut normal = || {
                let v = z.get(at).copied().unwrap_or(f64::NAN);
                at += 1;
                v
            };
            let mut dg = dg;
            for j in 0..k {
                let kk = k0 + j;
                let wj = if w.shape()[0] == 1 { 0 } else { j };
                let wind = [w[[wj, 0]], w[[wj, 1]], w[[wj, 2]]];
                let r = rf.row(j);
                let r = r.as_slice().unwrap_or(&[]);
                let g = tickers
                    .as_mut()
                    .and_then(|(t, c)| t.first_mut().map(|t| (t, *c)));
                f.tick(kk, wind, r, g, &mut normal);
                if let Some(d) = dg.as_deref_mut() {
                    d[cols(j * diag::WIDTH, diag::WIDTH)].copy_from_slice(&f.diag);
                }
                if logged(kk, ticks, record_every) {
                    let row = kk / record_every;
                    let crashed = f.record(r, &mut rec[cols(row * record::WIDTH, record::WIDTH)]);
                    if crashed && stop_at_crash {
                        return (j + 1, row + 1, true);
                    }
                }
            }
            let end = k0 + k;
            let last = end == ticks && !ticks.is_multiple_of(record_every);
            (k, end / record_every + last as usize, false)
        });
        Ok(result)
    }
}
