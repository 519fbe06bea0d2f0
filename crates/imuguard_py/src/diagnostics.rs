//! The guard's diagnostics record (`imuguard_core::Diagnostics`, the C ABI's
//! `ImuguardDiagnostics`) as a Python dict: the codes by name, times in seconds, the arrays
//! as numpy arrays.

use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use imuguard_core::guard::{diagnostics_event as event, diagnostics_health as health};
use imuguard_core::{DetectionState, Diagnostics, FeedbackSource, Sensor};

use crate::layout::{RULES, SENSORS};

/// The recovery's reasons (`imuguard_core::recovery::why`) by code.
pub const REASONS: [&str; 5] = ["ready", "no_fix", "fit_invalid", "fit_too_old", "starting"];
const _: () = {
    use imuguard_core::recovery::why;
    assert!(why::READY == 0 && why::NO_FIX == 1 && why::FIT_INVALID == 2);
    assert!(why::FIT_TOO_OLD == 3 && why::STARTING == 4);
};

/// A time of the frame's clock (us) in s, None where `valid` is false.
fn seconds(us: u32, valid: bool) -> Option<f64> {
    valid.then_some(us as f64 * 1e-6)
}

/// `d` as the dict `Guard.diagnostics` documents.
pub fn to_dict<'py>(py: Python<'py>, d: &Diagnostics) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let state = match d.state {
        DetectionState::Warmup => "warmup",
        DetectionState::Nominal => "nominal",
        DetectionState::Anomaly => "anomaly",
        DetectionState::Isolated => "isolated",
    };
    let source = match d.source {
        FeedbackSource::Imu => "imu",
        FeedbackSource::Recovery => "recovery",
        FeedbackSource::Held => "held",
    };
    let isolated = match d.isolated {
        Sensor::None => None,
        s => SENSORS.get(s as usize - 1).copied(),
    };
    out.set_item("t", d.t_us as f64 * 1e-6)?;
    out.set_item("ticks", d.ticks)?;
    out.set_item("innovation", d.innovation.to_vec().into_pyarray(py))?;
    out.set_item("ratio", d.ratio.to_vec().into_pyarray(py))?;
    out.set_item("heading_drift", d.heading_drift)?;
    out.set_item("ins", d.ins.to_vec().into_pyarray(py))?;
    out.set_item("chatter", d.chatter.to_vec().into_pyarray(py))?;
    out.set_item("motor_efficiency", d.motor_efficiency)?;
    out.set_item(
        "detection_time",
        seconds(d.detection_us, d.events & event::DETECTED != 0),
    )?;
    out.set_item(
        "isolation_time",
        seconds(d.isolation_us, d.events & event::ISOLATED != 0),
    )?;
    out.set_item(
        "correction_age",
        seconds(d.correction_age_us, d.correction_age_us != u32::MAX),
    )?;
    out.set_item("corrected", d.corrected)?;
    out.set_item("skipped", d.skipped)?;
    out.set_item("run", d.run)?;
    out.set_item("state", state)?;
    out.set_item("source", source)?;
    out.set_item("isolated", isolated)?;
    out.set_item(
        "isolated_motor",
        (d.isolated_motor > 0).then_some(d.isolated_motor),
    )?;
    out.set_item(
        "rule",
        RULES.get(d.rule as usize).copied().unwrap_or("none"),
    )?;
    out.set_item("anomaly", d.anomaly)?;
    out.set_item("chattering", d.chattering)?;
    out.set_item("faults", d.faults)?;
    out.set_item("stale", d.stale)?;
    out.set_item("report_flags", d.report_flags)?;
    out.set_item("usable", d.health & health::USABLE != 0)?;
    out.set_item("ready", d.health & health::READY != 0)?;
    out.set_item(
        "health_reason",
        REASONS
            .get(d.health_reason as usize)
            .copied()
            .unwrap_or("?"),
    )?;
    Ok(out)
}
