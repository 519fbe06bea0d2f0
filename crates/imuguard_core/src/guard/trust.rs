//! The ring of trusted IMU feedback: the last fused attitudes and gyro rates from ticks when
//! the IMU was not isolated, so the recovery starts from the entry before the anomaly run
//! that led to the isolation.

use super::Frame;
use fmath::Ring;

/// Depth of the ring.
const TRUST: usize = 8;
/// Ticks the attack needed to lift the windowed statistic, skipped besides the run.
const TRUST_MARGIN: usize = 4;

/// The last [`TRUST`] trusted `[roll, pitch, yaw, p, q, r]`.
#[derive(Clone, Debug)]
pub(super) struct Trust {
    ring: Ring<[f32; 6], TRUST>,
}

impl Trust {
    pub(super) fn new() -> Self {
        Trust {
            ring: Ring::new([0.0; 6]),
        }
    }

    /// Forget every entry.
    pub(super) fn reset(&mut self) {
        self.ring.clear();
    }

    /// Number of entries.
    #[cfg(test)]
    pub(super) fn len(&self) -> usize {
        self.ring.len()
    }

    /// Trust the frame's fused attitude and gyro rates.
    #[inline]
    pub(super) fn push(&mut self, f: &Frame) {
        self.ring.push([
            f.attitude[0],
            f.attitude[1],
            f.attitude[2],
            f.gyro[0],
            f.gyro[1],
            f.gyro[2],
        ]);
    }

    /// The newest trusted (attitude, rates) from before a run of `run` anomalous ticks, with
    /// a margin for the ticks the attack needed to lift the windowed statistic (the oldest
    /// entry when the ring is shorter), or None when nothing is trusted.
    pub(super) fn before(&self, run: u16) -> Option<([f32; 3], [f32; 3])> {
        let back = (run as usize + 1 + TRUST_MARGIN).min(self.ring.len());
        let e = self.ring.back(back.checked_sub(1)?)?;
        Some(([e[0], e[1], e[2]], [e[3], e[4], e[5]]))
    }
}
