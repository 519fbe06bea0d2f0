//! What goes in and out of a tick: the [`Frame`] (with its [`fresh`] bits), the [`Output`]
//! and its codes ([`Sensor`], [`DetectionState`], [`FeedbackSource`]), the statistic groups
//! and the channels' timeouts. Units SI, world NED, body FRD, ZYX Euler angles, times in
//! wrapping `u32` microseconds; every struct is `repr(C)`, as the C ABI exports it.

use crate::recovery::{Feedback, Health};
use svsf_core::{Motors, StepReport};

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
    /// The position sensor's velocity with this fix (a GNSS receiver's Doppler velocity),
    /// measured at the fix's time. Only read with [`POSITION`].
    pub const VELOCITY: u8 = 32;
}

/// Bit of [`Output::faults`] (not a channel of the frame): a motor command of the vehicle's
/// rotors was non-finite (its rotor state was held) or outside `[0, 1]` (clamped).
pub const FAULT_MOTORS: u8 = 64;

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
    /// The position sensor's velocity, NED m/s, measured with the fix (the fresh bit
    /// `VELOCITY`, 32; zeros and the bit clear for a sensor without one). The recovery's fit
    /// then takes the acceleration from the velocities: far less noisy than the positions'
    /// on GNSS.
    pub velocity: [f32; 3],
    /// Which channels hold a new sample this tick (bits of [`fresh`]).
    pub fresh: u8,
    /// Motor commands sent last tick, normalised `[0, 1]`, PX4 order of the vehicle's layout
    /// (entries past its rotor count are ignored).
    pub u_prev: Motors,
}

impl Frame {
    /// The fresh channels holding a non-finite value (bits of [`fresh`]): sensor faults.
    #[inline]
    pub(super) fn faults(&self) -> u8 {
        // The IMU's two channels without a branch (fresh on most ticks), the others read only
        // when fresh (most ticks carry the IMU's alone).
        let nonfinite = |v: &[f32]| u8::from(!fmath::all_finite(v));
        let imu = (nonfinite(&self.gyro) * fresh::GYRO) | (nonfinite(&self.accel) * fresh::ACCEL);
        let bad = |bit: u8, v: &[f32]| {
            if self.fresh & bit != 0 && !fmath::all_finite(v) {
                bit
            } else {
                0
            }
        };
        (imu & self.fresh)
            | bad(fresh::ATTITUDE, &self.attitude)
            | bad(fresh::HEADING, core::slice::from_ref(&self.heading))
            | bad(fresh::POSITION, &self.position)
            | bad(fresh::VELOCITY, &self.velocity)
    }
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
/// The anomaly bit (in [`Output::anomaly`]) of the long-window heading test
/// ([`Output::heading_drift`]; not a group: its statistic is not an estimator residual).
pub const ANOMALY_HEADING_DRIFT: usize = 5;
/// The anomaly bit of the INS step test (its velocity step, [`Output::ins`]`[0]`, over 1;
/// `ins.rs`).
pub const ANOMALY_INS: usize = 6;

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
    /// A motor (or its propeller or ESC) delivers less thrust than commanded: an actuator
    /// fault, not a sensor attack ([`Output::isolated_motor`] names it). The controller keeps
    /// its IMU feedback; the estimator models the weak motor from then on, and the sensors
    /// are still tested (a later sensor isolation replaces this one in `isolated`).
    Actuator = 4,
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
    /// A sensor is isolated (latched until [`Guard::reset`](super::Guard::reset)).
    Isolated = 3,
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
    /// The isolated sensor (latched), or [`Sensor::Actuator`].
    pub isolated: Sensor,
    /// The failing motor, counted from 1 in PX4 order (0: none), latched.
    pub isolated_motor: u8,
    /// Its estimated efficiency, the fraction of the modelled thrust it delivers (1: none).
    pub motor_efficiency: f32,
    /// Anomaly bit per group (bit `GROUP_*`), after persistence and hysteresis.
    pub anomaly: u8,
    /// Chattering beyond its band within the last residual window, bit per axis p, q, r.
    pub chattering: u8,
    /// Channels of this frame that were non-finite (bits of [`fresh`]): sensor faults; they
    /// were treated as stale. Bit [`FAULT_MOTORS`]: a motor command non-finite or outside
    /// `[0, 1]`.
    pub faults: u8,
    /// Channels without a good sample for longer than their timeout ([`STALE_US`]; bits of
    /// [`fresh`]): a sensor that stopped (or time that jumped), reported, not acted on.
    pub stale: u8,
    /// Mean squared innovation over nominal, per group (1 on average in nominal flight).
    pub ratio: [f32; GROUPS],
    /// `CH_p, CH_q, CH_r` (eq. 6), rad/s per tick.
    pub chatter: [f32; 3],
    /// The long-window heading test's statistic over its nominal
    /// ([`DetectorConfig::heading_drift_nominal`](super::DetectorConfig)): the compass against
    /// the gyro-integrated heading (`drift.rs`).
    pub heading_drift: f32,
    /// The INS step test's GLRs over their thresholds
    /// ([`DetectorConfig::ins_threshold`](super::DetectorConfig)), the largest over its onset
    /// slots at the last position fix: a velocity step in the position, an acceleration step
    /// in the INS (0 while it settles, or off).
    pub ins: [f32; 2],
    /// The estimator's report of this tick.
    pub report: StepReport,
    /// Whether the recovery can be flown on, and why not (every tick: while the IMU is
    /// trusted it says whether the fallback would work).
    pub recovery: Health,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain form of [`Frame::faults`]: each fresh channel with a non-finite value.
    fn plain_faults(f: &Frame) -> u8 {
        let chans: [(u8, &[f32]); 6] = [
            (fresh::GYRO, &f.gyro),
            (fresh::ACCEL, &f.accel),
            (fresh::ATTITUDE, &f.attitude),
            (fresh::HEADING, core::slice::from_ref(&f.heading)),
            (fresh::POSITION, &f.position),
            (fresh::VELOCITY, &f.velocity),
        ];
        chans
            .iter()
            .filter(|(bit, v)| f.fresh & bit != 0 && v.iter().any(|x| !x.is_finite()))
            .fold(0, |a, (bit, _)| a | bit)
    }

    #[test]
    fn faults_are_the_fresh_channels_holding_a_non_finite_value() {
        // Every set of faulty channels under every fresh pattern (the unused bits too): a
        // non-finite value (NaN, +inf, -inf) at a pseudo-random place of each faulty
        // channel, large finite values elsewhere.
        let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -f32::NAN];
        let mut state = 0x2545_F491u32;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as usize
        };
        for faulty in 0..64u8 {
            for fresh_bits in 0..=255u8 {
                for _ in 0..4 {
                    let mut f = Frame {
                        fresh: fresh_bits,
                        gyro: [f32::MAX, -f32::MAX, 1e-40],
                        accel: [0.0, -0.0, 9.81],
                        attitude: [1.0, f32::MIN_POSITIVE, -3.0],
                        heading: f32::MAX,
                        position: [1e30, -1e30, 0.0],
                        velocity: [-f32::MAX, 2.0, 1e-45],
                        ..Frame::default()
                    };
                    let chans: [&mut [f32]; 6] = [
                        &mut f.gyro,
                        &mut f.accel,
                        &mut f.attitude,
                        core::slice::from_mut(&mut f.heading),
                        &mut f.position,
                        &mut f.velocity,
                    ];
                    for (c, v) in chans.into_iter().enumerate() {
                        if faulty & (1 << c) != 0 {
                            let n = v.len();
                            v[next() % n] = bad[next() % bad.len()];
                        }
                    }
                    assert_eq!(f.faults(), faulty & fresh_bits, "{f:?}");
                    assert_eq!(f.faults(), plain_faults(&f), "{f:?}");
                }
            }
        }
    }
}
