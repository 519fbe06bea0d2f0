//! A batch of truth vehicles (`quadsim::Vehicle`): the `Fleet` class.

use numpy::{PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2};
use pyo3::prelude::*;

use crate::batch::par_zip;
use crate::convert::config::PyParams;
use crate::convert::{
    check_motor_rows, check_positive, check_rows, motor_row, out_len, out_rows, rows, MOTORS, XYZ,
};

/// A batch of truth vehicles (`quadsim`): state arrays of shape (N, 17) advanced in place.
#[pyclass(name = "Fleet", module = "imuguard._core")]
pub struct PyFleet {
    vehicles: Vec<quadsim::Vehicle>,
}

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
        mut x: PyReadwriteArray2<'py, f64>,
        u: PyReadonlyArray2<'py, f64>,
        wind: PyReadonlyArray2<'py, f64>,
        dt: f64,
        mut sf: PyReadwriteArray2<'py, f64>,
        mut ground: PyReadwriteArray1<'py, bool>,
        mut impact: PyReadwriteArray1<'py, f64>,
    ) -> PyResult<()> {
        let n = self.vehicles.len();
        check_positive("dt", dt)?;
        let u = u.as_array();
        let wind = wind.as_array();
        check_motor_rows("u", &u, Some(n))?;
        check_rows("wind", &wind, XYZ, Some(n))?;
        let x = out_rows("x", x.as_slice_mut(), n, quadsim::NS)?;
        let sf = out_rows("sf", sf.as_slice_mut(), n, XYZ)?;
        let ground = out_len("ground", ground.as_slice_mut(), n)?;
        let impact = out_len("impact", impact.as_slice_mut(), n)?;
        let uv: Vec<[f64; MOTORS]> = (0..n).map(|i| motor_row(&u, i)).collect();
        let wv: Vec<[f64; XYZ]> = rows(&wind);
        let rows = x
            .chunks_mut(quadsim::NS)
            .zip(sf.chunks_mut(XYZ))
            .zip(ground.iter_mut().zip(impact.iter_mut()));
        py.detach(|| {
            par_zip(&self.vehicles, rows, |i, v, ((xs, sfs), (g, imp))| {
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
