//! The diagnostics record for logging ([`Diagnostics`]): what the guard's decisions rest on,
//! as of its last tick, in one flat `repr(C)` struct laid out as one uORB topic
//! (`examples/c/px4_module/ImuguardStatus.msg`: largest fields first, no padding between
//! them). Built on demand from the guard's state ([`Guard::diagnostics`]): a logger calls it
//! at its own rate, and the 1 kHz tick pays only for the few fields it keeps for it (its time,
//! the fault bits, the estimator's report and the isolating rule).

use super::{
    DetectionState, FeedbackSource, Guard, Sensor, EVENT_DETECTION, EVENT_ISOLATION, GROUPS,
};
use svsf_core::NX;

/// Which rule of the detector named the isolated sensor or motor (the diagnostics record's
/// `rule`; docs/fdi.md describes each).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Rule {
    /// Nothing isolated.
    #[default]
    None = 0,
    /// Innovation rule: the rates anomaly (the gyro against the model driven by the
    /// commands) -> IMU.
    Rates = 1,
    /// Innovation rule: the position anomaly -> position sensor.
    Position = 2,
    /// Innovation rule: the heading anomaly (short window) -> compass.
    Heading = 3,
    /// Innovation rule: the long-window heading test, held 0.5 s -> compass.
    HeadingDrift = 4,
    /// Innovation rule: a cross-check anomaly that led the roll/pitch one and cleared within
    /// `cross_impulse` ticks (a jump the vehicle did not make) -> position sensor.
    CrossImpulse = 5,
    /// Innovation rule: the cross-check over its threshold for `cross_persist` ticks with no
    /// other anomaly (a slow drift bending the fused attitude) -> IMU.
    CrossPersist = 6,
    /// Innovation rule: roll/pitch anomaly confirmed by the cross-check for `confirm` ticks
    /// -> IMU.
    AttitudeCross = 7,
    /// The INS step test's verdict (a velocity step in the position, or an acceleration step
    /// in the INS).
    InsStep = 8,
    /// The actuator test: a rates anomaly explained by one weak motor -> actuator.
    Motor = 9,
    /// The paper's rule: chattering of p, q or r beyond its band -> IMU.
    PaperChattering = 10,
    /// The paper's rule: no chattering within `confirm` ticks, heading anomaly only ->
    /// compass.
    PaperHeading = 11,
    /// The paper's rule: no chattering within `confirm` ticks -> position sensor.
    PaperPosition = 12,
    /// The residual-only baseline: the anomalous group with the largest ratio over its
    /// threshold names its sensor.
    LargestRatio = 13,
}

/// Bits of [`Diagnostics::events`].
pub mod event {
    /// [`Diagnostics::detection_us`](super::Diagnostics) holds the first anomaly's time.
    pub const DETECTED: u8 = 1;
    /// [`Diagnostics::isolation_us`](super::Diagnostics) holds the isolation's time.
    pub const ISOLATED: u8 = 2;
}

// (The event bits are the guard's own.)
const _: () = assert!(EVENT_DETECTION == event::DETECTED && EVENT_ISOLATION == event::ISOLATED);

/// Bits of [`Diagnostics::health`].
pub mod health {
    /// The recovery feeds back and may be flown on ([`Health::usable`](crate::recovery::Health)).
    pub const USABLE: u8 = 1;
    /// A fit was aligned recently: a recovery started now would be corrected
    /// ([`Health::ready`](crate::recovery::Health)).
    pub const READY: u8 = 2;
}

/// The guard's diagnostics as of its last tick, for logging (one uORB topic; ArduPilot: the
/// messages of docs/integration.md). Units SI, times in the frame's wrapping microseconds;
/// the 4-byte fields first, then the 2-byte, then the 1-byte ones, so that the layout is the
/// same as PX4's generated message struct after its `timestamp`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Diagnostics {
    /// Time of the last tick, us (0 before the first).
    pub t_us: u32,
    /// Ticks since set-up or reset (saturating).
    pub ticks: u32,
    /// The estimator's a-priori innovation `z - x_{k|k-1}` per state `[x, y, z, vx, vy, vz,
    /// phi, theta, psi, p, q, r]` (m, m/s, rad, rad/s; angles wrapped), each from the state's
    /// last correction: this tick's where its bit of `corrected` is set. Velocities: the
    /// pseudo-measurement's from the position. Held while recovering (the estimator stops).
    pub innovation: [f32; NX],
    /// Mean squared innovation over nominal per group (`GROUP_*`: position, roll/pitch,
    /// heading, rates, cross-check), as in the tick's output.
    pub ratio: [f32; GROUPS],
    /// The long-window heading test's statistic over its nominal.
    pub heading_drift: f32,
    /// The INS step test's two GLRs over their thresholds (0 while off).
    pub ins: [f32; 2],
    /// `CH_p, CH_q, CH_r` (eq. 6), rad/s per tick.
    pub chatter: [f32; 3],
    /// The failing motor's estimated efficiency (1: none named).
    pub motor_efficiency: f32,
    /// Time of the first anomaly, us (valid with the `events` bit DETECTED, 1).
    pub detection_us: u32,
    /// Time of the isolation, us (valid with the `events` bit ISOLATED, 2).
    pub isolation_us: u32,
    /// The recovery's time since its last aligned fit, us (`u32::MAX`: none yet).
    pub correction_age_us: u32,
    /// States the estimator corrected on the last tick it ran (bit `j` for state `j`; the
    /// velocities from the position fix's pseudo-measurement). (None is rejected: a
    /// non-finite sample is a fault, in `faults`, and not passed to it.)
    pub corrected: u16,
    /// Position fits the recovery could not align (since it started; idle: since set-up).
    pub skipped: u16,
    /// Ticks of the current run of anomalous ticks (0 with no test over its threshold and no
    /// anomaly bit).
    pub run: u16,
    /// The detection state.
    pub state: DetectionState,
    /// Where the controller's feedback came from.
    pub source: FeedbackSource,
    /// The isolated sensor (latched), or the actuator.
    pub isolated: Sensor,
    /// The failing motor, from 1 in PX4 order (0: none).
    pub isolated_motor: u8,
    /// The rule that made the last isolation (none while nothing is isolated).
    pub rule: Rule,
    /// Anomaly bits (bit `GROUP_*`, `ANOMALY_HEADING_DRIFT`, `ANOMALY_INS`).
    pub anomaly: u8,
    /// Chattering bits, p, q, r.
    pub chattering: u8,
    /// The last frame's fault bits (bits of `fresh`, and `FAULT_MOTORS`).
    pub faults: u8,
    /// Stale channels (bits of `fresh`).
    pub stale: u8,
    /// The estimator's report flags of the last tick it ran (`svsf_core::flags`).
    pub report_flags: u8,
    /// Which of the event times are valid: bit DETECTED (1), ISOLATED (2).
    pub events: u8,
    /// The recovery's health: bit USABLE (1), READY (2).
    pub health: u8,
    /// Why the recovery is not usable (feeding back) or not ready (idle), as the output's
    /// `recovery.reason`.
    pub health_reason: u8,
    /// Zero (the struct's size a multiple of 4).
    pub reserved: [u8; 1],
}

impl<const W: usize, const H: usize> Guard<W, H> {
    /// The diagnostics record as of the last tick (before the first: zeros, an efficiency of
    /// 1, no correction). Not on the tick's path: computed from the guard's state on each
    /// call.
    pub fn diagnostics(&self) -> Diagnostics {
        let mut d = Diagnostics::default();
        self.diagnostics_into(&mut d);
        d
    }

    /// [`Guard::diagnostics`] written into `d` in place (every field).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // logging, not the 1 kHz path
    pub fn diagnostics_into(&self, d: &mut Diagnostics) {
        let h = self.recovery.health(self.t_us, self.recovering);
        let anomaly = self.anomaly();
        *d = Diagnostics {
            t_us: self.t_us,
            ticks: self.ticks,
            innovation: *self.svsf.e_prior(),
            ratio: self.ratio,
            heading_drift: self.heading_drift,
            ins: self.ins.ratio(),
            chatter: self.chatter,
            motor_efficiency: self.isolated_motor().map_or(1.0, |(_, e)| e),
            detection_us: self.event_at(EVENT_DETECTION).unwrap_or(0),
            isolation_us: self.event_at(EVENT_ISOLATION).unwrap_or(0),
            correction_age_us: h.correction_age_us,
            corrected: self.corrected,
            skipped: h.skipped,
            run: self.detector.run,
            state: self.detection_state(),
            source: if self.recovering {
                FeedbackSource::Recovery
            } else if self.isolated == Sensor::Imu {
                FeedbackSource::Held
            } else {
                FeedbackSource::Imu
            },
            isolated: self.isolated,
            isolated_motor: self.motor,
            rule: self.rule,
            anomaly,
            chattering: self.chattering,
            faults: self.faults,
            stale: self.stale.stale(),
            report_flags: self.report_flags,
            // (The guard's event bits are these two only.)
            events: self.events,
            health: (if h.usable { health::USABLE } else { 0 })
                | (if h.ready { health::READY } else { 0 }),
            health_reason: h.reason,
            reserved: [0; 1],
        };
    }
}
