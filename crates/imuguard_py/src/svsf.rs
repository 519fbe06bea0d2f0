//! The SVSF estimator (`svsf_core::DefaultSvsf`): the `Svsf` class, per tick or batched, and
//! the online calibration that runs one over a stretch of flight.

use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use svsf_core::{DefaultSvsf, Measurement, StepReport, NX};

use crate::convert::config::{params_dict, PyParams, PySvsfConfig};
use crate::convert::{
    check_len, check_rows, f64s, put_row, row_f32, set_array1, set_array2, MOTORS,
};
use crate::convert::{check_motor_rows, motor_row_f32};
use crate::errors;

/// CH signals of the chattering monitor (`DefaultSvsf::ch`).
const CH: usize = 4;
/// Parameter deviations (`svsf_core::ParamDeviation`, in the order of [`deviation`]).
const DEVIATION: usize = 7;

/// Per-tick inputs of a batch run, converted once to f32.
struct Inputs {
    u: Vec<[f32; MOTORS]>,
    z: Vec<[f32; NX]>,
    fresh: Vec<u16>,
}

impl Inputs {
    fn new(u: &ArrayView2<f64>, z: &ArrayView2<f64>, fresh: &ArrayView1<u16>) -> PyResult<Self> {
        check_motor_rows("u", u, None)?;
        let n = u.shape()[0];
        check_rows("z", z, NX, Some(n))?;
        check_len("fresh", fresh, n)?;
        Ok(Inputs {
            u: (0..n).map(|k| motor_row_f32(u, k)).collect(),
            z: (0..n).map(|k| row_f32(z, k)).collect(),
            fresh: fresh.to_vec(),
        })
    }

    fn len(&self) -> usize {
        self.u.len()
    }

    /// Tick `k` through the filter.
    fn step(&self, f: &mut DefaultSvsf, k: usize) -> StepReport {
        f.step(
            &self.u[k],
            &Measurement {
                z: self.z[k],
                fresh: self.fresh[k],
            },
        )
    }
}

fn deviation(d: &svsf_core::ParamDeviation) -> [f32; DEVIATION] {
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

/// The SVSF estimator (`svsf_core::DefaultSvsf`): per-tick `step` and a batched `run`.
#[pyclass(name = "Svsf", module = "imuguard._core")]
#[derive(Clone)]
pub struct PySvsf {
    inner: DefaultSvsf,
}

#[pymethods]
impl PySvsf {
    #[new]
    fn new(params: PyParams, config: PySvsfConfig) -> PyResult<Self> {
        let inner = DefaultSvsf::new(params.to_core()?, config.to_core()?).map_err(errors::core)?;
        Ok(PySvsf { inner })
    }

    /// One tick. Returns `(corrected, rejected, flags)`.
    fn step(&mut self, u: [f32; MOTORS], z: [f32; NX], fresh: u16) -> (u16, u16, u8) {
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
        let inp = Inputs::new(&u.as_array(), &z.as_array(), &fresh.as_array())?;
        let n = inp.len();
        let f = &mut self.inner;
        let out = py.detach(|| {
            let mut o = RunOut::with_len(n);
            for k in 0..n {
                let r = inp.step(f, k);
                o.push(k, f, r);
            }
            o
        });
        out.into_dict(py)
    }

    #[getter]
    fn x_post(&self) -> Vec<f64> {
        f64s(self.inner.x_post().as_slice())
    }
    #[getter]
    fn x_prior(&self) -> Vec<f64> {
        f64s(self.inner.x_prior().as_slice())
    }
    #[getter]
    fn e_prior(&self) -> Vec<f64> {
        f64s(self.inner.e_prior())
    }
    #[getter]
    fn e_post(&self) -> Vec<f64> {
        f64s(self.inner.e_post())
    }
    #[getter]
    fn residual(&self) -> Vec<f64> {
        f64s(self.inner.residual().sums())
    }
    #[getter]
    fn residual_counts(&self) -> Vec<u16> {
        self.inner.residual().counts().to_vec()
    }
    #[getter]
    fn ch(&self) -> Vec<f64> {
        f64s(&self.inner.ch())
    }
    #[getter]
    fn param_deviation(&self) -> Vec<f64> {
        f64s(&deviation(&self.inner.param_deviation()))
    }
    #[getter]
    fn relative_deviation(&self) -> Vec<f64> {
        f64s(&self.inner.chattering().relative())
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
            ch: vec![0.0; n * CH],
            deviation: vec![0.0; n * DEVIATION],
            corrected: vec![0; n],
            rejected: vec![0; n],
            flags: vec![0; n],
        }
    }

    fn push(&mut self, k: usize, f: &DefaultSvsf, r: StepReport) {
        put_row(&mut self.x_post, k, f.x_post().as_slice());
        put_row(&mut self.x_prior, k, f.x_prior().as_slice());
        put_row(&mut self.e_prior, k, f.e_prior());
        put_row(&mut self.residual, k, f.residual().sums());
        put_row(&mut self.ch, k, &f.ch());
        put_row(&mut self.deviation, k, &deviation(&f.param_deviation()));
        self.corrected[k] = r.corrected;
        self.rejected[k] = r.rejected;
        self.flags[k] = r.flags;
    }

    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        set_array2(&d, "x_post", self.x_post, NX)?;
        set_array2(&d, "x_prior", self.x_prior, NX)?;
        set_array2(&d, "e_prior", self.e_prior, NX)?;
        set_array2(&d, "residual", self.residual, NX)?;
        set_array2(&d, "ch", self.ch, CH)?;
        set_array2(&d, "param_deviation", self.deviation, DEVIATION)?;
        set_array1(&d, "corrected", self.corrected)?;
        set_array1(&d, "rejected", self.rejected)?;
        set_array1(&d, "flags", self.flags)?;
        Ok(d)
    }
}

/// Online calibration over a stretch of nominal flight: runs a fresh filter with `params` and
/// `config` over the ticks and returns `(refined params dict, refined bits, relative (7,),
/// samples (4,))`.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn calibrate<'py>(
    py: Python<'py>,
    params: PyParams,
    config: PySvsfConfig,
    u: PyReadonlyArray2<'py, f64>,
    z: PyReadonlyArray2<'py, f64>,
    fresh: PyReadonlyArray1<'py, u16>,
    min_excitation: f32,
) -> PyResult<(Bound<'py, PyDict>, u8, Vec<f64>, Vec<u32>)> {
    let p = params.to_core()?;
    let mut f = DefaultSvsf::new(p, config.to_core()?).map_err(errors::core)?;
    let inp = Inputs::new(&u.as_array(), &z.as_array(), &fresh.as_array())?;
    let res = py.detach(|| {
        let mut cal = svsf_core::Calibration::new();
        for k in 0..inp.len() {
            inp.step(&mut f, k);
            cal.accumulate(&f);
        }
        cal.refine(&p, min_excitation)
    });
    let c = res.map_err(errors::core)?;
    Ok((
        params_dict(py, &c.params)?,
        c.refined,
        f64s(&c.relative),
        c.samples.to_vec(),
    ))
}
