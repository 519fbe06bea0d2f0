//! The guard's settings: the detector rule and its thresholds, and the whole guard's
//! configuration with its two presets.

use crate::recovery::{RecoveryConfig, RecoveryMode};
use svsf_core::{all_positive, Error, Field, SvsfConfig};

use super::GROUPS;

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
    /// [`DetectorKind::Innovation`] on data whose torque model is crude (real logs): ticks a
    /// rates anomaly must last before it isolates the IMU on its own, when neither the
    /// roll/pitch group nor the cross-check agrees; a heading anomaly waits as long before it
    /// isolates the compass (the estimator's yaw integrates the gyro, so a gyro fault can
    /// cross the heading test first). While either waits, nothing is isolated. 0: at once
    /// (the simulator's presets).
    pub imu_confirm: u16,
    /// [`DetectorKind::Innovation`]: ticks of evidence the actuator test (`actuator.rs`)
    /// gathers before it calls a rates anomaly a failing motor rather than the IMU (the IMU
    /// is named at once when the evidence points at no motor); 0: no actuator test.
    pub actuator_window: u16,
    /// Ticks after start (or reset) before testing, while the estimator converges.
    pub warmup: u32,
    /// Nominal value of the long-window heading test's statistic (rad^2, > 0): the squared
    /// smoothed compass-minus-gyro-integrated heading (`drift.rs`).
    pub heading_drift_nominal: f32,
    /// Its threshold, as a ratio to nominal (> 0; `1e30`: off). [`DetectorKind::Innovation`]:
    /// an anomaly of this test names the compass (after the rates, position and heading
    /// groups).
    pub heading_drift_threshold: f32,
    /// [`DetectorKind::Innovation`]: ticks a cross-check anomaly must stay over its
    /// threshold, with no position, heading or rates anomaly, before it isolates the IMU: a
    /// slow accelerometer or gyro drift bends the fused attitude too slowly for the
    /// roll/pitch test; 0: off (and with it the lead and impulse rules).
    pub cross_persist: u16,
    /// [`DetectorKind::Innovation`], with `cross_persist` set: a cross-check anomaly that
    /// rose before the roll/pitch one and cleared within this many ticks isolates the
    /// position sensor (the acceleration impulse of a spoofed jump or drift onset); 0: off.
    pub cross_impulse: u16,
    /// The INS step test's steady-state Kalman gain per position fix, for its states
    /// position, velocity, acceleration error and that error's rate (1, 1/s, 1/s^2, 1/s^3;
    /// finite). From the sensor specification: `imuguard.guard.ins_filter` (`ins.rs`).
    pub ins_gain: [f32; 4],
    /// Its innovation variance, m^2 (> 0).
    pub ins_innovation_var: f32,
    /// The position fixes' interval the gain is for, s (in (0, 1]).
    pub ins_fix_dt: f32,
    /// The thresholds of its two GLRs (dimensionless, > 0; `1e30`: off): a velocity step in
    /// the position, an acceleration step in the INS. [`DetectorKind::Innovation`]: after
    /// its hold the larger names the position sensor or the IMU.
    pub ins_threshold: [f32; 2],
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
            imu_confirm: 0,
            actuator_window: 20,
            warmup: 1000,
            heading_drift_nominal: 1.0,
            heading_drift_threshold: 1.0e30,
            cross_persist: 0,
            cross_impulse: 0,
            ins_gain: [0.0; 4],
            ins_innovation_var: 1.0,
            ins_fix_dt: 0.02,
            ins_threshold: [1.0e30; 2],
        }
    }
}

impl DetectorConfig {
    /// Check every field.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn validate(&self) -> Result<(), Error> {
        all_positive(&self.nominal, Error::InvalidConfig(Field::Nominal))?;
        all_positive(&self.threshold, Error::InvalidConfig(Field::Threshold))?;
        all_positive(&self.chatter_band, Error::InvalidConfig(Field::ChatterBand))?;
        if self.persist == 0 {
            return Err(Error::InvalidConfig(Field::Persist));
        }
        if self.release == 0 {
            return Err(Error::InvalidConfig(Field::Release));
        }
        if self.confirm == 0 {
            return Err(Error::InvalidConfig(Field::Confirm));
        }
        let (nominal, threshold) = (Field::HeadingDriftNominal, Field::HeadingDriftThreshold);
        let (one, config) = (core::slice::from_ref, Error::InvalidConfig);
        all_positive(one(&self.heading_drift_nominal), config(nominal))?;
        all_positive(one(&self.heading_drift_threshold), config(threshold))?;
        // Built without the INS step test (`--cfg imuguard_no_ins`, the M4 library): it cannot
        // be turned on, and its other settings are not read (nor checked: 0.1 KB of code).
        #[cfg(imuguard_no_ins)]
        if self.ins_requested() {
            return Err(config(Field::InsThreshold));
        }
        #[cfg(not(imuguard_no_ins))]
        {
            if !fmath::all_finite(&self.ins_gain) {
                return Err(config(Field::InsGain));
            }
            all_positive(
                one(&self.ins_innovation_var),
                config(Field::InsInnovationVar),
            )?;
            if !(self.ins_fix_dt > 0.0 && self.ins_fix_dt <= 1.0) {
                return Err(config(Field::InsFixDt));
            }
            all_positive(&self.ins_threshold, config(Field::InsThreshold))?;
        }
        Ok(())
    }

    /// Whether the settings ask for the INS step test: either threshold below `1e30` (or NaN,
    /// which [`validate`](Self::validate) refuses). Compiled in every build, so the host
    /// tests pin the check the M4 build (`--cfg imuguard_no_ins`) refuses a config with.
    #[inline]
    pub fn ins_requested(&self) -> bool {
        self.ins_threshold.iter().any(|t| *t < 1.0e30 || t.is_nan())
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
