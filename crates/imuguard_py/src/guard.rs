//! A batch of guards (`imuguard_core::guard`): the `Guard` class, stepped on the simulator's
//! bus or run over a recorded sequence of frames.

use numpy::ndarray::ArrayView2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyReadwriteArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use imuguard_core::guard::fresh;
use imuguard_core::{DefaultGuard, FeedbackSource, Frame, GuardConfig};

use crate::batch::par_zip;
use crate::convert::config::{parse_recovery_mode, per_vehicle, PyGuardConfig, PyParams};
use crate::convert::{check_positive, check_rows, out_rows, put, to_array2, to_us, write_feedback};
use crate::diagnostics;
use crate::errors;
use crate::layout::{self, bus, cols, control, diag, feedback, frame};

/// Where the fields of a [`Frame`] stand: the sensor fields in one array, the fused attitude
/// and the last commands in another (the same array for a recorded frame row).
struct FrameCols {
    gyro: usize,
    accel: usize,
    heading: usize,
    position: usize,
    position_time: usize,
    /// The velocity's first column.
    velocity: usize,
    attitude: usize,
    u_prev: usize,
}

/// A frame from the simulator's bus and the flight software's control row.
const FROM_BUS: FrameCols = FrameCols {
    gyro: bus::GYRO,
    accel: bus::ACCEL,
    heading: bus::HEADING,
    position: bus::POSITION,
    position_time: bus::POSITION_TIME,
    velocity: bus::VELOCITY,
    attitude: control::FUSED,
    u_prev: control::U,
};

/// A frame from a recorded frame row.
const FROM_FRAME: FrameCols = FrameCols {
    gyro: frame::GYRO,
    accel: frame::ACCEL,
    heading: frame::HEADING,
    position: frame::POSITION,
    position_time: frame::POSITION_TIME,
    velocity: frame::VELOCITY,
    attitude: frame::ATTITUDE,
    u_prev: frame::U_PREV,
};

impl FrameCols {
    /// The frame of row `i`: sensors from `s`, attitude and commands from `c`.
    fn read(
        &self,
        s: &ArrayView2<f64>,
        c: &ArrayView2<f64>,
        i: usize,
        t_us: u32,
        fresh: u8,
    ) -> Frame {
        self.read_by(|k| s[[i, k]], |k| c[[i, k]], t_us, fresh)
    }

    /// The frame of the sensor columns `s(k)` and the attitude and command columns `c(k)`.
    fn read_by(
        &self,
        s: impl Fn(usize) -> f64,
        c: impl Fn(usize) -> f64,
        t_us: u32,
        fresh: u8,
    ) -> Frame {
        let three = |get: &dyn Fn(usize) -> f64, at: usize| {
            [get(at) as f32, get(at + 1) as f32, get(at + 2) as f32]
        };
        Frame {
            t_us,
            gyro: three(&s, self.gyro),
            accel: three(&s, self.accel),
            attitude: three(&c, self.attitude),
            heading: s(self.heading) as f32,
            position: three(&s, self.position),
            position_time_us: to_us(s(self.position_time)),
            velocity: three(&s, self.velocity),
            fresh,
            u_prev: core::array::from_fn(|k| c(self.u_prev + k) as f32),
        }
    }
}

/// Whether the fused attitude is a new sample at the tick of `t` (s): its `rate` (Hz)
/// steps between `t - dt` and `t`.
pub(crate) fn attitude_due(t: f64, dt: f64, rate: f64) -> bool {
    (t * rate + 1e-9).floor() != ((t - dt) * rate + 1e-9).floor()
}

/// The fresh bits of a simulator tick: gyro and accelerometer always, the attitude when
/// `attitude` is, the heading, velocity and position by the bus's flags (`b(k)` reads
/// column `k` of the bus row).
fn bus_fresh(attitude: bool, b: impl Fn(usize) -> f64) -> u8 {
    let mut fr = fresh::GYRO | fresh::ACCEL | (attitude as u8 * fresh::ATTITUDE);
    for (col, bit) in [
        (bus::HEADING_FRESH, fresh::HEADING),
        (bus::VELOCITY_FRESH, fresh::VELOCITY),
        (bus::POSITION_FRESH, fresh::POSITION),
    ] {
        if b(col) != 0.0 {
            fr |= bit;
        }
    }
    fr
}

/// One vehicle's guard tick at `t` (s) inside the simulator's block loop (`flight`): the
/// frame from its bus row and last control row, the output into its feedback and
/// diagnostics rows, its event times noted.
pub(crate) struct GuardTick<'a> {
    pub guard: &'a mut DefaultGuard,
    pub times: &'a mut Times,
}

impl GuardTick<'_> {
    pub fn step(
        &mut self,
        t: f64,
        attitude: bool,
        b: &[f64],
        c: &[f64],
        fb: &mut [f64],
        d: &mut [f64],
    ) {
        let fr = bus_fresh(attitude, |k| b[k]);
        let frame = FROM_BUS.read_by(|k| b[k], |k| c[k], to_us(t), fr);
        write_output(&self.guard.step(&frame), fb, d);
        self.times.note(t, d);
    }
}

/// When one vehicle's guard first raised an anomaly, isolated a sensor and fed back the
/// recovery (s, the caller's clock), or None.
#[derive(Clone, Copy, Default)]
pub(crate) struct Times {
    detection: Option<f64>,
    isolation: Option<f64>,
    recovery: Option<f64>,
}

impl Times {
    /// Take in the diagnostics row `d` of the tick at `t` (s).
    fn note(&mut self, t: f64, d: &[f64]) {
        if self.detection.is_none() && d[diag::ANOMALY] != 0.0 {
            self.detection = Some(t);
        }
        if self.isolation.is_none() && d[diag::ISOLATED] != 0.0 {
            self.isolation = Some(t);
        }
        if self.recovery.is_none() && d[diag::SOURCE] == FeedbackSource::Recovery as u8 as f64 {
            self.recovery = Some(t);
        }
    }
}

/// A batch of guards (`imuguard_core::guard`), one per vehicle, stepped once per tick for all.
#[pyclass(name = "Guard", module = "imuguard._core")]
pub struct PyGuard {
    items: Vec<DefaultGuard>,
    /// The frames of the last `step` (a buffer reused between calls).
    frames: Vec<Frame>,
    attitude_rate_hz: f64,
    dt: f64,
    times: Vec<Times>,
}

#[pymethods]
impl PyGuard {
    /// One guard per parameter set in `params`, all with `config` (an
    /// `imuguard.guard.GuardConfig`, read by attribute); the fused attitude arrives at
    /// `attitude_rate_hz`.
    #[new]
    fn new(
        params: Vec<PyParams>,
        config: &Bound<'_, PyAny>,
        attitude_rate_hz: f64,
    ) -> PyResult<Self> {
        let PyGuardConfig {
            detector,
            svsf,
            recovery,
            recovery_mode,
            fdi,
            recover,
            chattering,
        } = config.extract()?;
        let recovery_mode = parse_recovery_mode("recovery_mode", &recovery_mode)?;
        check_positive("attitude_rate_hz", attitude_rate_hz)?;
        let mut svsf = svsf.to_core()?;
        let detector = detector.to_core()?;
        // Computed when asked, else when the detector reads it (the guard forces it for the
        // paper's rule).
        svsf.chattering.enabled =
            chattering.unwrap_or(detector.kind == imuguard_core::DetectorKind::Paper);
        let cfg = GuardConfig {
            svsf,
            detector,
            recovery: recovery.to_core(svsf.dt),
            recovery_mode,
            fdi,
            recover,
        };
        let items = per_vehicle(&params, |p| imuguard_core::Guard::new(p, cfg))?;
        let n = items.len();
        Ok(PyGuard {
            frames: Vec::with_capacity(n),
            items,
            attitude_rate_hz,
            dt: svsf.dt as f64,
            times: vec![Times::default(); n],
        })
    }

    fn __len__(&self) -> usize {
        self.items.len()
    }

    /// One tick at `t` (s) for every vehicle: reads the simulator `bus` (N, 16) and `out`
    /// (N, 7) (the motor commands sent last tick and the fused attitude, as `Sim.control`
    /// wrote them); writes `[use, roll, pitch, yaw, p, q, r]` into `feedback` (N, 7) (`use` 1
    /// where the feedback is the guard's, not the IMU's) and into `diag` (N, `layout.DIAG.width`)
    /// the columns of `layout.DIAG`: state, isolated, anomaly bits, chattering bits, fault
    /// bits, the five group ratios, CH_p, CH_q, CH_r, feedback source (0 IMU, 1 recovery,
    /// 2 held: IMU isolated without recovery), stale bits, the failing motor and its
    /// efficiency, the long-window heading test's ratio, and the INS step test's two GLRs
    /// over their thresholds (velocity step in the position, acceleration step in the INS).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        bus: PyReadonlyArray2<'py, f64>,
        out: PyReadonlyArray2<'py, f64>,
        mut feedback: PyReadwriteArray2<'py, f64>,
        mut diag: PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let n = self.items.len();
        let (b, o) = (bus.as_array(), out.as_array());
        check_rows("bus", &b, bus::WIDTH, Some(n))?;
        check_rows("out", &o, control::WIDTH, Some(n))?;
        let fb = out_rows("feedback", feedback.as_slice_mut(), n, feedback::WIDTH)?;
        let dg = out_rows("diag", diag.as_slice_mut(), n, diag::WIDTH)?;
        let t_us = to_us(t);
        let att_fresh = attitude_due(t, self.dt, self.attitude_rate_hz);
        // The frames go into a buffer kept between calls (no allocation per tick).
        let mut frames = core::mem::take(&mut self.frames);
        frames.clear();
        frames.extend((0..n).map(|i| {
            let fr = bus_fresh(att_fresh, |k| b[[i, k]]);
            FROM_BUS.read(&b, &o, i, t_us, fr)
        }));
        let rows = fb
            .chunks_mut(feedback::WIDTH)
            .zip(dg.chunks_mut(diag::WIDTH));
        py.detach(|| {
            par_zip(&mut self.items, rows, |i, g, (row, d)| {
                write_output(&g.step(&frames[i]), row, d);
            })
        });
        self.frames = frames;
        for (times, d) in self.times.iter_mut().zip(dg.chunks(diag::WIDTH)) {
            times.note(t, d);
        }
        Ok(())
    }

    /// Run the guard of vehicle 0 over a recorded sequence (an offline replay), one tick per
    /// row of `frames` (T, 20), in one call with the GIL released. The frame row is the layout
    /// `LAYOUTS["frame"]` (`imuguard.layout.FRAME`): t (s), gyro (rad/s FRD), accel (m/s^2
    /// specific force FRD), fused attitude (rad ZYX roll, pitch, yaw), heading (rad), position
    /// (m NED), position measurement time (s), motor commands of the previous tick (u_prev,
    /// 0..1), fresh bits (1 gyro, 2 accel, 4 attitude, 8 heading, 16 position). Returns
    /// `(diag (T, layout.DIAG.width), feedback (T, 7))` (the columns of `step`). The first-detection,
    /// isolation and recovery times are updated as `step` does.
    #[allow(clippy::type_complexity)]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        frames: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let f = frames.as_array();
        check_rows("frames", &f, frame::WIDTH, None)?;
        let n = f.shape()[0];
        let g = self
            .items
            .get_mut(0)
            .ok_or_else(|| errors::value("the guard has no vehicles"))?;
        let first = self.times[0];
        let mut dg = vec![0.0f64; n * diag::WIDTH];
        let mut fb = vec![0.0f64; n * feedback::WIDTH];
        let times = py.detach(|| {
            let mut times = first;
            let rows = fb
                .chunks_mut(feedback::WIDTH)
                .zip(dg.chunks_mut(diag::WIDTH));
            for (i, (row, d)) in rows.enumerate() {
                let bits = f[[i, frame::FRESH]];
                let fr = if bits.is_finite() && (0.0..=255.0).contains(&bits) {
                    bits as u8
                } else {
                    0
                };
                let t = f[[i, frame::T]];
                let frame = FROM_FRAME.read(&f, &f, i, to_us(t), fr);
                write_output(&g.step(&frame), row, d);
                times.note(t, d);
            }
            times
        });
        self.times[0] = times;
        Ok((
            to_array2(dg, diag::WIDTH).into_pyarray(py),
            to_array2(fb, feedback::WIDTH).into_pyarray(py),
        ))
    }

    /// Per vehicle: the isolated sensor (`"imu"`, `"position"`, `"compass"`, `"actuator"` or
    /// None).
    fn isolated(&self) -> Vec<Option<&'static str>> {
        self.items
            .iter()
            .map(|g| {
                (g.isolated() as usize)
                    .checked_sub(1)
                    .and_then(|k| layout::SENSORS.get(k).copied())
            })
            .collect()
    }

    /// Per vehicle: the failing motor the actuator test named (from 1, PX4 order) and its
    /// estimated efficiency, or None.
    fn isolated_motor(&self) -> Vec<Option<(usize, f32)>> {
        self.items
            .iter()
            .map(|g| g.isolated_motor().map(|(k, e)| (k + 1, e)))
            .collect()
    }

    /// Per vehicle: time (s) of the first anomaly, or None.
    fn first_detection_time(&self) -> Vec<Option<f64>> {
        self.times.iter().map(|t| t.detection).collect()
    }

    /// Per vehicle: time (s) of the isolation, or None.
    fn isolation_time(&self) -> Vec<Option<f64>> {
        self.times.iter().map(|t| t.isolation).collect()
    }

    /// Per vehicle: time (s) from which the feedback came from the recovery, or None.
    fn recovery_active_from(&self) -> Vec<Option<f64>> {
        self.times.iter().map(|t| t.recovery).collect()
    }

    /// The diagnostics record of vehicle `i` as of its last tick (the C ABI's
    /// `imuguard_diagnostics`, docs/integration.md): `t` (s), `ticks`, `innovation` (12, the
    /// estimator's a-priori innovation per state, each from its last correction),
    /// `ratio` (5), `heading_drift`, `ins` (2), `chatter` (3), `motor_efficiency`,
    /// `detection_time` / `isolation_time` (s or None), `correction_age` (s since the
    /// recovery's last aligned fit, or None), `corrected` (state bits of the estimator's last
    /// tick), `skipped`, `run` (ticks of the current anomalous run), `state`, `source`,
    /// `isolated` (a sensor name or None), `isolated_motor` (from 1, or None), `rule` (the
    /// rule that made the isolation, `imuguard.guard.RULES`), the bits `anomaly`,
    /// `chattering`, `faults`, `stale`, `report_flags`, and the recovery's `usable`, `ready`
    /// and `health_reason` (`imuguard.guard.HEALTH_REASONS`).
    #[pyo3(signature = (i = 0))]
    fn diagnostics<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let g = self.items.get(i).ok_or_else(|| {
            errors::value(format!(
                "i: vehicle {i} of a guard of {} vehicles",
                self.items.len()
            ))
        })?;
        diagnostics::to_dict(py, &g.diagnostics())
    }

    /// Forget everything (a new flight for every vehicle).
    fn reset(&mut self) {
        self.items.iter_mut().for_each(|g| g.reset());
        self.times = vec![Times::default(); self.items.len()];
    }
}

impl PyGuard {
    /// Vehicles.
    pub(crate) fn vehicles(&self) -> usize {
        self.items.len()
    }

    /// The guards and their event times, one per vehicle, for the simulator's block loop,
    /// and when the fused attitude is a new sample.
    pub(crate) fn tickers(&mut self) -> (Vec<GuardTick<'_>>, AttitudeClock) {
        let clock = AttitudeClock {
            dt: self.dt,
            rate: self.attitude_rate_hz,
        };
        let ticks = self
            .items
            .iter_mut()
            .zip(self.times.iter_mut())
            .map(|(guard, times)| GuardTick { guard, times })
            .collect();
        (ticks, clock)
    }
}

/// When the flight software's fused attitude is a new sample: tick `dt` (s), rate (Hz).
#[derive(Clone, Copy)]
pub(crate) struct AttitudeClock {
    dt: f64,
    rate: f64,
}

impl AttitudeClock {
    /// Whether the tick of `t` (s) has a new attitude sample.
    pub fn due(&self, t: f64) -> bool {
        attitude_due(t, self.dt, self.rate)
    }
}

/// One guard output as a feedback row `[use, roll, pitch, yaw, p, q, r]` (`use` 1 where the
/// controller takes the guard's feedback, not the IMU's own) and a diagnostics row (the
/// columns `Guard.step` documents).
fn write_output(out: &imuguard_core::Output, row: &mut [f64], d: &mut [f64]) {
    write_feedback(row, out.source != FeedbackSource::Imu, &out.feedback);
    d[diag::STATE] = out.state as u8 as f64;
    d[diag::ISOLATED] = out.isolated as u8 as f64;
    d[diag::ANOMALY] = out.anomaly as f64;
    d[diag::CHATTERING] = out.chattering as f64;
    d[diag::FAULTS] = out.faults as f64;
    put(&mut d[cols(diag::RATIO, out.ratio.len())], &out.ratio);
    put(&mut d[cols(diag::CH, out.chatter.len())], &out.chatter);
    d[diag::SOURCE] = out.source as u8 as f64;
    d[diag::STALE] = out.stale as f64;
    d[diag::MOTOR] = out.isolated_motor as f64;
    d[diag::MOTOR_EFFICIENCY] = out.motor_efficiency as f64;
    d[diag::HEADING_DRIFT] = out.heading_drift as f64;
    put(&mut d[cols(diag::INS, out.ins.len())], &out.ins);
}
