//! Flight recovery with the IMU isolated: attitude and rate feedback for the unchanged
//! controller from the position fixes and the compass alone (paper section IV).
//!
//! Both modes take the attitude recovered from the position fit and the heading through
//! [`attitude_recover::AttitudeRecovery`] (fit -> thrust direction -> roll and pitch), with the
//! body drag the paper neglects in the thrust direction (`a - g + (c/m) v`):
//!
//! - [`RecoveryMode::Paper`] (`paper.rs`): the paper's plain recovery. Roll and pitch come
//!   from the thrust direction (eq. 7-9) of each fitted position acceleration, yaw from the
//!   compass; the controller gets them as they arrive (50 Hz, delayed), with rates from
//!   differencing consecutive values (the paper does not say how the rate feedback is formed;
//!   this is our reading).
//! - [`RecoveryMode::Observer`] (`observer.rs`): ours. The attitude and rates are propagated
//!   at the tick rate with the rigid-body model driven by the known motor commands (through
//!   the motor lag), and corrected by each recovered attitude against the model's attitude
//!   *at the time the fitted acceleration refers to* (transport delay and fit lag
//!   compensated). The correction `e` is applied as if at that time and carried forward,
//!   which is exact for the angle-rate-bias error dynamics: angle
//!   `+ (l1 + l2 s + l3 s^2 / 2) e`, rate `+ (l2 + l3 s) e`, torque bias `+ l3 e`, `s` the
//!   time since the reference. The stored history gets the same shift when it is read (the
//!   last 8 corrections are remembered). Yaw and yaw rate are corrected by the compass.
//!
//! Shared (this file and `history.rs`): the settings, the position fit, the attitude history
//! and its corrections, the one step that calls the mode.
//!
//! Work: O(1) per tick; per position fix O(log H) for the history search plus O(8) for the
//! corrections it is read with. Bounded.

mod health;
mod history;
mod observer;
mod paper;
mod standalone;

pub use attitude_recover::AccelFitConfig as FitConfig;
pub use health::{why, Health, MAX_CORRECTION_AGE_US};
pub use history::HISTORY_SPACING_US;
pub use standalone::Recovery;

/// The attitude (roll, pitch, yaw, rad) and rates (p, q, r, rad/s) the recovery forms: the
/// model state's slots from [`svsf_core::idx::ROLL`] on, indexed by [`at`].
pub(crate) type Attitude = [f32; 6];

/// Indices of [`Attitude`].
pub(crate) mod at {
    /// Roll.
    pub const ROLL: usize = 0;
    /// Pitch.
    pub const PITCH: usize = 1;
    /// Yaw.
    pub const YAW: usize = 2;
    /// Body rate p; q and r follow.
    pub const P: usize = 3;
    /// Body rate q.
    pub const Q: usize = 4;
    /// Body rate r.
    pub const R: usize = 5;
}

use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use attitude_recover::{AccelFitConfig, AttitudeRecovery, AttitudeRecoveryConfig};
use fmath::time::since_us;
use health::Attempts;
use history::History;
use observer::Observer;
use paper::Paper;
use svsf_core::{all_non_negative, Error, Field, Model, Motors, VehicleParams, MAX_ROTORS};

/// How the feedback is formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum RecoveryMode {
    /// The paper's plain recovery (see the module docs).
    Paper = 0,
    /// The delay-compensated model observer (see the module docs).
    Observer = 1,
}

/// Settings of [`Recovery`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecoveryConfig {
    /// Tick, s.
    pub dt: f32,
    /// Observer gains per recovered attitude: angle (1), rate (1/s), torque bias (1/s^2).
    pub gains: [f32; 3],
    /// Compass gains per heading sample: yaw angle (1), yaw rate (1/s).
    pub yaw_gains: [f32; 2],
    /// Position fit.
    pub fit: AccelFitConfig,
    /// Below this specific force (m/s^2) the recovered attitude is not used.
    pub min_specific_force: f32,
    /// Least spacing of the attitude history's entries, us: the history's `H` entries must
    /// span the fit's lag plus the position's transport delay ([`HISTORY_SPACING_US`] for
    /// 50 Hz motion capture; about 9 ms for 10 Hz GNSS with 150 ms of delay). At least 1.
    pub history_spacing_us: u32,
}

impl Default for RecoveryConfig {
    /// 1 kHz; gains 0.1, 1.0 /s, 2.0 /s^2 (chosen in closed-loop simulation of the paper
    /// vehicle: stable with margin, see docs/recovery.md); compass 0.2, 1.0 /s; 7-sample fit.
    fn default() -> Self {
        RecoveryConfig {
            dt: 1.0e-3,
            gains: [0.1, 1.0, 2.0],
            yaw_gains: [0.2, 1.0],
            fit: AccelFitConfig::default(),
            min_specific_force: 2.0,
            history_spacing_us: HISTORY_SPACING_US,
        }
    }
}

/// What the controller gets.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Feedback {
    /// Roll, pitch, yaw, rad.
    pub attitude: [f32; 3],
    /// Body rates p, q, r, rad/s.
    pub rates: [f32; 3],
    /// The feedback may be flown on now. From the IMU: its attitude and gyro are current (no
    /// channel stale). From the recovery: it is usable ([`Health::usable`]: corrected since it
    /// started, the last aligned fit at most [`MAX_CORRECTION_AGE_US`] old). Held: never.
    pub valid: bool,
}

/// A [`Recovery`] without its model: the guard's, which flies on the estimator's model (the
/// same vehicle and tick; [`RecoveryCore::step`] borrows it). Built by the guard; a
/// stand-alone recovery is a [`Recovery`].
#[derive(Clone, Debug)]
pub struct RecoveryCore<const H: usize> {
    /// Of the settings, the observer's gains per recovered attitude and per compass sample
    /// ([`RecoveryConfig::gains`], [`RecoveryConfig::yaw_gains`]; the tick is the model's,
    /// the fit and the least specific force the pipeline's).
    gains: [f32; 3],
    yaw_gains: [f32; 2],
    /// The mode, with its own state.
    mode: Mode,
    /// The feedback's attitude (both modes) and rates (observer), see [`at`].
    x: Attitude,
    rotor: Motors,
    // A motor known to be weak: (index, sqrt of its efficiency), applied to its command (the
    // motor lag is linear, so its rotor state scales alike).
    weak: Option<(u8, f32)>,
    history: History<H>,
    /// A position fix arrived last tick: correct on this one.
    pending: bool,
    /// The last step's motor commands had an entry non-finite or outside `[0, 1]`.
    commands_faulted: bool,
    /// Fit -> thrust direction (with drag) -> roll and pitch.
    pipeline: AttitudeRecovery<16>,
    /// Corrected since it started.
    valid: bool,
    /// The attempts to align a fit with the history (idle and active).
    attempts: Attempts,
}

/// The mode of a [`RecoveryCore`] and that mode's own state (the other mode's is never
/// read; one enum, not both states).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    Paper(Paper),
    Observer(Observer),
}

impl<const H: usize> RecoveryCore<H> {
    /// The recovery of [`Recovery::new`] without its model: `params` must be those a
    /// [`Model`] was built from (validated) at the tick `cfg.dt`, and [`RecoveryCore::step`]
    /// is then given that model.
    pub(crate) fn new(
        params: VehicleParams,
        cfg: RecoveryConfig,
        mode: RecoveryMode,
    ) -> Result<Self, Error> {
        let mut slot = MaybeUninit::uninit();
        Self::init_at(&mut slot, &params, &cfg, mode)?;
        // SAFETY: `init_at` returned Ok: it wrote every field.
        #[allow(unsafe_code)]
        Ok(unsafe { slot.assume_init() })
    }

    /// Check the settings [`RecoveryCore::init_at`] would be given (what it checks, nothing
    /// built).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub(crate) fn validate(params: &VehicleParams, cfg: &RecoveryConfig) -> Result<(), Error> {
        if H < 2 {
            return Err(Error::InvalidConfig(Field::HistoryCapacity));
        }
        all_non_negative(&cfg.gains, Error::InvalidConfig(Field::Gains))?;
        all_non_negative(&cfg.yaw_gains, Error::InvalidConfig(Field::Gains))?;
        if !(cfg.min_specific_force.is_finite() && cfg.min_specific_force >= 0.0) {
            return Err(Error::InvalidConfig(Field::MinSpecificForce));
        }
        if cfg.history_spacing_us == 0 {
            return Err(Error::InvalidConfig(Field::HistoryCapacity));
        }
        // (The gravity is the validated vehicle's: what is left to fail is the fit.)
        AttitudeRecovery::<16>::check(&AttitudeRecoveryConfig {
            fit: cfg.fit,
            gravity: params.gravity,
            min_specific_force: cfg.min_specific_force,
        })
        .map_err(|_| Error::InvalidConfig(Field::Fit))
    }

    /// [`RecoveryCore::new`] written into `slot` in place: no copy of the recovery (its
    /// history is most of it) on the stack. On an error `slot` is left as it was.
    #[cfg_attr(
        all(target_os = "none", imuguard_size_setup),
        optimize(size),
        inline(never)
    )] // set-up, not the 1 kHz path
    #[allow(unsafe_code)]
    pub(crate) fn init_at<'a>(
        slot: &'a mut MaybeUninit<Self>,
        params: &VehicleParams,
        cfg: &RecoveryConfig,
        mode: RecoveryMode,
    ) -> Result<&'a mut Self, Error> {
        Self::validate(params, cfg)?;
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is formed (the history in
        // place; a field added to the struct must be added here: a test builds the guard over
        // two byte patterns and compares).
        unsafe {
            addr_of_mut!((*p).gains).write(cfg.gains);
            addr_of_mut!((*p).yaw_gains).write(cfg.yaw_gains);
            addr_of_mut!((*p).mode).write(match mode {
                RecoveryMode::Paper => Mode::Paper(Paper::default()),
                RecoveryMode::Observer => Mode::Observer(Observer::default()),
            });
            addr_of_mut!((*p).x).write([0.0; 6]);
            addr_of_mut!((*p).rotor).write([params.hover_command(); MAX_ROTORS]);
            addr_of_mut!((*p).weak).write(None);
            History::<H>::init_at(
                &mut *addr_of_mut!((*p).history).cast(),
                cfg.history_spacing_us,
            );
            addr_of_mut!((*p).pending).write(false);
            addr_of_mut!((*p).commands_faulted).write(false);
            AttitudeRecovery::<16>::init_at(
                &mut *addr_of_mut!((*p).pipeline).cast(),
                &AttitudeRecoveryConfig {
                    fit: cfg.fit,
                    gravity: params.gravity,
                    min_specific_force: cfg.min_specific_force,
                },
                Some(params.linear_drag / params.mass),
            )
            .map_err(|_| Error::InvalidConfig(Field::Fit))?;
            addr_of_mut!((*p).valid).write(false);
            addr_of_mut!((*p).attempts).write(Attempts::NONE);
            Ok(slot.assume_init_mut())
        }
    }

    /// Start recovering at `t_us` from the last trusted attitude (rad) and rates (rad/s), with
    /// the rotors at `rotor` (normalised); forgets everything else.
    pub fn start(&mut self, t_us: u32, attitude: [f32; 3], rates: [f32; 3], rotor: Motors) {
        // (Branch-free per array: the chained iterator's test took 63 instructions of the
        // isolation tick on the M4, the guard's worst.)
        let ok =
            fmath::all_finite(&attitude) && fmath::all_finite(&rates) && fmath::all_finite(&rotor);
        self.x = [0.0; 6];
        if ok {
            let [roll, pitch, yaw] = attitude;
            let [p, q, r] = rates;
            self.x = [roll, pitch, yaw, p, q, r];
            self.rotor = rotor;
        }
        match &mut self.mode {
            Mode::Observer(o) => o.reset(),
            Mode::Paper(p) => p.reset(),
        }
        self.history.clear();
        self.pending = false;
        self.commands_faulted = false;
        // The position fit is kept: fixes fed before the start (see `feed`) are still good,
        // and so is the readiness they gave.
        self.valid = false;
        self.attempts.restart_count();
        self.push_hist(t_us);
    }

    /// Feed a delivered position fix `(measurement time, NED m)` while the recovery is not
    /// active, so that the fit is warm when it starts.
    /// Returns true when the fix was accepted by the fit.
    pub fn feed(&mut self, position: (u32, [f32; 3])) -> bool {
        self.feed_fix(position.0, position.1, None)
    }

    /// [`RecoveryCore::feed`] with the sensor's velocity (NED m/s, measured with the fix),
    /// if it has one: the fit then takes its acceleration from the velocities.
    #[inline]
    pub fn feed_fix(&mut self, t_us: u32, p_ned: [f32; 3], v_ned: Option<[f32; 3]>) -> bool {
        self.pipeline.push_fix(t_us, p_ned, v_ned).is_accepted()
    }

    /// The attitude recovered from the current position fit at heading `yaw` (rad): `(the
    /// time the fit refers to (us), roll, pitch)`, or None when the fit is not valid or the
    /// specific force is below [`RecoveryConfig::min_specific_force`]. The thrust direction
    /// includes the body drag (`a - g + (c/m) v`).
    pub fn fit_attitude(&self, yaw: f32) -> Option<(u32, f32, f32)> {
        let (t_ref, thrust) = self.fit_thrust()?;
        let (roll, pitch) = self.thrust_attitude(thrust, yaw)?;
        Some((t_ref, roll, pitch))
    }

    /// The first half of [`Recovery::fit_attitude`]: the time the fit refers to (us) and the
    /// thrust direction `a - g + (c/m) v` (NED m/s^2), or None when the fit is not valid.
    #[inline]
    pub fn fit_thrust(&self) -> Option<(u32, [f32; 3])> {
        self.pipeline.thrust()
    }

    /// The second half of [`Recovery::fit_attitude`]: roll and pitch (rad) of a thrust
    /// direction at heading `yaw`, or None below the minimum specific force.
    #[inline]
    pub fn thrust_attitude(&self, thrust: [f32; 3], yaw: f32) -> Option<(f32, f32)> {
        let (s, co) = fmath::sin_cos(yaw);
        self.pipeline.attitude_of_thrust(thrust, s, co)
    }

    fn push_hist(&mut self, t_us: u32) {
        let att = [self.x[at::ROLL], self.x[at::PITCH]];
        self.history.record(t_us, att);
    }

    /// Store `(t_us, [roll, pitch])` in the attitude history, at most one entry per
    /// [`HISTORY_SPACING_US`] (the recovery does this itself every tick while active; the guard
    /// uses it for the fused attitude while the recovery is idle, see [`Recovery::attitude_at`]).
    #[inline]
    pub fn record(&mut self, t_us: u32, attitude: [f32; 2]) {
        self.history.record(t_us, attitude);
    }

    /// The newest stored attitude `[roll, pitch]` not after `t_us` (with the corrections
    /// made since it was stored), or None when the history does not reach back that far.
    /// O(log H + corrections).
    pub fn attitude_at(&self, t_us: u32) -> Option<[f32; 2]> {
        self.history.attitude_at(t_us, self.gains)
    }

    /// Forget the attitude history (the position fit is kept).
    pub fn clear_history(&mut self) {
        self.history.clear();
        self.valid = false;
        self.attempts = Attempts::NONE;
    }

    /// Fly the model with motor `k` (index) delivering the fraction `efficiency` of its
    /// thrust (the guard's actuator isolation); None forgets it.
    #[cfg_attr(target_os = "none", inline(never))] // once, when a motor is named
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))]
    pub fn set_motor_efficiency(&mut self, weak: Option<(usize, f32)>) {
        self.weak = weak
            .filter(|(_, e)| e.is_finite())
            .map(|(k, e)| (k.min(255) as u8, fmath::sqrt(e.clamp(0.0, 1.0))));
    }

    /// [`Recovery::step`] with the model `model` (the one this recovery was built for).
    #[inline]
    pub fn step(
        &mut self,
        model: &Model,
        u_prev: &Motors,
        t_us: u32,
        position: Option<(u32, [f32; 3])>,
        heading: Option<f32>,
    ) -> Feedback {
        self.step_fix(model, u_prev, t_us, position, None, heading)
    }

    /// [`RecoveryCore::step`] with the position sensor's velocity (NED m/s, measured with the
    /// fix), when it reports one.
    #[inline]
    pub fn step_fix(
        &mut self,
        model: &Model,
        u_prev: &Motors,
        t_us: u32,
        position: Option<(u32, [f32; 3])>,
        velocity: Option<[f32; 3]>,
        heading: Option<f32>,
    ) -> Feedback {
        self.step_fix_dt(model, u_prev, t_us, position, velocity, heading, model.dt())
    }

    /// [`RecoveryCore::step_fix`] over a tick of `dt` s (finite, > 0: the guard's, from the
    /// frames' times): the observer's prediction takes it.
    #[allow(clippy::too_many_arguments)]
    pub fn step_fix_dt(
        &mut self,
        model: &Model,
        u_prev: &Motors,
        t_us: u32,
        position: Option<(u32, [f32; 3])>,
        velocity: Option<[f32; 3]>,
        heading: Option<f32>,
        dt: f32,
    ) -> Feedback {
        // The model's commands (`svsf_core::commands`: clamped, a non-finite one holding its
        // rotor state), and whether any was faulted (`commands_faulted`).
        let (mut u, faulted) =
            svsf_core::commands::accept(&self.rotor, u_prev, model.mixer().count());
        self.commands_faulted = faulted;
        if let Some((k, s)) = self.weak {
            if let Some(v) = u.get_mut(k as usize) {
                *v *= s;
            }
        }
        if let Mode::Observer(o) = self.mode {
            o.predict(model, &mut self.rotor, &u, &mut self.x, dt);
            self.push_hist(t_us);
        }
        // A fix is used on the tick after it arrives (the correction is carried forward to
        // that tick, exact for the error dynamics), so the fit and the correction do not land
        // on the same tick as the fix's own work (and the compass, which shares its ticks).
        if self.pending {
            self.pending = false;
            self.correct(t_us);
        }
        if let Some((tm, p)) = position {
            if self.pipeline.push_fix(tm, p, velocity).is_accepted() {
                self.pending = true;
            }
        }
        if let Some(h) = heading.filter(|h| h.is_finite()) {
            match &mut self.mode {
                Mode::Observer(o) => o.compass(&mut self.x, self.yaw_gains, h),
                Mode::Paper(p) => p.compass(&mut self.x, t_us, h),
            }
        }
        self.feedback()
    }

    /// The feedback as of the last step (or of the start: the attitude and rates it started
    /// from), no step.
    #[inline]
    pub fn feedback(&self) -> Feedback {
        let x = &self.x;
        Feedback {
            attitude: [x[at::ROLL], x[at::PITCH], x[at::YAW]],
            rates: match &self.mode {
                Mode::Observer(_) => [x[at::P], x[at::Q], x[at::R]],
                Mode::Paper(p) => p.rates(),
            },
            // (Corrected since it started; the guard makes it `Health::usable`, with the
            // age of the last correction.)
            valid: self.valid,
        }
    }

    /// The last step's motor commands had an entry (of the vehicle's rotors) non-finite
    /// (its rotor state held) or outside `[0, 1]` (clamped).
    #[inline]
    pub fn commands_faulted(&self) -> bool {
        self.commands_faulted
    }

    /// The health at `t_us`, `active`: the recovery feeds back.
    #[inline]
    pub fn health(&self, t_us: u32, active: bool) -> Health {
        self.attempts.health(t_us, active.then_some(self.valid))
    }

    /// An attempt to align a fit with the history at `t_us` (the cross-check's while idle):
    /// aligned (`why::READY`) or the reason it failed.
    #[inline]
    pub(crate) fn note_attempt(&mut self, t_us: u32, reason: u8) {
        self.attempts.note(t_us, reason);
    }

    /// An idle alignment at `t_us` of a fit referring to `t_ref`, on a model ticking every
    /// `dt` s: READY only if the history, recording every tick once the recovery runs, would
    /// still reach back that far (idle it records the fused attitude, at its own slower rate,
    /// and spans longer).
    #[inline]
    pub(crate) fn note_idle_alignment(&mut self, t_us: u32, t_ref: u32, dt: f32) {
        let tick_us = (dt * 1.0e6) as u32;
        let span = (H as u32 - 1).saturating_mul(self.history.spacing_us().max(tick_us));
        let reason = if since_us(t_us, t_ref) <= span {
            why::READY
        } else {
            why::FIT_TOO_OLD
        };
        self.attempts.note(t_us, reason);
    }

    /// The recovered attitude of the current fit, handed to the mode.
    fn correct(&mut self, t_us: u32) {
        let Some((t_ref, roll, pitch)) = self.fit_attitude(self.x[at::YAW]) else {
            self.attempts.note(t_us, why::FIT_INVALID);
            return;
        };
        let applied = match &mut self.mode {
            Mode::Paper(p) => {
                p.correct(&mut self.x, t_ref, roll, pitch);
                true
            }
            Mode::Observer(o) => o.correct(
                &mut self.x,
                &mut self.history,
                self.gains,
                t_us,
                t_ref,
                [roll, pitch],
            ),
        };
        if applied {
            self.valid = true;
        }
        self.attempts.note(
            t_us,
            if applied {
                why::READY
            } else {
                why::FIT_TOO_OLD
            },
        );
    }

    /// The estimated torque-bias angular accelerations (roll, pitch), rad/s^2.
    pub fn bias(&self) -> [f32; 2] {
        match &self.mode {
            Mode::Observer(o) => o.bias(),
            Mode::Paper(_) => [0.0; 2],
        }
    }

    /// The mode.
    pub fn mode(&self) -> RecoveryMode {
        match self.mode {
            Mode::Paper(_) => RecoveryMode::Paper,
            Mode::Observer(_) => RecoveryMode::Observer,
        }
    }
}

/// The default recovery's (and guard's) attitude history, entries
/// ([`RecoveryConfig::history_spacing_us`] apart: 112 ms at the default spacing).
pub const HISTORY_CAPACITY: usize = 56;

/// The recovery with a [`HISTORY_CAPACITY`]-entry history.
pub type DefaultRecovery = Recovery<HISTORY_CAPACITY>;
