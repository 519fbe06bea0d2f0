//! The guard: the one per-tick step flight firmware calls at 1 kHz.
//!
//! ```text
//! Frame (sensors + last commands) ─► SVSF (svsf_core) ─► residuals, chattering
//!                                         │
//!                                         ▼
//!                                  detector (this module) ─► state, isolated sensor
//!                                         │ IMU isolated
//!                                         ▼
//!                    recovery (position + compass, crate::recovery) ─► Feedback
//! ```
//!
//! While no IMU fault is isolated, the feedback is the frame's own fused attitude and gyro
//! rates (the guard is transparent). Once the IMU is isolated (and recovery is enabled), the
//! feedback comes from [`RecoveryCore`]: the controller is unchanged, only its feedback source.
//! With recovery off, an IMU isolation leaves the controller without attitude sensing: the
//! feedback holds the last trusted attitude ([`FeedbackSource::Held`], flagged invalid).
//! Isolations latch until [`Guard::reset`]: a sensor shown to be compromised is not trusted
//! again in the same flight.
//!
//! ## Statistics
//!
//! The SVSF's windowed residual (eq. 5) is summed per sensor group and divided by the number of
//! measured ticks in the window: a mean squared innovation per group,
//!
//! | group | states | sensor |
//! |---|---|---|
//! | [`GROUP_POSITION`] | x, y, z | position (motion capture / GNSS) |
//! | [`GROUP_ROLL_PITCH`] | phi, theta | IMU (the fused attitude) |
//! | [`GROUP_HEADING`] | psi | compass |
//! | [`GROUP_RATES`] | p, q, r | IMU (the gyro) |
//! | [`GROUP_CROSS`] | phi, theta | IMU or position: the fused attitude against the attitude recovered from position + heading |
//!
//! The cross-check (not an SVSF residual) is the squared difference between the fused roll and
//! pitch at the time a position fit refers to and the attitude recovered from that fit (paper
//! eq. 7-9, the recovery's own computation), smoothed over about five fixes.
//!
//! Each group's statistic is divided by its nominal value ([`DetectorConfig::nominal`]): the
//! *ratio*, 1 on average in nominal flight. A ratio above its threshold for [`DetectorConfig::persist`] consecutive
//! ticks raises the group's anomaly bit; the bit clears after [`DetectorConfig::release`]
//! consecutive ticks below half the threshold (hysteresis). The chattering signals
//! `CH_p, CH_q, CH_r` (eq. 6) are compared with their band: a sample beyond it counts as
//! chattering for the next residual window (chattering oscillates; it is not expected to stay
//! beyond the band tick after tick).
//!
//! ## Detectors
//!
//! - [`DetectorKind::Innovation`] (default): per-sensor innovation tests. The gyro is tested
//!   directly against the model driven by the known commands (a spoofed position makes the
//!   controller move the vehicle, but the gyro then agrees with the model): a rates anomaly
//!   isolates the IMU; otherwise a position anomaly isolates the position sensor; otherwise a
//!   heading anomaly the compass; a roll/pitch anomaly confirmed by the cross-check for
//!   [`DetectorConfig::confirm`] ticks isolates the IMU (an accelerometer attack bends the
//!   fused attitude, not the gyro, and the position-derived attitude disagrees with it). A
//!   roll/pitch anomaly alone is not isolated: hard manoeuvres (e.g. after a spoofed position
//!   drift) raise it too, through the attitude filter's accelerometer correction.
//!   Slow attacks (docs/fdi.md): an anomaly of the long-window heading test (`drift.rs`,
//!   bit [`ANOMALY_HEADING_DRIFT`]) isolates the compass. With [`DetectorConfig::cross_persist`]
//!   set, a cross-check anomaly that rose before the roll/pitch one (the position moved
//!   first) does not confirm it; if it clears within [`DetectorConfig::cross_impulse`]
//!   ticks it isolates the position sensor (a jump the vehicle did not make), and one over
//!   its threshold for `cross_persist` ticks with no position, heading or rates anomaly
//!   isolates the IMU (a slow accelerometer or gyro drift).
//!   With [`DetectorConfig::imu_confirm`] > 0 (for data with a crude torque model, such as
//!   real logs), a rates anomaly that neither roll/pitch nor the cross-check agrees with,
//!   and a heading anomaly, must last that many ticks (with the statistic at least half its
//!   threshold) before they isolate; while one waits, nothing is isolated.
//! - [`DetectorKind::Paper`]: the paper's rule (section III): any residual anomaly is an
//!   anomaly; chattering of p, q or r beyond its band (at any tick from the anomaly on)
//!   points at the IMU; no chattering within [`DetectorConfig::confirm`] ticks of the anomaly
//!   puts it on the compass if only the heading is anomalous, else on the position sensor.
//! - [`DetectorKind::ResidualOnly`]: the conventional baseline the paper argues against: the
//!   anomalous group with the largest ratio over its threshold names its own sensor (position
//!   -> position, roll/pitch and rates -> IMU, heading -> compass).
//!
//! Work per tick: the SVSF step, four group sums, the chattering dot products and, while
//! recovering, the recovery step: O(1) (the recovery's O(H) history walk once per position fix).

mod actuator;
mod build;
mod config;
mod cross;
mod detector;
mod diag;
mod drift;
#[cfg(not(imuguard_no_ins))]
mod ins;
#[cfg(imuguard_no_ins)]
#[path = "ins_off.rs"]
mod ins;
mod io;
mod motor_rules;
mod query;
mod stale;
mod stats;
mod trust;

pub use config::{DetectorConfig, DetectorKind, GuardConfig};
pub use diag::{event as diagnostics_event, health as diagnostics_health, Diagnostics, Rule};
pub use drift::LEARN_S as HEADING_DRIFT_LEARN_S;
pub use ins::{HOLD_S as INS_HOLD_S, SETTLE_S as INS_SETTLE_S};
pub use io::{
    fresh, DetectionState, FeedbackSource, Frame, Output, Sensor, ANOMALY_HEADING_DRIFT,
    ANOMALY_INS, FAULT_MOTORS, GROUPS, GROUP_CROSS, GROUP_HEADING, GROUP_POSITION, GROUP_RATES,
    GROUP_ROLL_PITCH, STALE_US,
};

use crate::recovery::{Feedback, RecoveryCore};
use actuator::{ActuatorTest, Verdict};
use cross::CrossCheck;
use detector::Detector;
use drift::HeadingDrift;
use ins::InsStep;
use stale::StaleMonitor;
use svsf_core::residual::SENSOR_GROUPS;
use svsf_core::{idx, StepReport, Svsf, NX};
use trust::Trust;

/// What the guard keeps of its [`GuardConfig`] (the estimator and the recovery keep theirs:
/// the tick is the estimator's model's, the residual window its residual's).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Settings {
    detector: DetectorConfig,
    fdi: bool,
    recover: bool,
    /// The heading test's hold ([`detector::DRIFT_HOLD_S`]) in ticks of the estimator. (In
    /// what was padding: no field of the guard moved.)
    drift_hold: u16,
}

/// The guard with a residual window capacity of `W` ticks and a recovery history of `H` ticks.
///
/// Its parts, in the order of a tick: the staleness monitor (`stale.rs`), the estimator
/// ([`Svsf`]) and its statistics, the cross-check (`cross.rs`), the detector (`detector.rs`),
/// the isolation and the feedback (the IMU's, the [`RecoveryCore`]'s or the held attitude, with
/// the ring of trusted feedback it starts from, `trust.rs`).
#[derive(Clone, Debug)]
pub struct Guard<const W: usize, const H: usize> {
    /// (Its residual's columns are the sensor groups, `GROUP_POSITION` to `GROUP_RATES`:
    /// the statistics are group sums, so its window stores a tick's group sums, 4 a tick,
    /// not the 9 states the sensors measure.)
    svsf: Svsf<W, SENSOR_GROUPS>,
    /// The recovery, flying on the estimator's model (the same vehicle and tick).
    recovery: RecoveryCore<H>,
    cfg: Settings,
    ticks: u32,
    stale: StaleMonitor,
    /// Mean squared innovation over nominal, per group.
    ratio: [f32; GROUPS],
    cross: CrossCheck,
    /// The long-window heading test and its ratio.
    heading: HeadingDrift,
    heading_drift: f32,
    /// The INS step test (`ins.rs`).
    ins: InsStep,
    detector: Detector,
    isolated: Sensor,
    /// The times of the first anomaly bit and of the isolation (us), valid where their bit
    /// ([`EVENT_DETECTION`], [`EVENT_ISOLATION`]) of `events` is set. (Not two `Option<u32>`:
    /// their tags took 8 bytes, the bits one.)
    event_us: [u32; 2],
    events: u8,
    trust: Trust,
    /// The IMU feedback's last finite attitude (3) and rates (3); once the IMU is isolated
    /// without a recovery, the held attitude in the first three (the IMU's feedback is then
    /// never formed again until a reset: one array for both, 12 B less).
    last_imu: [f32; 6],
    recovering: bool,
    actuator: ActuatorTest,
    /// The failing motor (from 1; 0 none); its efficiency is the estimator's.
    motor: u8,
    /// After an actuator isolation, the ticks left in which nothing is isolated unless the
    /// rates anomaly has cleared (its statistic settles on the corrected model); bounded, so
    /// that a lasting anomaly of another group cannot hold the sensors' tests off.
    settling: u16,
    /// After an actuator isolation, until every anomaly has cleared once: the roll/pitch and
    /// cross-check rule (the accelerometer's evidence) is not taken, since the vehicle's own
    /// reaction to the fault (a yaw it cannot hold) bends the fused attitude as an
    /// accelerometer attack would.
    disturbed: bool,
    /// The chattering signals of p, q, r and their bits, of the last tick the estimator ran
    /// (held while recovering).
    chatter: [f32; 3],
    chattering: u8,
    /// The rule of the last isolation (for [`Diagnostics`]).
    rule: Rule,
    /// The last frame's fault bits, and of the estimator's report of the last tick it ran the
    /// corrected states and the flags (for [`Diagnostics`]; it rejects nothing: the guard
    /// passes it the good channels only).
    faults: u8,
    corrected: u16,
    report_flags: u8,
    /// The last tick's time, us.
    t_us: u32,
}

/// Bit of `Guard::events`: the first anomaly bit (its time in `event_us[0]`).
const EVENT_DETECTION: u8 = 1;
/// Bit of `Guard::events`: the isolation (its time in `event_us[1]`).
const EVENT_ISOLATION: u8 = 2;

/// The guard at its default capacities (20-tick residual window, 56-entry attitude history: 112 ms at 1 kHz ticks).
pub type DefaultGuard = Guard<GUARD_WINDOW_CAPACITY, { crate::recovery::HISTORY_CAPACITY }>;

/// Residual window capacity of [`DefaultGuard`], ticks (the paper's window is 20).
pub const GUARD_WINDOW_CAPACITY: usize = 20;

impl<const W: usize, const H: usize> Guard<W, H> {
    /// Forget everything (estimator, tests, isolation, recovery): a new flight.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn reset(&mut self) {
        self.svsf.reset(&[f32::NAN; NX]);
        self.recovery.clear_history();
        self.ticks = 0;
        self.stale.reset();
        self.ratio = [0.0; GROUPS];
        self.cross.reset();
        self.heading.reset();
        self.heading_drift = 0.0;
        self.ins.reset();
        self.detector.reset();
        self.isolated = Sensor::None;
        self.event_us = [0; 2];
        self.events = 0;
        self.trust.reset();
        self.last_imu = [0.0; 6];
        self.recovering = false;
        self.actuator.reset();
        self.motor = 0;
        self.settling = 0;
        self.disturbed = false;
        self.chatter = [0.0; 3];
        self.chattering = 0;
        self.rule = Rule::None;
        self.faults = 0;
        self.corrected = 0;
        self.report_flags = 0;
        self.t_us = 0;
        self.recovery.set_motor_efficiency(None);
    }

    /// One tick.
    pub fn step(&mut self, f: &Frame) -> Output {
        let mut out = Output::default();
        self.step_into(f, &mut out);
        out
    }

    /// One tick, writing every field of `out` in place (no copy of the output).
    ///
    /// The data flow: the frame's checks and timeouts -> the estimator and its statistics ->
    /// the cross-check -> the detector (anomaly bits, isolation) -> the feedback.
    pub fn step_into(&mut self, f: &Frame, out: &mut Output) {
        // The frame's good channels: fresh and finite (the fresh non-finite ones are faults).
        out.faults = f.faults();
        let ok = f.fresh & !out.faults;
        out.stale = self.stale.update(f.t_us, ok);
        let dt = self.tick_dt(f.t_us);
        self.ticks = self.ticks.saturating_add(1);

        // The estimator and its statistics. Not while recovering: the estimator's IMU inputs
        // are then the compromised ones and the isolation is latched, so it would only produce
        // diagnostics nobody can use; the statistics hold their last values.
        if !self.recovering {
            self.estimate(f, ok, out, dt);
            // The motor commands, as the estimator found them (it clamps and holds).
            if out.report.flags & svsf_core::flags::MOTOR_CLAMPED != 0 {
                out.faults |= FAULT_MOTORS;
            }
            self.corrected = out.report.corrected;
            self.report_flags = out.report.flags;
        } else {
            out.report = StepReport::default();
        }
        // The cross-check, on each position fix (before the recovery takes the fit over).
        self.cross.heading(f, ok);
        if !self.recovering {
            if let Some(cross) =
                self.cross
                    .update(&mut self.recovery, f, ok, self.svsf.model().dt())
            {
                self.ratio[GROUP_CROSS] = cross / self.cfg.detector.nominal[GROUP_CROSS];
            }
            // The long-window heading test.
            let learning = self.ticks <= self.cfg.detector.warmup;
            let trig = self.svsf.last_trig();
            // (Once a motor is named the heading restarts at each compass sample: the vehicle
            // flies on a weak motor, its fused attitude bent by 0.01-0.04 rad for seconds
            // after the fault's anomalies have cleared (the hexa at 50 %), and that error,
            // through the body rates, reads as a heading drift. The short-window heading test
            // still sees a step. Before a motor is named: while disturbed.)
            let anchor = self.disturbed || self.motor != 0;
            if let Some(h) = self.heading.update(f, ok, trig, dt, learning, anchor) {
                self.heading_drift = h / self.cfg.detector.heading_drift_nominal;
            }
            // The INS step test (off, and free, with its thresholds off).
            if self.ins_on() {
                self.ins.update(f, ok, dt, &self.cfg.detector);
            }
        }

        // The detector. Not while recovering either: its inputs hold their values, and the
        // isolation is latched; the anomaly and chattering bits hold theirs.
        let testing = self.ticks > self.cfg.detector.warmup;
        let was_recovering = self.recovering;
        if !self.recovering {
            // (With the chattering estimator off, its state stays the zeroed one: the signals
            // are constant, and so are the bits from the first tick on. Computed once.)
            if self.svsf.chattering_enabled() || self.ticks == 1 {
                let ch4 = self.svsf.ch();
                self.chatter = [ch4[1], ch4[2], ch4[3]];
                self.chattering = self.detector.chattering(
                    &self.chatter,
                    &self.cfg.detector.chatter_band,
                    // (At most the capacity W, which the estimator checked is <= 65535.)
                    self.svsf.residual().window() as u16,
                );
            }
            if testing {
                self.detect(f, self.chattering);
            }
        }
        self.feedback(f, ok, out, self.recovering && !was_recovering, dt);

        out.state = self.detection_state();
        out.isolated = self.isolated;
        out.isolated_motor = self.motor;
        out.motor_efficiency = self.isolated_motor().map_or(1.0, |(_, e)| e);
        out.anomaly = self.anomaly();
        out.chattering = self.chattering;
        out.ratio = self.ratio;
        out.chatter = self.chatter;
        out.heading_drift = self.heading_drift;
        out.ins = self.ins.ratio();
        self.faults = out.faults;
        self.t_us = f.t_us;
    }

    /// This tick's step, s, from the frames' times: the configured tick when the frame comes
    /// one tick (in whole microseconds) after the last, and on the first tick; otherwise the
    /// time since the last frame, within a quarter and four times the configured tick (a loop
    /// that jitters or drops a cycle is predicted over the time that passed; a clock that
    /// jumps, over at most four ticks: the next measurements correct the rest).
    #[inline]
    fn tick_dt(&self, t_us: u32) -> f32 {
        let dt = self.svsf.dt();
        let gap = fmath::time::since_us(t_us, self.t_us);
        // (The configured tick in whole microseconds, rounded: computed, not kept, the
        // guard's state is at its storage's size.)
        let tick_us = (dt * 1.0e6 + 0.5) as u32;
        if gap == tick_us || self.ticks == 0 {
            dt
        } else {
            // (Compare and select, not `clamp`, whose check of its bounds is a panic path.)
            fmath::max(fmath::min(gap as f32 * 1.0e-6, 4.0 * dt), 0.25 * dt)
        }
    }

    /// Where the guard stands after its last tick (the output's and the record's `state`).
    #[inline]
    fn detection_state(&self) -> DetectionState {
        if self.ticks <= self.cfg.detector.warmup {
            DetectionState::Warmup
        } else if self.isolated != Sensor::None {
            DetectionState::Isolated
        } else if self.anomaly() != 0 {
            DetectionState::Anomaly
        } else {
            DetectionState::Nominal
        }
    }

    /// Whether the INS step test runs: either of its thresholds set.
    #[inline]
    fn ins_on(&self) -> bool {
        // (Built without it, never: no code for the check.)
        !cfg!(imuguard_no_ins) && self.cfg.detector.ins_requested()
    }

    /// The anomaly bits: the detector's and the INS step test's ([`ANOMALY_INS`]: its velocity
    /// step over its threshold at the last fix, the test's trigger).
    #[inline]
    fn anomaly(&self) -> u8 {
        self.detector.anomaly | (((self.ins.ratio()[0] > 1.0) as u8) << ANOMALY_INS)
    }

    /// The detector's tick after the warm-up: the anomaly bits, the time of the first, and
    /// (with isolation on and nothing isolated yet) the rule's isolation; an IMU isolation
    /// starts the recovery from the trusted feedback (or holds it, with recovery off).
    #[inline]
    fn detect(&mut self, f: &Frame, chattering: u8) {
        self.detector
            .update(&self.ratio, self.heading_drift, &self.cfg.detector);
        if self.anomaly() != 0 && self.events & EVENT_DETECTION == 0 {
            self.event(EVENT_DETECTION, f.t_us);
        }
        let open = matches!(self.isolated, Sensor::None | Sensor::Actuator);
        if !self.cfg.fdi || !open {
            return;
        }
        if self.settling > 0 {
            self.settling -= 1;
            if self.detector.anomaly & (1 << GROUP_RATES) != 0 {
                return;
            }
            self.settling = 0;
        }
        if self.detector.anomaly == 0 {
            self.disturbed = false;
        }
        self.detector.slow_off = self.disturbed;
        let named = self.detector.isolate(&self.cfg, &self.ratio, chattering);
        // The INS step test's verdict, after the other rules (its hold lets the fast tests
        // decide first); not in a motor fault's aftermath, nor after one was named.
        let innovation = self.cfg.detector.kind == DetectorKind::Innovation;
        let s = if named == Sensor::None && innovation && !self.disturbed && self.motor == 0 {
            self.ins.verdict()
        } else {
            named
        };
        if s == Sensor::None {
            return;
        }
        // A rates anomaly under the innovation rule: a failing motor, or the IMU? (Decided
        // within a few windows: a run the test cannot gather evidence on is the IMU's.)
        let rates = self.detector.anomaly & (1 << GROUP_RATES) != 0;
        if self.imu_waits_out_fault(s, rates) {
            return;
        }
        // After a motor was named, its held rates bit is not new evidence: only the statistic
        // over its threshold again is (a gyro attack, or the motor weaker still).
        if rates && self.disturbed && !self.rates_over() {
            return;
        }
        let deciding = self.actuator.deciding(self.cfg.detector.actuator_window);
        if s == Sensor::Imu && rates && deciding && self.actuator_testing() {
            match self.actuator.verdict(
                self.cfg.detector.actuator_window,
                self.svsf.model(),
                self.svsf.rotor(),
            ) {
                Verdict::Wait => return,
                Verdict::Imu => {}
                // The motor already named, weaker than modelled: its efficiency refined.
                Verdict::Motor(k, e) if self.motor == k as u8 + 1 => {
                    // (The verdict's loss `1 - e` is in units of the full motor, as its
                    // direction is: the motor now delivers `old - (1 - e)`.)
                    let old = self.isolated_motor().map_or(1.0, |(_, o)| o);
                    let now = (old - (1.0 - e)).clamp(0.0, 1.0);
                    self.svsf.set_motor_efficiency(k, now);
                    self.recovery.set_motor_efficiency(Some((k, now)));
                    self.settling = self.settle_ticks();
                    self.actuator.clear();
                    return;
                }
                // A second motor: not modelled (one weak motor at a time); the IMU's.
                Verdict::Motor(..) if self.motor != 0 => {}
                Verdict::Motor(k, e) => {
                    self.motor = k as u8 + 1;
                    self.svsf.set_motor_efficiency(k, e);
                    self.recovery.set_motor_efficiency(Some((k, e)));
                    self.isolated = Sensor::Actuator;
                    self.rule = Rule::Motor;
                    self.event(EVENT_ISOLATION, f.t_us);
                    self.settling = self.settle_ticks();
                    self.disturbed = true;
                    self.actuator.clear();
                    return;
                }
            }
        }
        self.isolated = s;
        self.rule = if named == Sensor::None {
            Rule::InsStep
        } else {
            self.detector.rule
        };
        self.event(EVENT_ISOLATION, f.t_us);
        if s == Sensor::Imu {
            let (att, rates) = self.trusted();
            if self.cfg.recover {
                let rotor = *self.svsf.rotor();
                self.recovery.start(f.t_us, att, rates, rotor);
                self.recovering = true;
            } else {
                let [roll, pitch, yaw] = att;
                self.last_imu[0] = roll;
                self.last_imu[1] = pitch;
                self.last_imu[2] = yaw;
            }
        }
    }

    /// The controller's feedback of this tick: the recovery's, the held attitude, or the
    /// IMU's own (then trusted for a later recovery). On the tick the recovery `started`, its
    /// feedback is the trusted attitude and rates it starts from, and its first step is the
    /// next tick's: the isolation tick already carries the estimator's and the detector's
    /// work (with the recovery's step too, it was the Cortex-M4F's worst tick, 3,160
    /// instructions against 3,000). The start's own state is a few ticks old already (the
    /// trusted sample from before the anomalous run, `trusted`); one tick more is 1 ms.
    #[inline]
    fn feedback(&mut self, f: &Frame, ok: u8, out: &mut Output, started: bool, dt: f32) {
        let pos = (ok & fresh::POSITION != 0).then_some((f.position_time_us, f.position));
        if started {
            // (The estimator ran this tick: it checked the commands.)
            out.feedback = self.recovery.feedback();
            out.source = FeedbackSource::Recovery;
        } else if self.recovering {
            let hd = (ok & fresh::HEADING != 0).then_some(f.heading);
            let model = self.svsf.model();
            let vel = (ok & fresh::VELOCITY != 0).then_some(f.velocity);
            out.feedback = self
                .recovery
                .step_fix_dt(model, &f.u_prev, f.t_us, pos, vel, hd, dt);
            // (The estimator does not run: the recovery's step checked the commands.)
            if self.recovery.commands_faulted() {
                out.faults |= FAULT_MOTORS;
            }
            out.source = FeedbackSource::Recovery;
        } else if self.isolated == Sensor::Imu {
            out.feedback = Feedback {
                attitude: [self.last_imu[0], self.last_imu[1], self.last_imu[2]],
                rates: [0.0; 3],
                valid: false,
            };
            out.source = FeedbackSource::Held;
        } else {
            out.source = FeedbackSource::Imu;
            // The IMU's own feedback, passed through; a non-finite component (a sensor fault,
            // reported in `faults`) is replaced by its last finite value, so the controller
            // never reads NaN or an infinity.
            for k in 0..3 {
                if fmath::finite(f.attitude[k]) {
                    self.last_imu[k] = f.attitude[k];
                }
                if fmath::finite(f.gyro[k]) {
                    self.last_imu[3 + k] = f.gyro[k];
                }
            }
            let l = &self.last_imu;
            out.feedback = Feedback {
                attitude: [l[0], l[1], l[2]],
                rates: [l[3], l[4], l[5]],
                // Current: neither channel stale (`out.stale`, set at the tick's start).
                valid: out.stale & (fresh::ATTITUDE | fresh::GYRO) == 0,
            };
            // (Here the IMU is not isolated: its samples are trusted.)
            if ok & fresh::ATTITUDE != 0 && ok & fresh::GYRO != 0 {
                self.trust.push(f);
            }
        }
        // (After the recovery's step: its correction of this tick counts.)
        out.recovery = self.recovery.health(f.t_us, self.recovering);
        if self.recovering {
            out.feedback.valid = out.recovery.usable;
        }
    }

    /// How long an actuator isolation waits for the rates anomaly to clear: twice its
    /// release count.
    #[inline]
    fn settle_ticks(&self) -> u16 {
        self.cfg.detector.release.saturating_mul(2)
    }

    /// The newest trusted (attitude, rates) from before the run of anomalous ticks, with a
    /// margin for the ticks the attack needed to lift the windowed statistic; with nothing
    /// trusted, the estimator's attitude and zero rates.
    fn trusted(&self) -> ([f32; 3], [f32; 3]) {
        if let Some(t) = self.trust.before(self.detector.run) {
            return t;
        }
        let x = self.svsf.x_post();
        ([x[idx::ROLL], x[idx::PITCH], x[idx::YAW]], [0.0; 3])
    }
}

#[cfg(test)]
mod tests;
