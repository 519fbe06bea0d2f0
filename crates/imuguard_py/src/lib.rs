//! `imuguard._core`: the Python face of the no_std core.
//!
//! Conventions as everywhere in imuguard (docs/conventions.md): SI units, world NED, body FRD,
//! ZYX Euler angles, state `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`. Arrays come in as
//! float64 (validated and made contiguous by the Python wrappers in `imuguard`), are converted
//! once to f32 for the core, and go back out as float64. Every batch call releases the GIL
//! while the core runs. Errors become `ValueError` in one place, `errors`.
//!
//! One module per class (`svsf`, `fleet`, `sim`, `recovery`, `guard`) or group of
//! functions (`model`, `attitude`, `wind`); the rows they exchange are named in `layout`, the
//! arrays and config objects are read in `convert`, the batch threads are in `batch`.
//! This file only registers them.

mod attitude;
mod batch;
mod convert;
mod diagnostics;
mod errors;
mod fleet;
mod flight;
mod guard;
mod layout;
mod model;
mod recovery;
mod rotorpy;
mod sim;
mod svsf;
mod wind;

use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(attitude::attitude_from_thrust, m)?)?;
    m.add_function(wrap_pyfunction!(attitude::accel_from_positions, m)?)?;
    m.add_function(wrap_pyfunction!(attitude::recover_attitude, m)?)?;
    m.add_function(wrap_pyfunction!(model::propagate, m)?)?;
    m.add_function(wrap_pyfunction!(svsf::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(model::hover_command, m)?)?;
    m.add_function(wrap_pyfunction!(model::validate_params, m)?)?;
    m.add_function(wrap_pyfunction!(wind::wind_filter_block, m)?)?;
    m.add_class::<svsf::PySvsf>()?;
    m.add_class::<fleet::PyFleet>()?;
    m.add_class::<sim::PySim>()?;
    m.add_class::<rotorpy::PyRotorpySim>()?;
    m.add_class::<recovery::PyRecovery>()?;
    m.add_class::<guard::PyGuard>()?;
    // The row layouts: {name: [(field, first column, width), ...]} (see `layout`).
    let layouts = PyDict::new(m.py());
    for (name, fields, _) in layout::LAYOUTS {
        layouts.set_item(*name, fields.to_vec())?;
    }
    m.add("LAYOUTS", layouts)?;
    // The frame's fresh bits and the sensor codes, by name (see `layout`).
    m.add(
        "FRESH",
        PyDict::from_sequence(&layout::FRESH.to_vec().into_pyobject(m.py())?)?,
    )?;
    m.add("SENSORS", layout::SENSORS.to_vec())?;
    m.add("RULES", layout::RULES.to_vec())?;
    m.add("HEALTH_REASONS", diagnostics::REASONS.to_vec())?;
    m.add(
        "RECOVERY_DEFAULTS",
        convert::config::recovery_defaults(m.py())?,
    )?;
    m.add("WINDOW_CAPACITY", svsf_core::DEFAULT_WINDOW_CAPACITY)?;
    m.add("FIT_CAPACITY", attitude::FIT_CAP)?;
    m.add(
        "HEADING_DRIFT_LEARN_S",
        imuguard_core::guard::HEADING_DRIFT_LEARN_S,
    )?;
    m.add("INS_SETTLE_S", imuguard_core::guard::INS_SETTLE_S)?;
    m.add("INS_HOLD_S", imuguard_core::guard::INS_HOLD_S)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
