//! The actuator decision's wiring in the guard: the predicates by which the detector and the
//! actuator test read the rates group once a motor fault is suspected or named (issue 17).
//!
//! (Kept as named predicates so that `.cargo/mutants.toml` can name them: its survivors are
//! not pinned by tests yet, and an exclusion by function name moves with the code, where
//! one by line number did not.)

use super::{DetectorKind, Guard, Sensor, GROUP_RATES};

impl<const W: usize, const H: usize> Guard<W, H> {
    /// The actuator test runs: the innovation rule with a window (also after a motor is
    /// named: a later rates anomaly may be the same motor, weaker).
    #[inline]
    pub(super) fn actuator_testing(&self) -> bool {
        let d = &self.cfg.detector;
        d.kind == DetectorKind::Innovation && d.actuator_window > 0 && self.cfg.fdi
    }

    /// The rates statistic is over its threshold on this tick (not the anomaly bit, which
    /// the detector holds through its release).
    #[inline(always)]
    pub(super) fn rates_over(&self) -> bool {
        self.ratio[GROUP_RATES] > self.cfg.detector.threshold[GROUP_RATES]
    }

    /// An IMU isolation `s` waits: in a motor fault's aftermath (`disturbed`) without a
    /// rates anomaly (`rates`), the other groups' anomalies are the vehicle's reaction.
    #[inline(always)]
    pub(super) fn imu_waits_out_fault(&self, s: Sensor, rates: bool) -> bool {
        s == Sensor::Imu && !rates && self.disturbed
    }

    /// The actuator test's run goes on this tick: the rates statistic over its threshold,
    /// or, before any motor fault, the rates anomaly bit held. (After a motor was named, a
    /// run starts with the statistic over its threshold again, not with the bit its fault
    /// left held.)
    #[inline(always)]
    pub(super) fn actuator_run(&self) -> bool {
        self.rates_over() || (self.detector.anomaly & (1 << GROUP_RATES) != 0 && !self.disturbed)
    }
}
