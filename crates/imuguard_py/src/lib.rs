//! `imuguard._core`: the Python face of the no_std core.
//!
//! Conventions as everywhere in imuguard (docs/conventions.md): SI units, world NED, body FRD,
//! ZYX Euler angles, state `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`. Arrays come in as
//! float64 (validated and made contiguous by the Python wrappers in `imuguard`), are converted
//! once to f32 for the core, and go back out as float64. Every batch call releases the GIL
//! while the core runs. Errors of the core become `ValueError` in one place, [`errors`].

use numpy::ndarray::{Array1, Array2, ArrayView1, ArrayView2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

mod layout;
use layout::{bus, cols, control, diag, feedback, frame, reference};

use attitude_recover::{
    attitude_from_thrust as core_attitude, AccelFit, AccelFitConfig, AttitudeRecovery,
    AttitudeRecoveryConfig,
};
use svsf_core::{
    ChatterConfig, DefaultSvsf, Measurement, Model, MotorLayout, State, SvsfConfig, VehicleParams,
    NX,
};

mod errors {
    //! The one place where core errors become Python exceptions.
    use pyo3::exceptions::PyValueError;
    use pyo3::PyErr;

    pub fn core(e: svsf_core::Error) -> PyErr {
        PyValueError::new_err(e.to_string())
    }

    pub fn recover(e: attitude_recover::RecoverError) -> PyErr {
        PyValueError::new_err(e.to_string())
    }

    pub fn shape(name: &str, want: &str, got: &[usize]) -> PyErr {
        PyValueError::new_err(format!("{name} must have shape {want}, got {got:?}"))
    }
}

/// Capacity of the position window of the attitude recovery exposed to Python.
const FIT_CAP: usize = 32;

/// `'x'` or `'+'` (PX4 motor order) to the core's layout.
fn parse_layout(text: &str) -> PyResult<MotorLayout> {
    match text {
        "x" => Ok(MotorLayout::QuadX),
        "+" => Ok(MotorLayout::QuadPlus),
        other => Err(PyValueError::new_err(format!(
            "layout must be 'x' or '+', got {other:?}"
        ))),
    }
}

/// `'paper'` or `'observer'` to the recovery's mode (`name`: the argument, for the error).
fn parse_recovery_mode(name: &str, text: &str) -> PyResult<imuguard_core::RecoveryMode> {
    match text {
        "paper" => Ok(imuguard_core::RecoveryMode::Paper),
        "observer" => Ok(imuguard_core::RecoveryMode::Observer),
        other => Err(PyValueError::new_err(format!(
            "{name} must be 'paper' or 'observer', got {other:?}"
        ))),
    }
}

/// Vehicle parameters, read from any object with these attributes (the `VehicleParams`
/// dataclass of `imuguard.vehicle`, or a preset's truth spec). Read as float64; the
/// estimator gets them as f32 (`to_core`), the simulator's truth as float64 (`to_truth`).
#[derive(FromPyObject)]
struct PyParams {
    mass: f64,
    jx: f64,
    jy: f64,
    jz: f64,
    arm_length: f64,
    thrust_coeff: f64,
    drag_torque_coeff: f64,
    motor_time_constant: f64,
    linear_drag: f64,
    #[pyo3(default)]
    rotational_drag: f64,
    gravity: f64,
    layout: String,
}

impl PyParams {
    fn to_core(&self) -> PyResult<VehicleParams> {
        let p = VehicleParams {
            mass: self.mass as f32,
            jx: self.jx as f32,
            jy: self.jy as f32,
            jz: self.jz as f32,
            arm_length: self.arm_length as f32,
            thrust_coeff: self.thrust_coeff as f32,
            drag_torque_coeff: self.drag_torque_coeff as f32,
            motor_time_constant: self.motor_time_constant as f32,
            linear_drag: self.linear_drag as f32,
            rotational_drag: self.rotational_drag as f32,
            gravity: self.gravity as f32,
            layout: parse_layout(&self.layout)?,
        };
        p.validate().map_err(errors::core)?;
        Ok(p)
    }

    fn to_truth(&self) -> PyResult<quadsim::Vehicle> {
        quadsim::Vehicle::new(&quadsim::VehicleSpec {
            mass: self.mass,
            j: [self.jx, self.jy, self.jz],
            arm_length: self.arm_length,
            thrust_coeff: self.thrust_coeff,
            drag_torque_coeff: self.drag_torque_coeff,
            motor_time_constant: self.motor_time_constant,
            linear_drag: self.linear_drag,
            rotational_drag: self.rotational_drag,
            gravity: self.gravity,
            layout: parse_layout(&self.layout)?,
        })
        .map_err(|e| PyValueError::new_err(e.to_string()))
    }
}

fn params_dict<'py>(py: Python<'py>, p: &VehicleParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("mass", p.mass)?;
    d.set_item("jx", p.jx)?;
    d.set_item("jy", p.jy)?;
    d.set_item("jz", p.jz)?;
    d.set_item("arm_length", p.arm_length)?;
    d.set_item("thrust_coeff", p.thrust_coeff)?;
    d.set_item("drag_torque_coeff", p.drag_torque_coeff)?;
    d.set_item("motor_time_constant", p.motor_time_constant)?;
    d.set_item("linear_drag", p.linear_drag)?;
    d.set_item("rotational_drag", p.rotational_drag)?;
    d.set_item("gravity", p.gravity)?;
    d.set_item(
        "layout",
        match p.layout {
            MotorLayout::QuadX => "x",
            MotorLayout::QuadPlus => "+",
        },
    )?;
    Ok(d)
}

/// Filter settings, read from the `SvsfConfig` dataclass of `imuguard.estimator`.
#[derive(FromPyObject)]
struct PyConfig {
    dt: f32,
    gamma: Vec<f32>,
    boundary: Vec<f32>,
    residual_window: usize,
    forgetting: f32,
    initial_cov: f32,
    max_cov_trace: f32,
}

impl PyConfig {
    fn to_core(&self) -> PyResult<SvsfConfig> {
        let gamma: [f32; NX] = self
            .gamma
            .as_slice()
            .try_into()
            .map_err(|_| errors::shape("gamma", "(12,)", &[self.gamma.len()]))?;
        let boundary: [f32; NX] = self
            .boundary
            .as_slice()
            .try_into()
            .map_err(|_| errors::shape("boundary", "(12,)", &[self.boundary.len()]))?;
        let c = SvsfConfig {
            dt: self.dt,
            gamma,
            boundary,
            residual_window: self.residual_window,
            chattering: ChatterConfig {
                forgetting: self.forgetting,
                initial_cov: self.initial_cov,
                max_cov_trace: self.max_cov_trace,
                enabled: true,
            },
        };
        c.validate(svsf_core::DEFAULT_WINDOW_CAPACITY)
            .map_err(errors::core)?;
        Ok(c)
    }
}

fn check_rows(name: &str, a: &ArrayView2<f64>, cols: usize, rows: Option<usize>) -> PyResult<()> {
    let s = a.shape();
    if s[1] != cols || rows.is_some_and(|r| r != s[0]) {
        let want = match rows {
            Some(r) => format!("({r}, {cols})"),
            None => format!("(N, {cols})"),
        };
        return Err(errors::shape(name, &want, s));
    }
    Ok(())
}

fn check_len(name: &str, a: &ArrayView1<f64>, n: usize) -> PyResult<()> {
    if a.len() != n {
        return Err(errors::shape(name, &format!("({n},)"), a.shape()));
    }
    Ok(())
}

/// The first `K` columns of every row, as arrays (callers checked the shape).
fn rows<const K: usize>(a: &ArrayView2<f64>) -> Vec<[f64; K]> {
    (0..a.shape()[0])
        .map(|i| core::array::from_fn(|k| a[[i, k]]))
        .collect()
}

/// The data of an output array: C-contiguous, holding `len` elements (`want` names the shape).
fn out_slice<'a, T>(
    name: &str,
    data: Result<&'a mut [T], numpy::AsSliceError>,
    len: usize,
    want: &str,
) -> PyResult<&'a mut [T]> {
    let d = data.map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous")))?;
    if d.len() != len {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {want}"
        )));
    }
    Ok(d)
}

fn row3(a: &ArrayView2<f64>, i: usize) -> [f32; 3] {
    cols3(a, i, 0).map(|v| v as f32)
}

/// Columns `at..at + 3` of row `i` (a field of a [`layout`]).
fn cols3(a: &ArrayView2<f64>, i: usize, at: usize) -> [f64; 3] {
    [a[[i, at]], a[[i, at + 1]], a[[i, at + 2]]]
}

/// Columns `at..at + 4` of row `i`, as f32 (motor commands).
fn cols4f(a: &ArrayView2<f64>, i: usize, at: usize) -> [f32; 4] {
    [a[[i, at]], a[[i, at + 1]], a[[i, at + 2]], a[[i, at + 3]]].map(|v| v as f32)
}

/// Seconds (float64, any origin) to the core's wrapping u32 microseconds.
fn to_us(t: f64) -> u32 {
    let us = (t * 1.0e6).round();
    if us.is_finite() {
        (us.rem_euclid(4_294_967_296.0)) as u32
    } else {
        0
    }
}

fn to_array2(v: Vec<f64>, cols: usize) -> Array2<f64> {
    let rows = v.len() / cols;
    Array2::from_shape_vec((rows, cols), v).unwrap_or_else(|_| Array2::zeros((0, cols)))
}

/// Roll and pitch (rad) from the thrust direction (NED, any magnitude) and yaw (rad), batched.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn attitude_from_thrust<'py>(
    py: Python<'py>,
    thrust: PyReadonlyArray2<'py, f64>,
    yaw: PyReadonlyArray1<'py, f64>,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
)> {
    let t = thrust.as_array();
    let y = yaw.as_array();
    check_rows("thrust", &t, 3, None)?;
    let n = t.shape()[0];
    check_len("yaw", &y, n)?;
    let (roll, pitch, valid) = py.detach(|| {
        let mut roll = Array1::<f64>::zeros(n);
        let mut pitch = Array1::<f64>::zeros(n);
        let mut valid = Array1::<bool>::from_elem(n, false);
        for i in 0..n {
            let r = core_attitude(row3(&t, i), y[i] as f32);
            roll[i] = r.roll as f64;
            pitch[i] = r.pitch as f64;
            valid[i] = r.valid;
        }
        (roll, pitch, valid)
    });
    Ok((
        roll.into_pyarray(py),
        pitch.into_pyarray(py),
        valid.into_pyarray(py),
    ))
}

/// Acceleration (NED, m/s^2) from timestamped position samples, one estimate per sample.
/// Returns `(accel (N,3), vel (N,3), t_ref (N,), valid (N,), noise_gain (N,))`; `t_ref` is
/// the time (s, same origin as `t`) the estimate refers to.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn accel_from_positions<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    p: PyReadonlyArray2<'py, f64>,
    window: usize,
    max_span_s: f32,
) -> PyResult<Bound<'py, PyDict>> {
    let t = t.as_array();
    let p = p.as_array();
    check_rows("p", &p, 3, Some(t.len()))?;
    let n = t.len();
    let mut fit =
        AccelFit::<FIT_CAP>::new(AccelFitConfig { window, max_span_s }).map_err(errors::recover)?;
    let (acc, vel, tref, valid, gain) = py.detach(|| {
        let mut acc = vec![0.0f64; 3 * n];
        let mut vel = vec![0.0f64; 3 * n];
        let mut tref = vec![f64::NAN; n];
        let mut valid = vec![false; n];
        let mut gain = vec![0.0f64; n];
        for i in 0..n {
            let ti = t[i];
            let us = to_us(ti);
            fit.push(us, row3(&p, i));
            let e = fit.fit();
            if e.valid {
                for a in 0..3 {
                    acc[3 * i + a] = e.accel_ned[a] as f64;
                    vel[3 * i + a] = e.vel_ned[a] as f64;
                }
                // The reference time lies at most one window before the newest sample.
                let lag = us.wrapping_sub(e.t_ref_us) as f64 * 1.0e-6;
                tref[i] = ti - lag;
                gain[i] = e.noise_gain as f64;
                valid[i] = true;
            }
        }
        (acc, vel, tref, valid, gain)
    });
    let d = PyDict::new(py);
    d.set_item("accel", to_array2(acc, 3).into_pyarray(py))?;
    d.set_item("vel", to_array2(vel, 3).into_pyarray(py))?;
    d.set_item("t_ref", Array1::from(tref).into_pyarray(py))?;
    d.set_item("valid", Array1::from(valid).into_pyarray(py))?;
    d.set_item("noise_gain", Array1::from(gain).into_pyarray(py))?;
    Ok(d)
}

/// Roll and pitch from position samples and heading: the full recovery pipeline, batched.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn recover_attitude<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    p: PyReadonlyArray2<'py, f64>,
    yaw: PyReadonlyArray1<'py, f64>,
    window: usize,
    max_span_s: f32,
    gravity: f32,
    min_specific_force: f32,
) -> PyResult<Bound<'py, PyDict>> {
    let t = t.as_array();
    let p = p.as_array();
    let yaw = yaw.as_array();
    let n = t.len();
    check_rows("p", &p, 3, Some(n))?;
    check_len("yaw", &yaw, n)?;
    let cfg = AttitudeRecoveryConfig {
        fit: AccelFitConfig { window, max_span_s },
        gravity,
        min_specific_force,
    };
    let mut rec = AttitudeRecovery::<FIT_CAP>::new(cfg).map_err(errors::recover)?;
    let (roll, pitch, valid, tref) = py.detach(|| {
        let mut roll = vec![0.0f64; n];
        let mut pitch = vec![0.0f64; n];
        let mut valid = vec![false; n];
        let mut tref = vec![f64::NAN; n];
        for i in 0..n {
            let us = to_us(t[i]);
            rec.push_position(us, row3(&p, i));
            let r = rec.recover(yaw[i] as f32);
            if r.valid {
                roll[i] = r.roll as f64;
                pitch[i] = r.pitch as f64;
                valid[i] = true;
                tref[i] = t[i] - us.wrapping_sub(r.t_ref_us) as f64 * 1.0e-6;
            }
        }
        (roll, pitch, valid, tref)
    });
    let d = PyDict::new(py);
    d.set_item("roll", Array1::from(roll).into_pyarray(py))?;
    d.set_item("pitch", Array1::from(pitch).into_pyarray(py))?;
    d.set_item("valid", Array1::from(valid).into_pyarray(py))?;
    d.set_item("t_ref", Array1::from(tref).into_pyarray(py))?;
    Ok(d)
}

/// Roll out the discrete model from `x0` under motor commands `u` (T, 4); rotor states start
/// at the first command. Returns the states after each tick, (T, 12).
#[pyfunction]
fn propagate<'py>(
    py: Python<'py>,
    params: PyParams,
    dt: f32,
    x0: PyReadonlyArray1<'py, f64>,
    u: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let model = Model::new(params.to_core()?, dt).map_err(errors::core)?;
    let x0 = x0.as_array();
    check_len("x0", &x0, NX)?;
    let u = u.as_array();
    check_rows("u", &u, 4, None)?;
    let n = u.shape()[0];
    let out = py.detach(|| {
        let mut x = State::from_iterator(x0.iter().map(|v| *v as f32));
        let mut w = if n > 0 {
            [
                u[[0, 0]] as f32,
                u[[0, 1]] as f32,
                u[[0, 2]] as f32,
                u[[0, 3]] as f32,
            ]
        } else {
            [0.0; 4]
        };
        let mut out = vec![0.0f64; n * NX];
        for k in 0..n {
            let uk = [
                u[[k, 0]] as f32,
                u[[k, 1]] as f32,
                u[[k, 2]] as f32,
                u[[k, 3]] as f32,
            ];
            model.motor_step(&mut w, &uk);
            x = model.predict(&x, &w).x;
            for j in 0..NX {
                out[k * NX + j] = x[j] as f64;
            }
        }
        out
    });
    Ok(to_array2(out, NX).into_pyarray(py))
}

/// Per-tick inputs of a batch run, converted once to f32.
struct Inputs {
    u: Vec<[f32; 4]>,
    z: Vec<[f32; NX]>,
    fresh: Vec<u16>,
}

fn inputs(u: &ArrayView2<f64>, z: &ArrayView2<f64>, fresh: &ArrayView1<u16>) -> PyResult<Inputs> {
    check_rows("u", u, 4, None)?;
    let n = u.shape()[0];
    check_rows("z", z, NX, Some(n))?;
    if fresh.len() != n {
        return Err(errors::shape("fresh", &format!("({n},)"), fresh.shape()));
    }
    let mut out = Inputs {
        u: Vec::with_capacity(n),
        z: Vec::with_capacity(n),
        fresh: fresh.to_vec(),
    };
    for k in 0..n {
        out.u.push([
            u[[k, 0]] as f32,
            u[[k, 1]] as f32,
            u[[k, 2]] as f32,
            u[[k, 3]] as f32,
        ]);
        let mut zk = [0.0f32; NX];
        for (j, v) in zk.iter_mut().enumerate() {
            *v = z[[k, j]] as f32;
        }
        out.z.push(zk);
    }
    Ok(out)
}

/// The SVSF estimator (`svsf_core::DefaultSvsf`): per-tick `step` and a batched `run`.
#[pyclass(name = "Svsf", module = "imuguard._core")]
#[derive(Clone)]
struct PySvsf {
    inner: DefaultSvsf,
}

fn state_vec(s: &[f32]) -> Vec<f64> {
    s.iter().map(|v| *v as f64).collect()
}

fn deviation7(d: &svsf_core::ParamDeviation) -> [f32; 7] {
    [
        d.cl_over_m,
        d.j1,
        d.j2,
        d.j3,
        d.cl_over_jx,
        d.cl_over_jy,
        d.cd_over_jz,
    ]
}

#[pymethods]
impl PySvsf {
    #[new]
    fn new(params: PyParams, config: PyConfig) -> PyResult<Self> {
        let inner = DefaultSvsf::new(params.to_core()?, config.to_core()?).map_err(errors::core)?;
        Ok(PySvsf { inner })
    }

    /// One tick. Returns `(corrected, rejected, flags)`.
    fn step(&mut self, u: [f32; 4], z: [f32; NX], fresh: u16) -> (u16, u16, u8) {
        let r = self.inner.step(&u, &Measurement { z, fresh });
        (r.corrected, r.rejected, r.flags)
    }

    /// Restart from `x0`.
    fn reset(&mut self, x0: [f32; NX]) {
        self.inner.reset(&x0);
    }

    /// Run over T ticks; returns a dict of arrays with a leading time axis.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray2<'py, f64>,
        z: PyReadonlyArray2<'py, f64>,
        fresh: PyReadonlyArray1<'py, u16>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let inp = inputs(&u.as_array(), &z.as_array(), &fresh.as_array())?;
        let n = inp.u.len();
        let f = &mut self.inner;
        let out = py.detach(|| {
            let mut o = RunOut::with_len(n);
            for k in 0..n {
                let r = f.step(
                    &inp.u[k],
                    &Measurement {
                        z: inp.z[k],
                        fresh: inp.fresh[k],
                    },
                );
                o.push(k, f, r);
            }
            o
        });
        out.into_dict(py)
    }

    #[getter]
    fn x_post(&self) -> Vec<f64> {
        state_vec(self.inner.x_post().as_slice())
    }
    #[getter]
    fn x_prior(&self) -> Vec<f64> {
        state_vec(self.inner.x_prior().as_slice())
    }
    #[getter]
    fn e_prior(&self) -> Vec<f64> {
        state_vec(self.inner.e_prior())
    }
    #[getter]
    fn e_post(&self) -> Vec<f64> {
        state_vec(self.inner.e_post())
    }
    #[getter]
    fn residual(&self) -> Vec<f64> {
        state_vec(self.inner.residual().sums())
    }
    #[getter]
    fn residual_counts(&self) -> Vec<u16> {
        self.inner.residual().counts().to_vec()
    }
    #[getter]
    fn ch(&self) -> Vec<f64> {
        state_vec(&self.inner.ch())
    }
    #[getter]
    fn param_deviation(&self) -> Vec<f64> {
        state_vec(&deviation7(&self.inner.param_deviation()))
    }
    #[getter]
    fn relative_deviation(&self) -> Vec<f64> {
        state_vec(&self.inner.chattering().relative())
    }
}

/// Per-tick outputs of `Svsf.run`.
struct RunOut {
    x_post: Vec<f64>,
    x_prior: Vec<f64>,
    e_prior: Vec<f64>,
    residual: Vec<f64>,
    ch: Vec<f64>,
    deviation: Vec<f64>,
    corrected: Vec<u16>,
    rejected: Vec<u16>,
    flags: Vec<u8>,
}

impl RunOut {
    fn with_len(n: usize) -> Self {
        RunOut {
            x_post: vec![0.0; n * NX],
            x_prior: vec![0.0; n * NX],
            e_prior: vec![0.0; n * NX],
            residual: vec![0.0; n * NX],
            ch: vec![0.0; n * 4],
            deviation: vec![0.0; n * 7],
            corrected: vec![0; n],
            rejected: vec![0; n],
            flags: vec![0; n],
        }
    }

    fn push(&mut self, k: usize, f: &DefaultSvsf, r: svsf_core::StepReport) {
        let rows: [(&mut Vec<f64>, &[f32]); 4] = [
            (&mut self.x_post, f.x_post().as_slice()),
            (&mut self.x_prior, f.x_prior().as_slice()),
            (&mut self.e_prior, f.e_prior()),
            (&mut self.residual, f.residual().sums()),
        ];
        for (dst, src) in rows {
            for (d, s) in dst[k * NX..(k + 1) * NX].iter_mut().zip(src) {
                *d = *s as f64;
            }
        }
        for (d, s) in self.ch[k * 4..(k + 1) * 4].iter_mut().zip(f.ch().iter()) {
            *d = *s as f64;
        }
        let dev = deviation7(&f.param_deviation());
        for (d, s) in self.deviation[k * 7..(k + 1) * 7]
            .iter_mut()
            .zip(dev.iter())
        {
            *d = *s as f64;
        }
        self.corrected[k] = r.corrected;
        self.rejected[k] = r.rejected;
        self.flags[k] = r.flags;
    }

    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("x_post", to_array2(self.x_post, NX).into_pyarray(py))?;
        d.set_item("x_prior", to_array2(self.x_prior, NX).into_pyarray(py))?;
        d.set_item("e_prior", to_array2(self.e_prior, NX).into_pyarray(py))?;
        d.set_item("residual", to_array2(self.residual, NX).into_pyarray(py))?;
        d.set_item("ch", to_array2(self.ch, 4).into_pyarray(py))?;
        d.set_item(
            "param_deviation",
            to_array2(self.deviation, 7).into_pyarray(py),
        )?;
        d.set_item("corrected", Array1::from(self.corrected).into_pyarray(py))?;
        d.set_item("rejected", Array1::from(self.rejected).into_pyarray(py))?;
        d.set_item("flags", Array1::from(self.flags).into_pyarray(py))?;
        Ok(d)
    }
}

/// Online calibration over a stretch of nominal flight: runs a fresh filter with `params` and
/// `config` over the ticks and returns `(refined params dict, refined bits, relative (7,),
/// samples (4,))`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn calibrate<'py>(
    py: Python<'py>,
    params: PyParams,
    config: PyConfig,
    u: PyReadonlyArray2<'py, f64>,
    z: PyReadonlyArray2<'py, f64>,
    fresh: PyReadonlyArray1<'py, u16>,
    min_excitation: f32,
) -> PyResult<(Bound<'py, PyDict>, u8, Vec<f64>, Vec<u32>)> {
    let p = params.to_core()?;
    let mut f = DefaultSvsf::new(p, config.to_core()?).map_err(errors::core)?;
    let inp = inputs(&u.as_array(), &z.as_array(), &fresh.as_array())?;
    let res = py.detach(|| {
        let mut cal = svsf_core::Calibration::new();
        for k in 0..inp.u.len() {
            f.step(
                &inp.u[k],
                &Measurement {
                    z: inp.z[k],
                    fresh: inp.fresh[k],
                },
            );
            cal.accumulate(&f);
        }
        cal.refine(&p, min_excitation)
    });
    let c = res.map_err(errors::core)?;
    Ok((
        params_dict(py, &c.params)?,
        c.refined,
        state_vec(&c.relative),
        c.samples.to_vec(),
    ))
}

/// Validate a parameter set with the core's rules (raises `ValueError` naming the field).
#[pyfunction]
fn validate_params(params: PyParams) -> PyResult<()> {
    params.to_core().map(|_| ())
}

/// A batch of truth vehicles (`quadsim`): state arrays of shape (N, 17) advanced in place.
#[pyclass(name = "Fleet", module = "imuguard._core")]
struct PyFleet {
    vehicles: Vec<quadsim::Vehicle>,
}

/// Vehicles per thread below which one thread is used.
const FLEET_CHUNK: usize = 128;

#[pymethods]
impl PyFleet {
    #[new]
    fn new(specs: Vec<PyParams>) -> PyResult<Self> {
        let vehicles = specs
            .iter()
            .map(|s| s.to_truth())
            .collect::<PyResult<Vec<_>>>()?;
        Ok(PyFleet { vehicles })
    }

    fn __len__(&self) -> usize {
        self.vehicles.len()
    }

    /// Hover command of each vehicle.
    fn hover_commands(&self) -> Vec<f64> {
        self.vehicles.iter().map(|v| v.hover_command()).collect()
    }

    /// One RK4 step of `dt` s for every vehicle: `x` (N, 17) updated in place, `u` (N, 4)
    /// motor commands, `wind` (N, 3) NED m/s; writes the body specific force into `sf`
    /// (N, 3) and the contact flag and impact speed into `ground` (N,) and `impact` (N,).
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        mut x: numpy::PyReadwriteArray2<'py, f64>,
        u: PyReadonlyArray2<'py, f64>,
        wind: PyReadonlyArray2<'py, f64>,
        dt: f64,
        mut sf: numpy::PyReadwriteArray2<'py, f64>,
        mut ground: numpy::PyReadwriteArray1<'py, bool>,
        mut impact: numpy::PyReadwriteArray1<'py, f64>,
    ) -> PyResult<()> {
        let n = self.vehicles.len();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PyValueError::new_err(format!(
                "dt must be a positive number, got {dt}"
            )));
        }
        let u = u.as_array();
        let wind = wind.as_array();
        check_rows("u", &u, 4, Some(n))?;
        check_rows("wind", &wind, 3, Some(n))?;
        let x = out_slice(
            "x",
            x.as_slice_mut(),
            n * quadsim::NS,
            &format!("({n}, 17)"),
        )?;
        let sf = out_slice("sf", sf.as_slice_mut(), n * 3, &format!("({n}, 3)"))?;
        let ground = out_slice("ground", ground.as_slice_mut(), n, &format!("({n},)"))?;
        let impact = out_slice("impact", impact.as_slice_mut(), n, &format!("({n},)"))?;
        let uv: Vec<[f64; 4]> = rows(&u);
        let wv: Vec<[f64; 3]> = rows(&wind);
        let mut rows: Vec<_> = self
            .vehicles
            .iter()
            .zip(x.chunks_mut(quadsim::NS))
            .zip(sf.chunks_mut(3))
            .zip(ground.iter_mut().zip(impact.iter_mut()))
            .collect();
        py.detach(|| {
            par_rows(&mut rows, |i, (((v, xs), sfs), (g, imp))| {
                let mut st = [0.0f64; quadsim::NS];
                st.copy_from_slice(xs);
                let info = v.step(&mut st, &uv[i], &wv[i], dt);
                xs.copy_from_slice(&st);
                sfs.copy_from_slice(&info.specific_force);
                **g = info.on_ground;
                **imp = info.impact_speed;
            })
        });
        Ok(())
    }
}

/// Sensor suite of one simulated vehicle, read by attribute (`imuguard.sim.SensorSuite`).
#[derive(FromPyObject)]
struct PySensorSpec {
    gyro_noise_density: f64,
    gyro_bias_sigma: f64,
    gyro_bias_random_walk: f64,
    gyro_full_scale: f64,
    accel_noise_density: f64,
    accel_bias_sigma: f64,
    accel_bias_random_walk: f64,
    accel_full_scale: f64,
    attitude_rate_hz: f64,
    heading_rate_hz: f64,
    heading_sigma: f64,
    position_rate_hz: f64,
    position_delay_s: f64,
    position_sigma: f64,
}

impl PySensorSpec {
    fn to_core(&self) -> quadsim::sim::SensorSpec {
        use quadsim::sensors::NoiseSpec;
        quadsim::sim::SensorSpec {
            gyro: NoiseSpec {
                noise_density: self.gyro_noise_density,
                bias_sigma: self.gyro_bias_sigma,
                bias_random_walk: self.gyro_bias_random_walk,
                full_scale: self.gyro_full_scale,
            },
            accel: NoiseSpec {
                noise_density: self.accel_noise_density,
                bias_sigma: self.accel_bias_sigma,
                bias_random_walk: self.accel_bias_random_walk,
                full_scale: self.accel_full_scale,
            },
            attitude_rate_hz: self.attitude_rate_hz,
            heading_rate_hz: self.heading_rate_hz,
            heading_sigma: self.heading_sigma,
            position_rate_hz: self.position_rate_hz,
            position_delay_s: self.position_delay_s,
            position_sigma: self.position_sigma,
        }
    }
}

/// Controller gains (`imuguard.sim.Gains`).
#[derive(FromPyObject)]
struct PyGains {
    pos_kp: [f64; 2],
    pos_kd: [f64; 2],
    att_kp: [f64; 2],
    att_kd: [f64; 2],
    max_tilt: f64,
}

/// Threads a batch call may use: `IMUGUARD_THREADS` if set (1 turns the batch threading off,
/// e.g. in a pool of worker processes that already fills the cores), else the available
/// parallelism. Read once.
fn thread_count() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(|| {
        std::env::var("IMUGUARD_THREADS")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .filter(|&t| t >= 1)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |t| t.get()))
    })
}

/// Run `f(i, &mut rows[i])` for every row, in contiguous chunks on the available cores when
/// the batch is large (each chunk owns its rows: no shared mutable state).
fn par_rows<B: Send, F>(rows: &mut [B], f: F)
where
    F: Fn(usize, &mut B) + Sync,
{
    let n = rows.len();
    let threads = thread_count();
    if n < 2 * FLEET_CHUNK || threads < 2 {
        for (i, r) in rows.iter_mut().enumerate() {
            f(i, r);
        }
        return;
    }
    let per = n.div_ceil(threads);
    std::thread::scope(|s| {
        for (c, chunk) in rows.chunks_mut(per).enumerate() {
            let f = &f;
            s.spawn(move || {
                for (k, r) in chunk.iter_mut().enumerate() {
                    f(c * per + k, r);
                }
            });
        }
    });
}

/// A batch of closed loops (truth, sensors, flight software) advanced one tick per pair of
/// calls: `physics` (truth + sensor readings into the bus arrays), then attacks in Python,
/// then `control` (fusion + cascade PD, commands into `u`).
#[pyclass(name = "Sim", module = "imuguard._core")]
struct PySim {
    loops: Vec<quadsim::sim::Loop>,
}

#[pymethods]
impl PySim {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        truth: Vec<PyParams>,
        model: Vec<PyParams>,
        sensors: Vec<PySensorSpec>,
        gains: PyGains,
        dt: f64,
        p0: PyReadonlyArray2<'_, f64>,
        yaw0: PyReadonlyArray1<'_, f64>,
        seeds: Vec<u64>,
    ) -> PyResult<Self> {
        let n = truth.len();
        let p0 = p0.as_array();
        let yaw0 = yaw0.as_array();
        if model.len() != n || sensors.len() != n || seeds.len() != n {
            return Err(PyValueError::new_err(format!(
                "truth, model, sensors and seeds must have the same length ({n})"
            )));
        }
        check_rows("p0", &p0, 3, Some(n))?;
        check_len("yaw0", &yaw0, n)?;
        let g = quadsim::sim::Gains {
            pos_kp: gains.pos_kp,
            pos_kd: gains.pos_kd,
            att_kp: gains.att_kp,
            att_kd: gains.att_kd,
            max_tilt: gains.max_tilt,
        };
        let mut loops = Vec::with_capacity(n);
        for i in 0..n {
            let l = quadsim::sim::Loop::new(
                truth[i].to_truth()?,
                model[i].to_truth()?,
                sensors[i].to_core(),
                g,
                dt,
                cols3(&p0, i, 0),
                yaw0[i],
                seeds[i],
            )
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
            loops.push(l);
        }
        Ok(PySim { loops })
    }

    fn __len__(&self) -> usize {
        self.loops.len()
    }

    /// Advance the truth one tick and write the sensor readings into `bus` (N, 16) and the
    /// truth state into `truth` (N, 17). `wind` (N, 3) NED m/s. Bus columns: gyro (0-2,
    /// rad/s FRD), accel (3-5, m/s^2 FRD), heading (6, rad), heading_fresh (7, 0/1),
    /// position (8-10, m NED), position_time (11, s), position_fresh (12, 0/1), on_ground
    /// (13, 0/1), impact speed (14, m/s), time (15, s).
    fn physics<'py>(
        &mut self,
        py: Python<'py>,
        wind: PyReadonlyArray2<'py, f64>,
        mut bus: numpy::PyReadwriteArray2<'py, f64>,
        mut truth: numpy::PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let n = self.loops.len();
        let wind = wind.as_array();
        check_rows("wind", &wind, 3, Some(n))?;
        let wv: Vec<[f64; 3]> = rows(&wind);
        let b = out_slice(
            "bus",
            bus.as_slice_mut(),
            bus::WIDTH * n,
            &format!("({n}, {})", bus::WIDTH),
        )?;
        let tx = out_slice(
            "truth",
            truth.as_slice_mut(),
            quadsim::NS * n,
            &format!("({n}, 17)"),
        )?;
        let mut rows: Vec<_> = self
            .loops
            .iter_mut()
            .zip(b.chunks_mut(bus::WIDTH).zip(tx.chunks_mut(quadsim::NS)))
            .collect();
        py.detach(|| {
            par_rows(&mut rows, |i, (l, (bo, to))| {
                let r = l.physics(&wv[i]);
                bo[cols(bus::GYRO, 3)].copy_from_slice(&r.gyro);
                bo[cols(bus::ACCEL, 3)].copy_from_slice(&r.accel);
                bo[bus::HEADING] = r.heading;
                bo[bus::HEADING_FRESH] = r.heading_fresh as u8 as f64;
                bo[cols(bus::POSITION, 3)].copy_from_slice(&r.position);
                bo[bus::POSITION_TIME] = r.position_time;
                bo[bus::POSITION_FRESH] = r.position_fresh as u8 as f64;
                bo[bus::ON_GROUND] = r.on_ground as u8 as f64;
                bo[bus::IMPACT_SPEED] = r.impact_speed;
                bo[bus::TIME] = l.time();
                to.copy_from_slice(l.truth());
            })
        });
        Ok(())
    }

    /// Run the flight software on the (attacked) readings in `bus` (N, 16, as `physics`
    /// wrote it). `reference` (N, 10) rows `[p (3), v (3), a (3), yaw]`; `feedback` (N, 7)
    /// rows `[use (0/1), roll, pitch, yaw, p, q, r]` replace the fusion's attitude and the
    /// gyro rates where `use` is 1. Writes `[u (4), fused roll, pitch, yaw]` into `out` (N, 7).
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        bus: PyReadonlyArray2<'py, f64>,
        reference: PyReadonlyArray2<'py, f64>,
        feedback: PyReadonlyArray2<'py, f64>,
        mut out: numpy::PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let n = self.loops.len();
        let (b, rf, fb) = (bus.as_array(), reference.as_array(), feedback.as_array());
        check_rows("bus", &b, bus::WIDTH, Some(n))?;
        check_rows("reference", &rf, reference::WIDTH, Some(n))?;
        check_rows("feedback", &fb, feedback::WIDTH, Some(n))?;
        let o = out_slice(
            "out",
            out.as_slice_mut(),
            control::WIDTH * n,
            &format!("({n}, {})", control::WIDTH),
        )?;
        let inputs: Vec<(
            quadsim::sim::Readings,
            quadsim::sim::Reference,
            Option<quadsim::sim::Override>,
        )> = (0..n)
            .map(|i| {
                let r = quadsim::sim::Readings {
                    gyro: cols3(&b, i, bus::GYRO),
                    accel: cols3(&b, i, bus::ACCEL),
                    heading: b[[i, bus::HEADING]],
                    heading_fresh: b[[i, bus::HEADING_FRESH]] != 0.0,
                    position: cols3(&b, i, bus::POSITION),
                    position_time: b[[i, bus::POSITION_TIME]],
                    position_fresh: b[[i, bus::POSITION_FRESH]] != 0.0,
                    on_ground: false,
                    impact_speed: 0.0,
                };
                let reference = quadsim::sim::Reference {
                    p: cols3(&rf, i, reference::P),
                    v: cols3(&rf, i, reference::V),
                    a: cols3(&rf, i, reference::A),
                    yaw: rf[[i, reference::YAW]],
                };
                let o = (fb[[i, feedback::USE]] != 0.0).then(|| quadsim::sim::Override {
                    attitude: cols3(&fb, i, feedback::ATTITUDE),
                    rates: cols3(&fb, i, feedback::RATES),
                });
                (r, reference, o)
            })
            .collect();
        let mut rows: Vec<_> = self
            .loops
            .iter_mut()
            .zip(o.chunks_mut(control::WIDTH))
            .collect();
        py.detach(|| {
            par_rows(&mut rows, |i, (l, row)| {
                let (r, rf, ov) = &inputs[i];
                let c = l.control(r, rf, ov.as_ref());
                row[cols(control::U, 4)].copy_from_slice(&c.u);
                row[cols(control::FUSED, 3)].copy_from_slice(&c.fused);
            })
        });
        Ok(())
    }
}

/// A batch of flight recoveries (`imuguard_core::recovery`), one per vehicle, each active
/// from its `start` on: attitude and rate feedback from the position fixes and the compass
/// in the simulator's bus.
#[pyclass(name = "Recovery", module = "imuguard._core")]
struct PyRecovery {
    items: Vec<imuguard_core::recovery::DefaultRecovery>,
    active: Vec<bool>,
}

#[pymethods]
impl PyRecovery {
    /// One recovery per parameter set in `params`, in `mode` (`"paper"` or `"observer"`), with
    /// `settings` (read by attribute: `imuguard.guard.RecoverySettings`, or a `GuardConfig`),
    /// at a tick of `dt` s.
    #[new]
    fn new(
        params: Vec<PyParams>,
        mode: &str,
        settings: PyRecoverySettings,
        dt: f32,
    ) -> PyResult<Self> {
        use imuguard_core::recovery::Recovery;
        let mode = parse_recovery_mode("mode", mode)?;
        let cfg = settings.to_core(dt);
        let items = params
            .iter()
            .map(|p| Recovery::new(p.to_core()?, cfg, mode).map_err(errors::core))
            .collect::<PyResult<Vec<_>>>()?;
        let n = items.len();
        Ok(PyRecovery {
            items,
            active: vec![false; n],
        })
    }

    /// Start the rows in `mask` at time `t` (s) from `attitude` (N, 3), `rates` (N, 3) and
    /// the rotors at `rotor` (N, 4).
    fn start(
        &mut self,
        mask: PyReadonlyArray1<'_, bool>,
        t: f64,
        attitude: PyReadonlyArray2<'_, f64>,
        rates: PyReadonlyArray2<'_, f64>,
        rotor: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<()> {
        let n = self.items.len();
        let (m, a, r, w) = (
            mask.as_array(),
            attitude.as_array(),
            rates.as_array(),
            rotor.as_array(),
        );
        if m.len() != n {
            return Err(errors::shape("mask", &format!("({n},)"), m.shape()));
        }
        check_rows("attitude", &a, 3, Some(n))?;
        check_rows("rates", &r, 3, Some(n))?;
        check_rows("rotor", &w, 4, Some(n))?;
        let t_us = to_us(t);
        for i in 0..n {
            if m[i] {
                let rot = cols4f(&w, i, 0);
                self.items[i].start(t_us, row3(&a, i), row3(&r, i), rot);
                self.active[i] = true;
            }
        }
        Ok(())
    }

    /// Stop every row (feedback goes back to the vehicle's own sources).
    fn stop(&mut self) {
        self.active.iter_mut().for_each(|a| *a = false);
    }

    /// One tick at `t` (s): reads the simulator `bus` (N, 16) and the commands `u` (N, 4)
    /// sent last tick; writes `[use, roll, pitch, yaw, p, q, r]` into `feedback` (N, 7)
    /// (`use` 1 for active rows, else 0; inactive rows only feed their position fits).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        bus: PyReadonlyArray2<'py, f64>,
        u: PyReadonlyArray2<'py, f64>,
        mut feedback: numpy::PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let n = self.items.len();
        let (b, u) = (bus.as_array(), u.as_array());
        check_rows("bus", &b, bus::WIDTH, Some(n))?;
        check_rows("u", &u, 4, Some(n))?;
        let fb = feedback_rows(feedback.as_slice_mut(), n)?;
        let t_us = to_us(t);
        let inputs: Vec<_> = (0..n)
            .map(|i| {
                let pos = (b[[i, bus::POSITION_FRESH]] != 0.0).then(|| {
                    (
                        to_us(b[[i, bus::POSITION_TIME]]),
                        cols3(&b, i, bus::POSITION).map(|v| v as f32),
                    )
                });
                let hd = (b[[i, bus::HEADING_FRESH]] != 0.0).then(|| b[[i, bus::HEADING]] as f32);
                let ui = cols4f(&u, i, 0);
                (ui, pos, hd)
            })
            .collect();
        let active = &self.active;
        let mut rows: Vec<_> = self
            .items
            .iter_mut()
            .zip(fb.chunks_mut(feedback::WIDTH))
            .collect();
        py.detach(|| {
            par_rows(&mut rows, |i, (rec, row)| {
                let (ui, pos, hd) = &inputs[i];
                if !active[i] {
                    if let Some(p) = pos {
                        rec.feed(*p);
                    }
                    row[feedback::USE] = 0.0;
                    return;
                }
                let f = rec.step(ui, t_us, *pos, *hd);
                // Active rows always take the recovery's feedback: before its first correction
                // it is the model propagated from the start state (observer) or the held
                // start attitude (paper).
                let _ = f.valid;
                write_feedback(row, true, &f);
            })
        });
        Ok(())
    }
}

/// The guard's settings, read by attribute from the `GuardConfig` dataclass of
/// `imuguard.guard` (its recovery fields as [`PyRecoverySettings`]; `chattering` None:
/// computed when the detector reads it).
#[derive(FromPyObject)]
struct PyGuardConfig {
    detector: PyDetector,
    svsf: PyConfig,
    recovery_mode: String,
    fdi: bool,
    recover: bool,
    chattering: Option<bool>,
}

/// The recovery's settings, read by attribute (`imuguard.guard.RecoverySettings`, or the
/// same fields of a `GuardConfig`): gains per recovered attitude (angle 1, rate 1/s, torque
/// bias 1/s^2), per compass sample (yaw 1, yaw rate 1/s), the position fit (`window` fixes,
/// `max_span_s` s) and `min_specific_force` (m/s^2).
#[derive(FromPyObject)]
struct PyRecoverySettings {
    gains: [f32; 3],
    yaw_gains: [f32; 2],
    window: usize,
    max_span_s: f32,
    min_specific_force: f32,
}

impl PyRecoverySettings {
    fn to_core(&self, dt: f32) -> imuguard_core::RecoveryConfig {
        imuguard_core::RecoveryConfig {
            dt,
            gains: self.gains,
            yaw_gains: self.yaw_gains,
            fit: AccelFitConfig {
                window: self.window,
                max_span_s: self.max_span_s,
            },
            min_specific_force: self.min_specific_force,
        }
    }
}

/// `imuguard_core::RecoveryConfig::default()` as Python reads it (each f32 as the shortest
/// decimal that gives it back, so 0.1 stays 0.1).
fn recovery_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = imuguard_core::RecoveryConfig::default();
    let f = |v: f32| format!("{v}").parse::<f64>().unwrap_or(v as f64);
    let out = PyDict::new(py);
    out.set_item("gains", d.gains.map(f).to_vec())?;
    out.set_item("yaw_gains", d.yaw_gains.map(f).to_vec())?;
    out.set_item("window", d.fit.window)?;
    out.set_item("max_span_s", f(d.fit.max_span_s))?;
    out.set_item("min_specific_force", f(d.min_specific_force))?;
    Ok(out)
}

/// Detector settings, read from the `DetectorConfig` dataclass of `imuguard.guard`.
#[derive(FromPyObject)]
struct PyDetector {
    kind: String,
    nominal: [f32; 5],
    threshold: [f32; 5],
    chatter_band: [f32; 3],
    persist: u16,
    release: u16,
    confirm: u16,
    warmup: u32,
}

impl PyDetector {
    fn to_core(&self) -> PyResult<imuguard_core::DetectorConfig> {
        use imuguard_core::DetectorKind;
        let kind = match self.kind.as_str() {
            "innovation" => DetectorKind::Innovation,
            "paper" => DetectorKind::Paper,
            "residual-only" => DetectorKind::ResidualOnly,
            other => {
                return Err(PyValueError::new_err(format!(
                    "detector must be 'innovation', 'paper' or 'residual-only', got {other:?}"
                )))
            }
        };
        let d = imuguard_core::DetectorConfig {
            kind,
            nominal: self.nominal,
            threshold: self.threshold,
            chatter_band: self.chatter_band,
            persist: self.persist,
            release: self.release,
            confirm: self.confirm,
            warmup: self.warmup,
        };
        d.validate().map_err(errors::core)?;
        Ok(d)
    }
}

/// Names of `imuguard_core::Sensor` (index = the enum's value).
const SENSOR_NAMES: [Option<&str>; 4] = [None, Some("imu"), Some("position"), Some("compass")];

/// A batch of guards (`imuguard_core::guard`), one per vehicle, stepped once per tick for all.
#[pyclass(name = "Guard", module = "imuguard._core")]
struct PyGuard {
    items: Vec<imuguard_core::DefaultGuard>,
    /// The frames of the last `step` (a buffer reused between calls).
    frames: Vec<imuguard_core::Frame>,
    attitude_rate_hz: f64,
    dt: f64,
    first_detection: Vec<Option<f64>>,
    isolation: Vec<Option<f64>>,
    active_from: Vec<Option<f64>>,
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
        use imuguard_core::GuardConfig;
        let PyGuardConfig {
            detector,
            svsf,
            recovery_mode,
            fdi,
            recover,
            chattering,
        } = config.extract()?;
        // The recovery's fields of the same object.
        let recovery: PyRecoverySettings = config.extract()?;
        let recovery_mode = parse_recovery_mode("recovery_mode", &recovery_mode)?;
        if !(attitude_rate_hz.is_finite() && attitude_rate_hz > 0.0) {
            return Err(PyValueError::new_err(format!(
                "attitude_rate_hz must be a positive number, got {attitude_rate_hz}"
            )));
        }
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
        let items = params
            .iter()
            .map(|p| imuguard_core::Guard::new(p.to_core()?, cfg).map_err(errors::core))
            .collect::<PyResult<Vec<_>>>()?;
        let n = items.len();
        Ok(PyGuard {
            frames: Vec::with_capacity(n),
            items,
            attitude_rate_hz,
            dt: svsf.dt as f64,
            first_detection: vec![None; n],
            isolation: vec![None; n],
            active_from: vec![None; n],
        })
    }

    fn __len__(&self) -> usize {
        self.items.len()
    }

    /// One tick at `t` (s) for every vehicle: reads the simulator `bus` (N, 16) and `out`
    /// (N, 7) (the motor commands sent last tick and the fused attitude, as `Sim.control`
    /// wrote them); writes `[use, roll, pitch, yaw, p, q, r]` into `feedback` (N, 7) (`use` 1
    /// where the feedback is the guard's, not the IMU's) and into `diag` (N, 15) the columns
    /// `[state, isolated, anomaly bits, chattering bits, fault bits, ratio position,
    /// ratio roll/pitch, ratio heading, ratio rates, ratio cross-check, CH_p, CH_q, CH_r,
    /// feedback source, stale bits]`
    /// (source 0 IMU, 1 recovery, 2 held: IMU isolated without recovery).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        bus: PyReadonlyArray2<'py, f64>,
        out: PyReadonlyArray2<'py, f64>,
        mut feedback: numpy::PyReadwriteArray2<'py, f64>,
        mut diag: numpy::PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        use imuguard_core::guard::fresh;
        use imuguard_core::{FeedbackSource, Frame};
        let n = self.items.len();
        let (b, o) = (bus.as_array(), out.as_array());
        check_rows("bus", &b, bus::WIDTH, Some(n))?;
        check_rows("out", &o, control::WIDTH, Some(n))?;
        let fb = feedback_rows(feedback.as_slice_mut(), n)?;
        let dg = out_slice(
            "diag",
            diag.as_slice_mut(),
            diag::WIDTH * n,
            &format!("({n}, {})", diag::WIDTH),
        )?;
        let t_us = to_us(t);
        let r = self.attitude_rate_hz;
        let att_fresh = ((t * r + 1e-9).floor() != ((t - self.dt) * r + 1e-9).floor()) as u8;
        // The frames go into a buffer kept between calls (no allocation per tick).
        let mut frames = core::mem::take(&mut self.frames);
        frames.clear();
        frames.extend((0..n).map(|i| {
            let mut fr = fresh::GYRO | fresh::ACCEL | (att_fresh * fresh::ATTITUDE);
            if b[[i, bus::HEADING_FRESH]] != 0.0 {
                fr |= fresh::HEADING;
            }
            if b[[i, bus::POSITION_FRESH]] != 0.0 {
                fr |= fresh::POSITION;
            }
            Frame {
                t_us,
                gyro: cols3(&b, i, bus::GYRO).map(|v| v as f32),
                accel: cols3(&b, i, bus::ACCEL).map(|v| v as f32),
                attitude: cols3(&o, i, control::FUSED).map(|v| v as f32),
                heading: b[[i, bus::HEADING]] as f32,
                position: cols3(&b, i, bus::POSITION).map(|v| v as f32),
                position_time_us: to_us(b[[i, bus::POSITION_TIME]]),
                fresh: fr,
                u_prev: cols4f(&o, i, control::U),
            }
        }));
        let mut rows: Vec<_> = self
            .items
            .iter_mut()
            .zip(
                fb.chunks_mut(feedback::WIDTH)
                    .zip(dg.chunks_mut(diag::WIDTH)),
            )
            .collect();
        py.detach(|| {
            par_rows(&mut rows, |i, (g, (row, d))| {
                write_output(&g.step(&frames[i]), row, d);
            })
        });
        self.frames = frames;
        for i in 0..n {
            let d = &dg[i * diag::WIDTH..(i + 1) * diag::WIDTH];
            if self.first_detection[i].is_none() && d[diag::ANOMALY] != 0.0 {
                self.first_detection[i] = Some(t);
            }
            if self.isolation[i].is_none() && d[diag::ISOLATED] != 0.0 {
                self.isolation[i] = Some(t);
            }
            if self.active_from[i].is_none()
                && d[diag::SOURCE] == FeedbackSource::Recovery as u8 as f64
            {
                self.active_from[i] = Some(t);
            }
        }
        Ok(())
    }

    /// Run the guard of vehicle 0 over a recorded sequence (an offline replay), one tick per
    /// row of `frames` (T, 20), in one call with the GIL released. Columns: t (0, s), gyro
    /// (1-3, rad/s FRD), accel (4-6, m/s^2 specific force FRD), fused attitude (7-9, rad ZYX
    /// roll, pitch, yaw), heading (10, rad), position (11-13, m NED), position measurement
    /// time (14, s), motor commands of the previous tick (15-18, 0..1), fresh bits (19: 1 gyro,
    /// 2 accel, 4 attitude, 8 heading, 16 position). Returns `(diag (T, 15), feedback (T, 7))`
    /// (15 columns, as `step`). The first-detection, isolation and recovery times are
    /// updated as `step` does.
    #[allow(clippy::type_complexity)]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        frames: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        use imuguard_core::{FeedbackSource, Frame};
        let f = frames.as_array();
        check_rows("frames", &f, frame::WIDTH, None)?;
        let n = f.shape()[0];
        let first = (
            self.first_detection[0],
            self.isolation[0],
            self.active_from[0],
        );
        let g = self
            .items
            .get_mut(0)
            .ok_or_else(|| PyValueError::new_err("the guard has no vehicles"))?;
        let mut dg = vec![0.0f64; n * diag::WIDTH];
        let mut fb = vec![0.0f64; n * feedback::WIDTH];
        let times = py.detach(|| {
            let (mut det, mut iso, mut act) = first;
            for i in 0..n {
                let c3 = |at: usize| cols3(&f, i, at).map(|v| v as f32);
                let bits = f[[i, frame::FRESH]];
                let fr = if bits.is_finite() && (0.0..=255.0).contains(&bits) {
                    bits as u8
                } else {
                    0
                };
                let frame = Frame {
                    t_us: to_us(f[[i, frame::T]]),
                    gyro: c3(frame::GYRO),
                    accel: c3(frame::ACCEL),
                    attitude: c3(frame::ATTITUDE),
                    heading: f[[i, frame::HEADING]] as f32,
                    position: c3(frame::POSITION),
                    position_time_us: to_us(f[[i, frame::POSITION_TIME]]),
                    fresh: fr,
                    u_prev: cols4f(&f, i, frame::U_PREV),
                };
                let out = g.step(&frame);
                let d = &mut dg[i * diag::WIDTH..(i + 1) * diag::WIDTH];
                let w = feedback::WIDTH;
                write_output(&out, &mut fb[i * w..(i + 1) * w], d);
                let t = f[[i, frame::T]];
                if det.is_none() && out.anomaly != 0 {
                    det = Some(t);
                }
                if iso.is_none() && d[diag::ISOLATED] != 0.0 {
                    iso = Some(t);
                }
                if act.is_none() && out.source == FeedbackSource::Recovery {
                    act = Some(t);
                }
            }
            (det, iso, act)
        });
        self.first_detection[0] = times.0;
        self.isolation[0] = times.1;
        self.active_from[0] = times.2;
        Ok((
            to_array2(dg, diag::WIDTH).into_pyarray(py),
            to_array2(fb, feedback::WIDTH).into_pyarray(py),
        ))
    }

    /// Per vehicle: the isolated sensor (`"imu"`, `"position"`, `"compass"` or None).
    fn isolated(&self) -> Vec<Option<&'static str>> {
        self.items
            .iter()
            .map(|g| SENSOR_NAMES.get(g.isolated() as usize).copied().flatten())
            .collect()
    }

    /// Per vehicle: time (s) of the first anomaly, or None.
    fn first_detection_time(&self) -> Vec<Option<f64>> {
        self.first_detection.clone()
    }

    /// Per vehicle: time (s) of the isolation, or None.
    fn isolation_time(&self) -> Vec<Option<f64>> {
        self.isolation.clone()
    }

    /// Per vehicle: time (s) from which the feedback came from the recovery, or None.
    fn recovery_active_from(&self) -> Vec<Option<f64>> {
        self.active_from.clone()
    }

    /// Forget everything (a new flight for every vehicle).
    fn reset(&mut self) {
        self.items.iter_mut().for_each(|g| g.reset());
        let n = self.items.len();
        self.first_detection = vec![None; n];
        self.isolation = vec![None; n];
        self.active_from = vec![None; n];
    }
}

/// One guard output as a feedback row `[use, roll, pitch, yaw, p, q, r]` (`use` 1 where the
/// controller takes the guard's feedback, not the IMU's own) and a diagnostics row (the
/// columns `Guard.step` documents).
fn write_output(out: &imuguard_core::Output, row: &mut [f64], d: &mut [f64]) {
    use imuguard_core::FeedbackSource;
    write_feedback(row, out.source != FeedbackSource::Imu, &out.feedback);
    d[diag::STATE] = out.state as u8 as f64;
    d[diag::ISOLATED] = out.isolated as u8 as f64;
    d[diag::ANOMALY] = out.anomaly as f64;
    d[diag::CHATTERING] = out.chattering as f64;
    d[diag::FAULTS] = out.faults as f64;
    for (v, r) in d[cols(diag::RATIO, 5)].iter_mut().zip(out.ratio) {
        *v = r as f64;
    }
    for (v, c) in d[cols(diag::CH, 3)].iter_mut().zip(out.chatter) {
        *v = c as f64;
    }
    d[diag::SOURCE] = out.source as u8 as f64;
    d[diag::STALE] = out.stale as f64;
}

/// A feedback row: `use`, the attitude and the rates.
fn write_feedback(row: &mut [f64], used: bool, f: &imuguard_core::Feedback) {
    row[feedback::USE] = used as u8 as f64;
    for k in 0..3 {
        row[feedback::ATTITUDE + k] = f.attitude[k] as f64;
        row[feedback::RATES + k] = f.rates[k] as f64;
    }
}

/// The `feedback` output array of `n` vehicles, checked.
fn feedback_rows(a: Result<&mut [f64], numpy::AsSliceError>, n: usize) -> PyResult<&mut [f64]> {
    out_slice(
        "feedback",
        a,
        feedback::WIDTH * n,
        &format!("({n}, {})", feedback::WIDTH),
    )
}

/// Hover command of each motor for the parameter set.
#[pyfunction]
fn hover_command(params: PyParams) -> PyResult<f32> {
    Ok(params.to_core()?.hover_command())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(attitude_from_thrust, m)?)?;
    m.add_function(wrap_pyfunction!(accel_from_positions, m)?)?;
    m.add_function(wrap_pyfunction!(recover_attitude, m)?)?;
    m.add_function(wrap_pyfunction!(propagate, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(hover_command, m)?)?;
    m.add_function(wrap_pyfunction!(validate_params, m)?)?;
    m.add_class::<PySvsf>()?;
    m.add_class::<PyFleet>()?;
    m.add_class::<PySim>()?;
    m.add_class::<PyRecovery>()?;
    m.add_class::<PyGuard>()?;
    m.add("GUARD_DIAG_COLUMNS", diag::WIDTH)?;
    m.add("TRUTH_STATE_LEN", quadsim::NS)?;
    m.add("BUS_COLUMNS", bus::WIDTH)?;
    m.add("FRAME_COLUMNS", frame::WIDTH)?;
    // The row layouts: {name: [(field, first column, width), ...]} (see `layout`).
    let layouts = PyDict::new(m.py());
    for (name, fields, _) in layout::LAYOUTS {
        layouts.set_item(*name, fields.to_vec())?;
    }
    m.add("LAYOUTS", layouts)?;
    m.add("RECOVERY_DEFAULTS", recovery_defaults(m.py())?)?;
    m.add("WINDOW_CAPACITY", svsf_core::DEFAULT_WINDOW_CAPACITY)?;
    m.add("FIT_CAPACITY", FIT_CAP)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
