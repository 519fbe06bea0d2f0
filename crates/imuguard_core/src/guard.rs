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
//! feedback comes from [`Recovery`]: the controller does not change, only its feedback source.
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

use crate::recovery::{Feedback, Recovery, RecoveryConfig, RecoveryMode};
use svsf_core::{mask, Error, Measurement, StepReport, Svsf, SvsfConfig, VehicleParams, NX};

/// Bits of [`Frame::fresh`] and of [`Output::faults`].
pub mod fresh {
    /// A new gyro sample (every tick in a 1 kHz loop).
    pub const GYRO: u8 = 1;
    /// A new accelerometer sample.
    pub const ACCEL: u8 = 2;
    /// A new fused attitude (roll, pitch, yaw) from the flight software's attitude filter.
    pub const ATTITUDE: u8 = 4;
    /// A new compass heading.
    pub const HEADING: u8 = 8;
    /// A new position fix (with its measurement time).
    pub const POSITION: u8 = 16;
}

/// One tick's sensor frame. Units SI, world NED, body FRD, ZYX Euler angles, times in wrapping
/// `u32` microseconds.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Frame {
    /// Time of this tick, us.
    pub t_us: u32,
    /// Gyro, body FRD rad/s.
    pub gyro: [f32; 3],
    /// Accelerometer specific force, body FRD m/s^2 (checked and reported; the detectors do
    /// not use it directly: an accelerometer attack shows through the fused attitude).
    pub accel: [f32; 3],
    /// Fused attitude (roll, pitch, yaw), rad, from the flight software's attitude filter.
    pub attitude: [f32; 3],
    /// Compass heading, rad (yaw of body x from north, positive toward east).
    pub heading: f32,
    /// Position fix, NED m.
    pub position: [f32; 3],
    /// Measurement time of the position fix, us (earlier than `t_us` by the transport delay).
    pub position_time_us: u32,
    /// Which channels hold a new sample this tick (bits of [`fresh`]).
    pub fresh: u8,
    /// Motor commands sent last tick, normalised `[0, 1]`, PX4 order.
    pub u_prev: [f32; 4],
}

/// How long each channel may go without a good (fresh, finite) sample before it is reported
/// in [`Output::stale`] (within 4 ticks more), us: gyro, accelerometer, fused attitude,
/// heading, position (the bit order of [`fresh`]). Generous for logs at 50 Hz IMU and 10 Hz
/// position rates.
pub const STALE_US: [u32; 5] = [50_000, 50_000, 250_000, 500_000, 500_000];

/// Index of the position group in [`Output::ratio`] and the anomaly bits.
pub const GROUP_POSITION: usize = 0;
/// Index of the roll/pitch group.
pub const GROUP_ROLL_PITCH: usize = 1;
/// Index of the heading group.
pub const GROUP_HEADING: usize = 2;
/// Index of the rates group.
pub const GROUP_RATES: usize = 3;
/// Index of the attitude cross-check: the fused roll/pitch against the attitude recovered
/// from the position fit and the heading (independent of the IMU).
pub const GROUP_CROSS: usize = 4;
/// Number of groups.
pub const GROUPS: usize = 5;
/// Smoothing of the cross-check's squared attitude difference, per position fix (an
/// exponential average over about 5 fixes, 100 ms at 50 Hz).
const CROSS_ALPHA: f32 = 0.2;

/// The isolated sensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Sensor {
    /// None isolated.
    #[default]
    None = 0,
    /// The IMU (gyro, accelerometer and the attitude fused from them).
    Imu = 1,
    /// The position sensor.
    Position = 2,
    /// The compass.
    Compass = 3,
}

/// Where the guard stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum DetectionState {
    /// The estimator is converging; no tests yet.
    #[default]
    Warmup = 0,
    /// All tests pass.
    Nominal = 1,
    /// An anomaly is raised but not (yet) isolated to a sensor.
    Anomaly = 2,
    /// A sensor is isolated (latched until [`Guard::reset`]).
    Isolated = 3,
}

/// Which rule turns the statistics into an isolation (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum DetectorKind {
    /// Per-sensor innovation tests (ours; the default).
    #[default]
    Innovation = 0,
    /// The paper's residual + chattering rule.
    Paper = 1,
    /// Residuals alone, each naming its own sensor (the conventional baseline).
    ResidualOnly = 2,
}

/// Detector settings. Thresholds come from a calibration on nominal flight (see
/// docs/fdi.md), not from hand tuning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorConfig {
    /// The rule.
    pub kind: DetectorKind,
    /// Nominal mean squared innovation per group (m^2, rad^2, rad^2, (rad/s)^2, and rad^2
    /// for the cross-check).
    pub nominal: [f32; GROUPS],
    /// Ratio threshold per group (dimensionless, > 0).
    pub threshold: [f32; GROUPS],
    /// Chattering band of `CH_p, CH_q, CH_r` (rad/s per tick, > 0).
    pub chatter_band: [f32; 3],
    /// Consecutive ticks over threshold that raise an anomaly bit (>= 1).
    pub persist: u16,
    /// Consecutive ticks below half the threshold that clear it (>= 1).
    pub release: u16,
    /// Decision time, ticks (>= 1). [`DetectorKind::Innovation`]: how long a roll/pitch-only
    /// anomaly must last to isolate the IMU. [`DetectorKind::Paper`]: how long the chattering
    /// is watched after a residual anomaly before it is put on the position sensor or compass.
    pub confirm: u16,
    /// Ticks after start (or reset) before testing, while the estimator converges.
    pub warmup: u32,
}

impl Default for DetectorConfig {
    /// The thresholds calibrated for the `paper` vehicle preset at its default sensor noise
    /// (see docs/fdi.md and `imuguard calibrate`); other vehicles need their own.
    fn default() -> Self {
        DetectorConfig {
            kind: DetectorKind::Innovation,
            nominal: [1.0; GROUPS],
            threshold: [1.0e30; GROUPS],
            chatter_band: [1.0e30; 3],
            persist: 3,
            release: 200,
            confirm: 50,
            warmup: 1000,
        }
    }
}

impl DetectorConfig {
    /// Check every field.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn validate(&self) -> Result<(), Error> {
        let pos = |v: &f32| v.is_finite() && *v > 0.0;
        if !self.nominal.iter().all(pos) {
            return Err(Error::InvalidConfig("nominal"));
        }
        if !self.threshold.iter().all(pos) {
            return Err(Error::InvalidConfig("threshold"));
        }
        if !self.chatter_band.iter().all(pos) {
            return Err(Error::InvalidConfig("chatter_band"));
        }
        if self.persist == 0 {
            return Err(Error::InvalidConfig("persist"));
        }
        if self.release == 0 {
            return Err(Error::InvalidConfig("release"));
        }
        if self.confirm == 0 {
            return Err(Error::InvalidConfig("confirm"));
        }
        Ok(())
    }
}

/// Everything the guard needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardConfig {
    /// The estimator.
    pub svsf: SvsfConfig,
    /// The detector.
    pub detector: DetectorConfig,
    /// The recovery.
    pub recovery: RecoveryConfig,
    /// The recovery's mode.
    pub recovery_mode: RecoveryMode,
    /// Isolate sensors (false: monitor only, statistics still computed).
    pub fdi: bool,
    /// On IMU isolation, take the feedback from the recovery (false: keep the IMU's).
    pub recover: bool,
}

impl GuardConfig {
    /// The paper's guard: its SVSF (with the chattering estimator), its detector rule and its
    /// plain recovery, at `dt` s, with the given calibrated detector thresholds.
    pub fn paper(dt: f32, detector: DetectorConfig) -> Self {
        GuardConfig {
            svsf: SvsfConfig::paper(dt),
            detector: DetectorConfig {
                kind: DetectorKind::Paper,
                ..detector
            },
            recovery: RecoveryConfig {
                dt,
                ..RecoveryConfig::default()
            },
            recovery_mode: RecoveryMode::Paper,
            fdi: true,
            recover: true,
        }
    }

    /// Ours: the paper's SVSF, the innovation detector and the observer recovery. The
    /// chattering estimator is off (this detector does not read it; set
    /// `svsf.chattering.enabled` for the diagnostics).
    pub fn improved(dt: f32, detector: DetectorConfig) -> Self {
        let mut svsf = SvsfConfig::paper(dt);
        svsf.chattering.enabled = false;
        GuardConfig {
            svsf,
            detector: DetectorConfig {
                kind: DetectorKind::Innovation,
                ..detector
            },
            recovery: RecoveryConfig {
                dt,
                ..RecoveryConfig::default()
            },
            recovery_mode: RecoveryMode::Observer,
            fdi: true,
            recover: true,
        }
    }
}

/// Where the controller's feedback comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum FeedbackSource {
    /// The frame's fused attitude and gyro rates.
    #[default]
    Imu = 0,
    /// The recovery (position + compass).
    Recovery = 1,
    /// Nothing: the IMU is isolated and recovery is off. The feedback holds the last trusted
    /// attitude with zero rates and is flagged invalid (what a controller left without
    /// attitude sensing has; the paper's "isolated without FR" case).
    Held = 2,
}

/// What one step returns.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Output {
    /// The attitude and rate feedback the controller should use now.
    pub feedback: Feedback,
    /// Where it comes from.
    pub source: FeedbackSource,
    /// The detection state.
    pub state: DetectionState,
    /// The isolated sensor (latched).
    pub isolated: Sensor,
    /// Anomaly bit per group (bit `GROUP_*`), after persistence and hysteresis.
    pub anomaly: u8,
    /// Chattering beyond its band within the last residual window, bit per axis p, q, r.
    pub chattering: u8,
    /// Channels of this frame that were non-finite (bits of [`fresh`]): sensor faults; they
    /// were treated as stale.
    pub faults: u8,
    /// Channels without a good sample for longer than their timeout ([`STALE_US`]; bits of
    /// [`fresh`]): a sensor that stopped (or time that jumped), reported, not acted on.
    pub stale: u8,
    /// Mean squared innovation over nominal, per group (1 on average in nominal flight).
    pub ratio: [f32; GROUPS],
    /// `CH_p, CH_q, CH_r` (eq. 6), rad/s per tick.
    pub chatter: [f32; 3],
    /// The estimator's report of this tick.
    pub report: StepReport,
}

/// Depth of the ring of trusted IMU feedback (the recovery starts from the entry before the
/// anomaly run that led to the isolation).
const TRUST: usize = 8;
const TRUST_MARGIN: usize = 4;

/// What the guard keeps of its [`GuardConfig`] (the estimator and the recovery keep theirs).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Settings {
    detector: DetectorConfig,
    window: u16,
    fdi: bool,
    recover: bool,
}

/// The guard with a residual window capacity of `W` ticks and a recovery history of `H` ticks.
#[derive(Clone, Debug)]
pub struct Guard<const W: usize, const H: usize> {
    svsf: Svsf<W>,
    recovery: Recovery<H>,
    cfg: Settings,
    ticks: u32,
    /// Time of each channel's last good sample, us (bit order of [`fresh`]), as of its last
    /// check; good samples since then (bits), the stale bits, the channel checked next.
    last_good_us: [u32; 5],
    seen: u8,
    stale: u8,
    stale_next: u8,
    over: [u16; GROUPS],
    under: [u16; GROUPS],
    anomaly: u8,
    deciding: u16,
    chatter_age: [u16; 3],
    ratio: [f32; GROUPS],
    isolated: Sensor,
    first_detection_us: Option<u32>,
    isolation_us: Option<u32>,
    run: u16,
    trust: [[f32; 6]; TRUST],
    /// The IMU feedback's last finite attitude (3) and rates (3).
    last_imu: [f32; 6],
    trust_head: usize,
    trust_len: usize,
    recovering: bool,
    held: [f32; 3],
    cross: f32,
    cross_seen: bool,
    cross_stage: CrossStage,
    heading: Option<f32>,
}

/// Where the cross-check of the last position fix stands.
#[derive(Clone, Copy, Debug, PartialEq)]
enum CrossStage {
    Idle,
    Fit,
    Compare(u32, [f32; 3]),
}

/// The guard at its default capacities (20-tick residual window, 56-entry attitude history: 112 ms at 1 kHz ticks).
pub type DefaultGuard = Guard<GUARD_WINDOW_CAPACITY, 56>;

/// Residual window capacity of [`DefaultGuard`], ticks (the paper's window is 20).
pub const GUARD_WINDOW_CAPACITY: usize = 20;

impl<const W: usize, const H: usize> Guard<W, H> {
    /// A guard for the vehicle `params`, or the error naming the bad field.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn new(params: VehicleParams, cfg: GuardConfig) -> Result<Self, Error> {
        cfg.detector.validate()?;
        let mut cfg = cfg;
        // The paper's rule reads the chattering: it is computed whatever the setting says.
        if cfg.detector.kind == DetectorKind::Paper {
            cfg.svsf.chattering.enabled = true;
        }
        if cfg.svsf.dt != cfg.recovery.dt {
            return Err(Error::InvalidConfig(
                "recovery dt differs from the estimator's",
            ));
        }
        let svsf = Svsf::new(params, cfg.svsf)?;
        let recovery = Recovery::new(params, cfg.recovery, cfg.recovery_mode)?;
        Ok(Guard {
            svsf,
            recovery,
            cfg: Settings {
                detector: cfg.detector,
                window: cfg.svsf.residual_window.min(u16::MAX as usize) as u16,
                fdi: cfg.fdi,
                recover: cfg.recover,
            },
            ticks: 0,
            last_good_us: [0; 5],
            seen: 0,
            stale: 0,
            stale_next: 0,
            over: [0; GROUPS],
            under: [0; GROUPS],
            anomaly: 0,
            deciding: 0,
            chatter_age: [u16::MAX; 3],
            ratio: [0.0; GROUPS],
            isolated: Sensor::None,
            first_detection_us: None,
            isolation_us: None,
            run: 0,
            trust: [[0.0; 6]; TRUST],
            last_imu: [0.0; 6],
            trust_head: 0,
            trust_len: 0,
            recovering: false,
            held: [0.0; 3],
            cross: 0.0,
            cross_seen: false,
            cross_stage: CrossStage::Idle,
            heading: None,
        })
    }

    /// Forget everything (estimator, tests, isolation, recovery): a new flight.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn reset(&mut self) {
        self.svsf.reset(&[f32::NAN; NX]);
        self.ticks = 0;
        self.over = [0; GROUPS];
        self.under = [0; GROUPS];
        self.anomaly = 0;
        self.deciding = 0;
        self.chatter_age = [u16::MAX; 3];
        self.ratio = [0.0; GROUPS];
        self.isolated = Sensor::None;
        self.first_detection_us = None;
        self.isolation_us = None;
        self.run = 0;
        self.trust_len = 0;
        self.last_imu = [0.0; 6];
        self.trust_head = 0;
        self.recovering = false;
        self.held = [0.0; 3];
        self.recovery.clear_history();
        self.cross = 0.0;
        self.cross_seen = false;
        self.cross_stage = CrossStage::Idle;
        self.heading = None;
    }

    /// One tick.
    pub fn step(&mut self, f: &Frame) -> Output {
        let mut out = Output::default();
        self.step_into(f, &mut out);
        out
    }

    /// One tick, writing every field of `out` in place (no copy of the output).
    pub fn step_into(&mut self, f: &Frame, out: &mut Output) {
        let fin3 = |v: &[f32; 3]| fmath::all_finite(v);
        let mut ok = f.fresh;
        let bad = |bit: u8, good: bool| if good { 0 } else { bit };
        let faults = (bad(fresh::GYRO, fin3(&f.gyro))
            | bad(fresh::ACCEL, fin3(&f.accel))
            | bad(fresh::ATTITUDE, fin3(&f.attitude))
            | bad(fresh::HEADING, fmath::finite(f.heading))
            | bad(fresh::POSITION, fin3(&f.position)))
            & f.fresh;
        ok &= !faults;
        out.faults = faults;

        // Timeouts: a channel is stale when its last good sample is older than its limit
        // (wrapping microseconds; a jump back in time reads as very old). One channel is
        // checked per tick, in turn: the good samples since its last check move its time on.
        // A stop is reported a few ticks after its timeout (at most 4, and one more for each
        // position fix in between), for a fifth of the work.
        if self.ticks == 0 {
            self.last_good_us = [f.t_us; 5];
            self.seen = 0;
            self.stale = 0;
            self.stale_next = 0;
        }
        self.seen |= ok;
        // Not on a position fix's tick, the heaviest one (the estimator's correction).
        if ok & fresh::POSITION == 0 {
            let i = self.stale_next as usize;
            let bit = 1u8 << (i & 7);
            if let (Some(last), Some(limit)) = (self.last_good_us.get_mut(i), STALE_US.get(i)) {
                if self.seen & bit != 0 {
                    *last = f.t_us;
                    self.seen &= !bit;
                }
                let over = f.t_us.wrapping_sub(*last) > *limit;
                self.stale = (self.stale & !bit) | ((over as u8) << (i & 7));
            }
            self.stale_next = if i >= 4 { 0 } else { i as u8 + 1 };
        }
        out.stale = self.stale;

        self.ticks = self.ticks.saturating_add(1);
        // The estimator and its statistics. Not while recovering: the estimator's IMU inputs
        // are then the compromised ones and the isolation is latched, so it would only produce
        // diagnostics nobody can use; the statistics hold their last values.
        if !self.recovering {
            self.estimate(f, ok, out);
        } else {
            out.report = StepReport::default();
        }
        // The cross-check, on each position fix (before the recovery takes the fit over).
        if ok & fresh::HEADING != 0 {
            self.heading = Some(f.heading);
        }
        if !self.recovering {
            if ok & fresh::ATTITUDE != 0 {
                self.recovery.record(f.t_us, [f.attitude[0], f.attitude[1]]);
            }
            // Spread over the two ticks after the fix (the fix's own tick carries the
            // estimator's position correction and, at 100 Hz, the compass): the fit on the
            // first, the thrust attitude and the comparison on the second.
            match self.cross_stage {
                CrossStage::Fit => {
                    self.cross_stage = match self.recovery.fit_thrust() {
                        Some((t_ref, thrust)) => CrossStage::Compare(t_ref, thrust),
                        None => CrossStage::Idle,
                    };
                }
                CrossStage::Compare(t_ref, thrust) => {
                    self.cross_stage = CrossStage::Idle;
                    self.cross_check(t_ref, thrust, f.attitude[2]);
                }
                CrossStage::Idle => {}
            }
            if ok & fresh::POSITION != 0 && self.recovery.feed((f.position_time_us, f.position)) {
                self.cross_stage = CrossStage::Fit;
            }
        }

        let ch4 = self.svsf.ch();
        let chatter = [ch4[1], ch4[2], ch4[3]];
        let window = self.cfg.window;
        let mut chattering = 0u8;
        let bands = self.cfg.detector.chatter_band;
        for (i, (age, (c, band))) in self
            .chatter_age
            .iter_mut()
            .zip(chatter.iter().zip(bands.iter()))
            .enumerate()
        {
            *age = if c.abs() > *band {
                0
            } else {
                age.saturating_add(1)
            };
            if *age < window {
                chattering |= 1 << i;
            }
        }

        let testing = self.ticks > self.cfg.detector.warmup;
        if testing {
            self.update_anomaly();
            if self.anomaly != 0 && self.first_detection_us.is_none() {
                self.first_detection_us = Some(f.t_us);
            }
            if self.cfg.fdi && self.isolated == Sensor::None {
                let s = self.isolate(chattering);
                if s != Sensor::None {
                    self.isolated = s;
                    self.isolation_us = Some(f.t_us);
                    if s == Sensor::Imu {
                        let (att, rates) = self.trusted();
                        if self.cfg.recover {
                            let rotor = *self.svsf.rotor();
                            self.recovery.start(f.t_us, att, rates, rotor);
                            self.recovering = true;
                        } else {
                            self.held = att;
                        }
                    }
                }
            }
        }

        // Feedback.
        let pos = (ok & fresh::POSITION != 0).then_some((f.position_time_us, f.position));
        if self.recovering {
            let hd = (ok & fresh::HEADING != 0).then_some(f.heading);
            out.feedback = self.recovery.step(&f.u_prev, f.t_us, pos, hd);
            out.source = FeedbackSource::Recovery;
        } else if self.isolated == Sensor::Imu {
            out.feedback = Feedback {
                attitude: self.held,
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
                valid: ok & (fresh::ATTITUDE | fresh::GYRO) != 0,
            };
            // (Here the IMU is not isolated: its samples are trusted.)
            if ok & fresh::ATTITUDE != 0 && ok & fresh::GYRO != 0 {
                self.push_trust(f);
            }
        }

        out.state = if !testing {
            DetectionState::Warmup
        } else if self.isolated != Sensor::None {
            DetectionState::Isolated
        } else if self.anomaly != 0 {
            DetectionState::Anomaly
        } else {
            DetectionState::Nominal
        };
        out.isolated = self.isolated;
        out.anomaly = self.anomaly;
        out.chattering = chattering;
        out.ratio = self.ratio;
        out.chatter = chatter;
    }

    /// The estimator step and the per-group statistics of one tick.
    fn estimate(&mut self, f: &Frame, ok: u8, out: &mut Output) {
        // The estimator.
        let mut m = Measurement::default();
        if ok & fresh::POSITION != 0 {
            m.z[0..3].copy_from_slice(&f.position);
            m.fresh |= mask::POSITION;
        }
        if ok & fresh::ATTITUDE != 0 {
            m.z[6] = f.attitude[0];
            m.z[7] = f.attitude[1];
            m.fresh |= mask::ROLL_PITCH;
        }
        if ok & fresh::HEADING != 0 {
            m.z[8] = f.heading;
            m.fresh |= mask::YAW;
        }
        if ok & fresh::GYRO != 0 {
            m.z[9..12].copy_from_slice(&f.gyro);
            m.fresh |= mask::RATES;
        }
        out.report = self.svsf.step(&f.u_prev, &m);

        // Statistics: per group, the windowed squared innovations per measured tick, over the
        // nominal (written out per group: constant indices, no bounds checks).
        let sums = self.svsf.residual().sums();
        let counts = self.svsf.residual().counts();
        let group = [
            (
                sums[0] + sums[1] + sums[2],
                counts[0] as u32 + counts[1] as u32 + counts[2] as u32,
            ),
            (sums[6] + sums[7], counts[6] as u32 + counts[7] as u32),
            (sums[8], counts[8] as u32),
            (
                sums[9] + sums[10] + sums[11],
                counts[9] as u32 + counts[10] as u32 + counts[11] as u32,
            ),
        ];
        for (g, (s, c)) in group.iter().enumerate() {
            if *c > 0 {
                let r = s / (*c as f32 * self.cfg.detector.nominal[g]);
                // (NaN cannot come out of the residual's sums; keep the ratio finite anyway.)
                self.ratio[g] = if fmath::finite(r) { r } else { 1.0e30 };
            }
        }
    }

    fn update_anomaly(&mut self) {
        let d = &self.cfg.detector;
        let mut any_over = false;
        for g in 0..GROUPS {
            let r = self.ratio[g];
            let bit = 1u8 << g;
            if r > d.threshold[g] {
                any_over = true;
                self.over[g] = self.over[g].saturating_add(1);
                self.under[g] = 0;
                if self.over[g] >= d.persist {
                    self.anomaly |= bit;
                }
            } else {
                self.over[g] = 0;
                if r < 0.5 * d.threshold[g] {
                    self.under[g] = self.under[g].saturating_add(1);
                    if self.under[g] >= d.release {
                        self.anomaly &= !bit;
                    }
                } else {
                    self.under[g] = 0;
                }
            }
        }
        // Ticks since the current run of over-threshold ticks began (for the trusted start).
        self.run = if any_over || self.anomaly != 0 {
            self.run.saturating_add(1)
        } else {
            0
        };
    }

    fn isolate(&mut self, chattering: u8) -> Sensor {
        let a = match self.cfg.detector.kind {
            DetectorKind::Innovation => self.anomaly,
            // The baselines read the estimator's residuals only.
            _ => self.anomaly & !(1 << GROUP_CROSS),
        };
        if a == 0 {
            self.deciding = 0;
            return Sensor::None;
        }
        let has = |g: usize| a & (1 << g) != 0;
        match self.cfg.detector.kind {
            DetectorKind::Innovation => {
                if has(GROUP_RATES) {
                    Sensor::Imu
                } else if has(GROUP_POSITION) {
                    Sensor::Position
                } else if has(GROUP_HEADING) {
                    Sensor::Compass
                } else if has(GROUP_ROLL_PITCH) && has(GROUP_CROSS) {
                    self.deciding = self.deciding.saturating_add(1);
                    if self.deciding >= self.cfg.detector.confirm {
                        Sensor::Imu
                    } else {
                        Sensor::None
                    }
                } else {
                    self.deciding = 0;
                    Sensor::None
                }
            }
            DetectorKind::Paper => {
                // Chattering develops after the residual has jumped: watch it for `confirm`
                // ticks from the anomaly on before deciding (IMU as soon as it shows).
                self.deciding = self.deciding.saturating_add(1);
                if chattering != 0 {
                    Sensor::Imu
                } else if self.deciding < self.cfg.detector.confirm {
                    Sensor::None
                } else if has(GROUP_HEADING) && !has(GROUP_POSITION) {
                    Sensor::Compass
                } else {
                    Sensor::Position
                }
            }
            DetectorKind::ResidualOnly => {
                let mut best = (0.0f32, Sensor::None);
                for g in 0..GROUP_CROSS {
                    if !has(g) {
                        continue;
                    }
                    let score = self.ratio[g] / self.cfg.detector.threshold[g];
                    let s = match g {
                        GROUP_POSITION => Sensor::Position,
                        GROUP_HEADING => Sensor::Compass,
                        _ => Sensor::Imu,
                    };
                    if best.1 == Sensor::None || score > best.0 {
                        best = (score, s);
                    }
                }
                best.1
            }
        }
    }

    fn push_trust(&mut self, f: &Frame) {
        if let Some(slot) = self.trust.get_mut(self.trust_head) {
            *slot = [
                f.attitude[0],
                f.attitude[1],
                f.attitude[2],
                f.gyro[0],
                f.gyro[1],
                f.gyro[2],
            ];
        }
        self.trust_head = (self.trust_head + 1) % TRUST;
        self.trust_len = (self.trust_len + 1).min(TRUST);
    }

    fn cross_check(&mut self, t_ref: u32, thrust: [f32; 3], fused_yaw: f32) {
        let yaw = self.heading.unwrap_or(fused_yaw);
        let Some((roll, pitch)) = self.recovery.thrust_attitude(thrust, yaw) else {
            return;
        };
        // The fused attitude at t_ref (the recovery's history holds it while it is idle).
        let Some(a) = self.recovery.attitude_at(t_ref) else {
            return;
        };
        let (dr, dp) = (roll - a[0], pitch - a[1]);
        let e2 = (dr * dr + dp * dp).min(1.0e6);
        if e2.is_finite() {
            self.cross = if self.cross_seen {
                self.cross + CROSS_ALPHA * (e2 - self.cross)
            } else {
                e2
            };
            self.cross_seen = true;
            self.ratio[GROUP_CROSS] = self.cross / self.cfg.detector.nominal[GROUP_CROSS];
        }
    }

    /// The newest trusted (attitude, rates) from before the run of anomalous ticks, with a
    /// margin for the ticks the attack needed to lift the windowed statistic.
    fn trusted(&self) -> ([f32; 3], [f32; 3]) {
        let back = (self.run as usize + 1 + TRUST_MARGIN).min(self.trust_len);
        if back > 0 {
            let idx = (self.trust_head + TRUST - back) % TRUST;
            if let Some(e) = self.trust.get(idx) {
                return ([e[0], e[1], e[2]], [e[3], e[4], e[5]]);
            }
        }
        // No trusted sample at all: the estimator's attitude.
        let x = self.svsf.x_post();
        ([x[6], x[7], x[8]], [0.0; 3])
    }

    /// Time of the first anomaly bit, us.
    pub fn first_detection_us(&self) -> Option<u32> {
        self.first_detection_us
    }

    /// Time of the isolation, us.
    pub fn isolation_us(&self) -> Option<u32> {
        self.isolation_us
    }

    /// The isolated sensor.
    pub fn isolated(&self) -> Sensor {
        self.isolated
    }

    /// The estimator.
    pub fn svsf(&self) -> &Svsf<W> {
        &self.svsf
    }

    /// The recovery.
    pub fn recovery(&self) -> &Recovery<H> {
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

#[cfg(test)]
#[path = "guard_tests.rs"]
mod tests;
