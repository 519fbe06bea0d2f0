//! What the guard tells its caller between ticks: the event times, the isolated sensor or
//! motor, its parts and its settings (read-only).

use super::{DetectorConfig, Guard, Sensor, EVENT_DETECTION, EVENT_ISOLATION, SENSOR_GROUPS};
use crate::recovery::RecoveryCore;
use svsf_core::Svsf;

impl<const W: usize, const H: usize> Guard<W, H> {
    /// Time of the first anomaly bit, us.
    pub fn first_detection_us(&self) -> Option<u32> {
        self.event_at(EVENT_DETECTION)
    }

    /// Time of the isolation, us.
    pub fn isolation_us(&self) -> Option<u32> {
        self.event_at(EVENT_ISOLATION)
    }

    /// Record the event `bit` ([`EVENT_DETECTION`] or [`EVENT_ISOLATION`]) at `t_us`.
    #[inline]
    pub(super) fn event(&mut self, bit: u8, t_us: u32) {
        if let Some(t) = self.event_us.get_mut((bit >> 1) as usize) {
            *t = t_us;
            self.events |= bit;
        }
    }

    /// The time of the event `bit`, if it happened.
    #[inline]
    pub(super) fn event_at(&self, bit: u8) -> Option<u32> {
        let t = self.event_us.get((bit >> 1) as usize)?;
        (self.events & bit != 0).then_some(*t)
    }

    /// The isolated sensor (or [`Sensor::Actuator`]).
    pub fn isolated(&self) -> Sensor {
        self.isolated
    }

    /// The failing motor (index from 0, PX4 order) and its estimated efficiency, once the
    /// actuator test has named one.
    pub fn isolated_motor(&self) -> Option<(usize, f32)> {
        self.svsf.motor_efficiency().filter(|_| self.motor != 0)
    }

    /// The estimator.
    pub fn svsf(&self) -> &Svsf<W, SENSOR_GROUPS> {
        &self.svsf
    }

    /// The recovery (without its model: it flies on the estimator's, [`Svsf::model`]).
    pub fn recovery(&self) -> &RecoveryCore<H> {
        &self.recovery
    }

    /// The detector's settings.
    pub fn detector(&self) -> &DetectorConfig {
        &self.cfg.detector
    }

    /// True while the feedback comes from the recovery.
    pub fn recovering(&self) -> bool {
        self.recovering
    }
}
