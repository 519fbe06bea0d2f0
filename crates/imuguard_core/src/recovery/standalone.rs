//! [`Recovery`]: the recovery with its own model, for use without the guard (the binding's
//! `Recovery`, log replays): a [`RecoveryCore`] and the vehicle's model.

#[cfg(doc)]
use super::HISTORY_SPACING_US;
use super::{Feedback, Health, RecoveryConfig, RecoveryCore, RecoveryMode};
use svsf_core::{Error, Model, Motors, VehicleParams};

/// Recovery with an attitude history of `H` entries at least [`HISTORY_SPACING_US`] apart (it
/// must cover the fit lag plus the transport delay, 85 ms with the default 7-fix fit at 50 Hz
/// and 25 ms of delay: 56 entries at 1 kHz ticks span 112 ms): the vehicle's model and a
/// [`RecoveryCore`].
#[derive(Clone, Debug)]
pub struct Recovery<const H: usize> {
    model: Model,
    core: RecoveryCore<H>,
}

impl<const H: usize> Recovery<H> {
    /// A recovery for the vehicle `params` (the controller's nominal model).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn new(
        params: VehicleParams,
        cfg: RecoveryConfig,
        mode: RecoveryMode,
    ) -> Result<Self, Error> {
        let model = Model::new(params, cfg.dt)?;
        let core = RecoveryCore::new(params, cfg, mode)?;
        Ok(Recovery { model, core })
    }

    /// Start recovering at `t_us` from the last trusted attitude (rad) and rates (rad/s), with
    /// the rotors at `rotor` (normalised); forgets everything else.
    pub fn start(&mut self, t_us: u32, attitude: [f32; 3], rates: [f32; 3], rotor: Motors) {
        self.core.start(t_us, attitude, rates, rotor);
    }

    /// Feed a delivered position fix `(measurement time, NED m)` while the recovery is not
    /// active, so that the fit is warm when it starts.
    /// Returns true when the fix was accepted by the fit.
    pub fn feed(&mut self, position: (u32, [f32; 3])) -> bool {
        self.core.feed(position)
    }

    /// A position fix with the sensor's velocity, if it has one ([`RecoveryCore::feed_fix`]).
    pub fn feed_fix(&mut self, t_us: u32, p_ned: [f32; 3], v_ned: Option<[f32; 3]>) -> bool {
        self.core.feed_fix(t_us, p_ned, v_ned)
    }

    /// The attitude recovered from the current position fit at heading `yaw` (rad): `(the
    /// time the fit refers to (us), roll, pitch)`, or None when the fit is not valid or the
    /// specific force is below [`RecoveryConfig::min_specific_force`]. The thrust direction
    /// includes the body drag (`a - g + (c/m) v`).
    pub fn fit_attitude(&self, yaw: f32) -> Option<(u32, f32, f32)> {
        self.core.fit_attitude(yaw)
    }

    /// The first half of [`Recovery::fit_attitude`]: the time the fit refers to (us) and the
    /// thrust direction `a - g + (c/m) v` (NED m/s^2), or None when the fit is not valid.
    pub fn fit_thrust(&self) -> Option<(u32, [f32; 3])> {
        self.core.fit_thrust()
    }

    /// The second half of [`Recovery::fit_attitude`]: roll and pitch (rad) of a thrust
    /// direction at heading `yaw`, or None below the minimum specific force.
    pub fn thrust_attitude(&self, thrust: [f32; 3], yaw: f32) -> Option<(f32, f32)> {
        self.core.thrust_attitude(thrust, yaw)
    }

    /// Store `(t_us, [roll, pitch])` in the attitude history, at most one entry per
    /// [`HISTORY_SPACING_US`] (the recovery does this itself every tick while active; the guard
    /// uses it for the fused attitude while the recovery is idle, see [`Recovery::attitude_at`]).
    pub fn record(&mut self, t_us: u32, attitude: [f32; 2]) {
        self.core.record(t_us, attitude);
    }

    /// The newest stored attitude `[roll, pitch]` not after `t_us` (with the corrections
    /// made since it was stored), or None when the history does not reach back that far.
    /// O(log H + corrections).
    pub fn attitude_at(&self, t_us: u32) -> Option<[f32; 2]> {
        self.core.attitude_at(t_us)
    }

    /// Forget the attitude history (the position fit is kept).
    pub fn clear_history(&mut self) {
        self.core.clear_history();
    }

    /// Fly the model with motor `k` (index) delivering the fraction `efficiency` of its
    /// thrust (the guard's actuator isolation); None forgets it.
    pub fn set_motor_efficiency(&mut self, weak: Option<(usize, f32)>) {
        self.core.set_motor_efficiency(weak);
    }

    /// One tick at `t_us`: `u_prev` the motor commands sent last tick, `position` a delivered
    /// fix `(measurement time, NED m)` if one arrived, `heading` a compass sample (rad).
    pub fn step(
        &mut self,
        u_prev: &Motors,
        t_us: u32,
        position: Option<(u32, [f32; 3])>,
        heading: Option<f32>,
    ) -> Feedback {
        self.core.step(&self.model, u_prev, t_us, position, heading)
    }

    /// [`Recovery::step`] with the position sensor's velocity (NED m/s, measured with the
    /// fix), when it reports one: the fit then takes the acceleration from the velocities.
    pub fn step_fix(
        &mut self,
        u_prev: &Motors,
        t_us: u32,
        position: Option<(u32, [f32; 3])>,
        velocity: Option<[f32; 3]>,
        heading: Option<f32>,
    ) -> Feedback {
        let mut fb = self
            .core
            .step_fix(&self.model, u_prev, t_us, position, velocity, heading);
        fb.valid = self.core.health(t_us, true).usable;
        fb
    }

    /// The health at `t_us` (the recovery feeding back).
    pub fn health(&self, t_us: u32) -> Health {
        self.core.health(t_us, true)
    }

    /// The estimated torque-bias angular accelerations (roll, pitch), rad/s^2.
    pub fn bias(&self) -> [f32; 2] {
        self.core.bias()
    }

    /// The mode.
    pub fn mode(&self) -> RecoveryMode {
        self.core.mode()
    }
}
