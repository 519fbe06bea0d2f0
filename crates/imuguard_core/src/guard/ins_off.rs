//! The INS step test left out (`--cfg imuguard_no_ins`, the Cortex-M4F library's build:
//! `scripts/build-embedded`). `ins.rs` costs about 3.4 KB of flash there, past the 24 KiB
//! target (docs/embedded.md); until that is paid for, the embedded guard runs without it, and
//! a configuration that turns it on is refused (`Field::InsThreshold`). Same interface as
//! `ins.rs`: nothing runs, nothing is named.

use super::{DetectorConfig, Frame, Sensor};

/// As `ins.rs`: the settling, s.
pub const SETTLE_S: f32 = 20.0;
/// As `ins.rs`: the hold, s.
pub const HOLD_S: f32 = 1.0;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct InsStep;

impl InsStep {
    pub(super) fn new() -> Self {
        InsStep
    }

    pub(super) fn reset(&mut self) {}

    pub(super) fn ratio(&self) -> [f32; 2] {
        [0.0; 2]
    }

    pub(super) fn verdict(&self) -> Sensor {
        Sensor::None
    }

    #[inline]
    pub(super) fn update(&mut self, _f: &Frame, _ok: u8, _dt: f32, _d: &DetectorConfig) {}
}
