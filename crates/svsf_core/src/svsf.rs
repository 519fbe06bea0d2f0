//! The Smooth Variable Structure Filter (eq. 3-4) with multi-rate measurements.
//!
//! Per tick `k` (fixed step `dt`):
//!
//! ```text
//! w_k          = w_{k-1} + a (u_{k-1} - w_{k-1})            rotor states (motor lag)
//! x_{k|k-1}    = F(x_{k-1|k-1}, w_k)                         prediction (model.rs)
//! e_{k|k-1}    = z_k - x_{k|k-1}                             (angles wrapped to [-pi, pi))
//! K_k          = (|e_{k|k-1}| + gamma |e_{k-1|k-1}|) o sat(e_{k|k-1} / psi)
//! x_{k|k}      = x_{k|k-1} + K_k
//! e_{k|k}      = z_k - x_{k|k}
//! ```
//!
//! element-wise (`H = I`), only for the states with a fresh measurement this tick; `sat` is the
//! unit saturation and a boundary-layer width `psi = 0` gives the paper's `sgn`. A state without
//! a fresh measurement keeps its prediction, and its `e_{k-1|k-1}` stays that of its last
//! correction.
//!
//! **Velocity.** No sensor measures velocity. When a position sample arrives and no velocity
//! measurement does, each velocity component gets the pseudo-measurement
//! `z_v = v_{k|k-1} + (e_{P,k|k-1} - e_{P,prev|prev}) / T_P`, `T_P` the time since the previous
//! position correction: a velocity error that stayed constant over `T_P` produces exactly that
//! position error. It is corrected by the same SVSF gain with its own `gamma` and boundary
//! layer. A caller with a real velocity sensor (GNSS velocity) sets the velocity freshness bits
//! and its measurement is used instead.

use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use crate::chattering::{ChatterConfig, Chattering, ParamDeviation};
use crate::model::{Model, Trig};
use crate::params::{Motors, VehicleParams, MAX_ROTORS};
use crate::residual::Residual;
use crate::{all_non_negative, Bits, Error, Field, State, NX};

/// Bit masks of the 12 states, for [`Measurement::fresh`].
pub mod mask {
    /// Position x, y, z (bits 0-2).
    pub const POSITION: u16 = 0b0000_0000_0111;
    /// Velocity (bits 3-5).
    pub const VELOCITY: u16 = 0b0000_0011_1000;
    /// Roll and pitch (bits 6-7).
    pub const ROLL_PITCH: u16 = 0b0000_1100_0000;
    /// Yaw (bit 8).
    pub const YAW: u16 = 0b0001_0000_0000;
    /// Body rates (bits 9-11).
    pub const RATES: u16 = 0b1110_0000_0000;
    /// All twelve states.
    pub const ALL: u16 = 0x0FFF;

    /// The paper's Table I pattern at tick `k` of a 1 kHz loop: gyro (rates) every tick,
    /// roll/pitch at 400 Hz, yaw at 100 Hz, position at 50 Hz, all fresh at tick 0.
    pub fn table1(k: u32) -> u16 {
        // A sample of a `rate` Hz sensor falls in tick k when floor(k rate / 1000) steps.
        let fresh = |rate: u64| {
            let k = k as u64;
            k == 0 || (k * rate) / 1000 != ((k - 1) * rate) / 1000
        };
        let mut m = RATES;
        if fresh(400) {
            m |= ROLL_PITCH;
        }
        if fresh(100) {
            m |= YAW;
        }
        if fresh(50) {
            m |= POSITION;
        }
        m
    }
}

/// Flags of [`StepReport::flags`].
pub mod flags {
    /// A motor command was non-finite (its rotor state was held) or outside `[0, 1]`
    /// (clamped).
    pub const MOTOR_CLAMPED: u8 = 1;
    /// The pitch estimate was at the Euler singularity; the kinematics were clamped.
    pub const GIMBAL_CLAMPED: u8 = 2;
    /// The state had become non-finite and was reset to the last measurements.
    pub const STATE_RESET: u8 = 4;
}

/// Filter settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SvsfConfig {
    /// Tick period, s (1e-3 for the paper's 1 kHz loop).
    pub dt: f32,
    /// Convergence rate `gamma_j` per state, `0 <= gamma < 1` (the paper's `0 < gamma < 1`;
    /// 0 is accepted and means "no memory").
    pub gamma: [f32; NX],
    /// Smoothing boundary-layer width `psi_j` per state, in the state's unit, `>= 0`
    /// (0: the paper's sign form).
    pub boundary: [f32; NX],
    /// Residual window `N`, ticks (`1..=W`).
    pub residual_window: usize,
    /// Chattering estimator settings.
    pub chattering: ChatterConfig,
}

impl SvsfConfig {
    /// The paper's filter: sign form (zero boundary layer) on every state, `gamma = 0.1`,
    /// residual window 20 ticks.
    pub fn paper(dt: f32) -> Self {
        SvsfConfig {
            dt,
            gamma: [0.1; NX],
            boundary: [0.0; NX],
            residual_window: 20,
            chattering: ChatterConfig::default(),
        }
    }

    /// Validate every field (the window against the capacity `cap`).
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn validate(&self, cap: usize) -> Result<(), Error> {
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 1.0) {
            return Err(Error::InvalidConfig(Field::Dt));
        }
        if !self
            .gamma
            .iter()
            .all(|g| g.is_finite() && *g >= 0.0 && *g < 1.0)
        {
            return Err(Error::InvalidConfig(Field::Gamma));
        }
        all_non_negative(&self.boundary, Error::InvalidConfig(Field::Boundary))?;
        if self.residual_window == 0 || self.residual_window > cap {
            return Err(Error::InvalidConfig(Field::ResidualWindow));
        }
        self.chattering.validate()
    }
}

impl Default for SvsfConfig {
    /// The paper's form at 1 kHz, except a smoothing layer of 0.05 m/s on the velocity
    /// pseudo-measurement (which is a differentiated position and noisy).
    fn default() -> Self {
        let mut c = SvsfConfig::paper(1.0e-3);
        c.boundary[3] = 0.05;
        c.boundary[4] = 0.05;
        c.boundary[5] = 0.05;
        c
    }
}

/// One tick's measurements: `z` in state order and units; bit `j` of `fresh` set when `z[j]` is
/// a new sample this tick. Entries without their bit are ignored.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Measurement {
    /// Measured states `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]` (NED m, m/s, rad,
    /// FRD rad/s).
    pub z: [f32; NX],
    /// Freshness bit mask (see [`mask`]).
    pub fresh: u16,
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(C)]
pub struct StepReport {
    /// States corrected this tick (bit mask; velocity bits set for pseudo-measurements too).
    pub corrected: u16,
    /// States whose fresh measurement was rejected as non-finite (a sensor fault).
    pub rejected: u16,
    /// See [`flags`].
    pub flags: u8,
}

#[cfg(test)]
mod tests {
    use super::mask;

    #[test]
    fn table1_rates() {
        let mut n = [0u32; 3];
        for k in 0..1000 {
            let m = mask::table1(k);
            assert_eq!(m & mask::RATES, mask::RATES);
            n[0] += (m & mask::ROLL_PITCH != 0) as u32;
            n[1] += (m & mask::YAW != 0) as u32;
            n[2] += (m & mask::POSITION != 0) as u32;
        }
        assert_eq!(n, [400, 100, 50]);
        assert_eq!(mask::table1(0), mask::ALL & !mask::VELOCITY);
    }
}

#[inline]
fn sat(v: f32) -> f32 {
    v.clamp(-1.0, 1.0)
}

/// The SVSF with a residual window of capacity `W` ticks in `C` columns (one per state, or
/// one per sensor group, [`crate::residual::SENSOR_GROUPS`]: see [`Residual`]; the filter
/// itself is the same).
#[derive(Clone, Debug)]
pub struct Svsf<const W: usize, const C: usize = NX> {
    model: Model,
    // Of the settings, what a tick reads that no part keeps: the convergence rates (the tick
    // is the model's, the window the residual's, the chattering settings the estimator's).
    gamma: [f32; NX],
    x_post: State,
    x_prior: State,
    e_prior: [f32; NX],
    e_post: [f32; NX],
    rotor: Motors,
    // A motor known to be weak: (index, sqrt of its efficiency), applied to its rotor state
    // in the prediction (thrust and torque scale with the state squared).
    weak: Option<(u8, f32)>,
    // The last prediction's thrust over mass, C_L s_f / m (m/s^2).
    thrust_accel: f32,
    initialized: u16,
    since_position: f32,
    // 1 / boundary layer width (0 for the sign form), precomputed: no division per tick.
    inv_boundary: [f32; NX],
    residual: Residual<W, C>,
    chatter: Chattering,
    last_trig: Trig,
}

impl<const W: usize, const C: usize> Svsf<W, C> {
    /// A filter for the vehicle `params` with settings `cfg`; the state starts at zero and each
    /// state is initialised from its first measurement.
    ///
    /// ```
    /// use svsf_core::{DefaultSvsf, SvsfConfig, VehicleParams, Measurement, mask};
    /// let mut f = DefaultSvsf::new(VehicleParams::example_125g(), SvsfConfig::default()).unwrap();
    /// let hover = VehicleParams::example_125g().hover_command();
    /// let m = Measurement { z: [0.0; 12], fresh: mask::ALL };
    /// let report = f.step(&[hover; svsf_core::MAX_ROTORS], &m);
    /// assert_eq!(report.corrected, mask::ALL);
    /// ```
    #[cfg_attr(
        all(target_os = "none", imuguard_size_setup),
        optimize(size),
        inline(never)
    )] // set-up, not the 1 kHz path
    pub fn new(params: VehicleParams, cfg: SvsfConfig) -> Result<Self, Error> {
        let mut slot = MaybeUninit::uninit();
        Self::init_at(&mut slot, &params, &cfg)?;
        // SAFETY: `init_at` returned Ok: it wrote every field.
        #[allow(unsafe_code)]
        Ok(unsafe { slot.assume_init() })
    }

    /// The checks of [`Svsf::new`], nothing built: Ok exactly when `new` would succeed.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn validate(params: &VehicleParams, cfg: &SvsfConfig) -> Result<(), Error> {
        // Every check once, in the order the parts' own constructors make them: the settings
        // (with the chattering estimator's), the vehicle, the window's capacity.
        cfg.validate(W)?;
        params.validate()?;
        if W > u16::MAX as usize {
            return Err(Error::InvalidConfig(Field::ResidualWindow));
        }
        Ok(())
    }

    /// [`Svsf::new`] written into `slot` in place: no copy of the filter on the stack (the
    /// firmware's set-up has a stack budget of 1 KiB, docs/embedded.md). On an error `slot`
    /// is left as it was.
    #[cfg_attr(
        all(target_os = "none", imuguard_size_setup),
        optimize(size),
        inline(never)
    )] // set-up, not the 1 kHz path
    #[allow(unsafe_code)]
    pub fn init_at<'a>(
        slot: &'a mut MaybeUninit<Self>,
        params: &VehicleParams,
        cfg: &SvsfConfig,
    ) -> Result<&'a mut Self, Error> {
        Self::validate(params, cfg)?;
        let hover = params.hover_command().clamp(0.0, 1.0);
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is formed (a field added to
        // the struct must be added here: the tests compare a filter built over two different
        // byte patterns).
        unsafe {
            Model::build_at(&mut *addr_of_mut!((*p).model).cast(), params, cfg.dt);
            addr_of_mut!((*p).gamma).write(cfg.gamma);
            addr_of_mut!((*p).x_post).write(State::zeros());
            addr_of_mut!((*p).x_prior).write(State::zeros());
            addr_of_mut!((*p).e_prior).write([0.0; NX]);
            addr_of_mut!((*p).e_post).write([0.0; NX]);
            addr_of_mut!((*p).rotor).write([hover; MAX_ROTORS]);
            addr_of_mut!((*p).weak).write(None);
            addr_of_mut!((*p).thrust_accel).write(0.0);
            addr_of_mut!((*p).initialized).write(0);
            addr_of_mut!((*p).since_position).write(0.0);
            addr_of_mut!((*p).inv_boundary).write(cfg.boundary.map(|b| {
                if b > 0.0 {
                    1.0 / b
                } else {
                    0.0
                }
            }));
            Residual::<W, C>::empty_at(
                &mut *addr_of_mut!((*p).residual).cast(),
                cfg.residual_window,
            );
            Chattering::zeroed_at(
                &mut *addr_of_mut!((*p).chatter).cast(),
                cfg.chattering,
                cfg.dt,
            );
            addr_of_mut!((*p).last_trig).write(Trig::default());
            Ok(slot.assume_init_mut())
        }
    }

    /// Restart from state `x0` (taken as already initialised when `x0` is finite).
    pub fn reset(&mut self, x0: &[f32; NX]) {
        let finite = x0.iter().all(|v| v.is_finite());
        self.x_post = if finite {
            State::from_row_slice(x0)
        } else {
            State::zeros()
        };
        self.x_prior = self.x_post;
        self.e_prior = [0.0; NX];
        self.e_post = [0.0; NX];
        self.initialized = if finite { mask::ALL } else { 0 };
        self.since_position = 0.0;
        self.weak = None;
        self.residual.reset();
        self.chatter.reset();
    }

    /// From now on, predict with motor `k` (index, PX4 order) delivering the fraction
    /// `efficiency` (in [0, 1]) of its modelled thrust and torque (a failing motor the guard
    /// has identified); `reset` forgets it. An index past the rotor count, or a non-finite
    /// efficiency, clears it.
    #[cfg_attr(target_os = "none", inline(never))] // once, when a motor is named
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))]
    pub fn set_motor_efficiency(&mut self, k: usize, efficiency: f32) {
        self.weak = (k < self.model.mixer().count() && efficiency.is_finite())
            .then(|| (k as u8, fmath::sqrt(efficiency.clamp(0.0, 1.0))));
    }

    /// The motor the prediction takes as weak, and its efficiency.
    pub fn motor_efficiency(&self) -> Option<(usize, f32)> {
        self.weak.map(|(k, s)| (k as usize, s * s))
    }

    /// The last prediction's thrust over mass `C_L s_f / m`, m/s^2 (the model's specific
    /// force along body z is minus this).
    pub fn thrust_accel(&self) -> f32 {
        self.thrust_accel
    }

    /// One tick: predict with the motor commands `u_prev` sent last tick (normalised, `[0, 1]`,
    /// PX4 order; entries past the vehicle's rotor count are ignored), correct with the fresh
    /// measurements in `m`.
    #[inline]
    pub fn step(&mut self, u_prev: &Motors, m: &Measurement) -> StepReport {
        self.step_dt(u_prev, m, self.model.dt())
    }

    /// [`Svsf::step`] over a tick of `dt` s (finite, > 0; the caller's measured tick: the
    /// guard's from the frames' times): the prediction, the motor lag and the position's
    /// pseudo-velocity take it; the chattering estimator keeps the model's tick (its signal
    /// is per tick, eq. 6).
    pub fn step_dt(&mut self, u_prev: &Motors, m: &Measurement, dt: f32) -> StepReport {
        let mut report = StepReport::default();
        // Motor commands: within [0, 1]; a non-finite one holds its rotor state.
        let (u, clamped) = crate::commands::accept(&self.rotor, u_prev, self.model.mixer().count());
        if clamped {
            report.flags |= flags::MOTOR_CLAMPED;
        }
        self.model.motor_step_dt(&mut self.rotor, &u, dt);

        // Prediction.
        // (One call site: the prediction stays inlined in the tick.)
        let mut w = self.rotor;
        if let Some((k, s)) = self.weak {
            if let Some(v) = w.get_mut(k as usize) {
                *v *= s;
            }
        }
        let pred = self.model.predict_dt(&self.x_post, &w, dt);
        self.thrust_accel = self.model.groups().cl_over_m * pred.sums[0];
        if pred.trig.gimbal_clamped {
            report.flags |= flags::GIMBAL_CLAMPED;
        }
        let chatter = self.chatter.enabled();
        if chatter {
            self.chatter.accumulate(
                self.model.groups(),
                &pred.trig,
                &pred.sums,
                [self.x_post[9], self.x_post[10], self.x_post[11]],
                pred.accel[2],
            );
        }
        self.x_prior = pred.x;
        self.last_trig = pred.trig;
        self.since_position += dt;

        // Which measurements are usable.
        // Branch-free finiteness mask of the samples; a fresh non-finite one is a sensor fault.
        let finite = fmath::finite_mask(&m.z);
        let fresh_in = m.fresh & mask::ALL;
        let fresh = fresh_in & finite;
        report.rejected = fresh_in & !finite;

        let mut x = self.x_prior;
        let mut z = m.z;
        let mut corr = fresh;
        // Velocity pseudo-measurements from position innovations.
        let pos_fresh = fresh & mask::POSITION;
        for a in 0..if pos_fresh != 0 { 3 } else { 0 } {
            let pbit = 1u16 << a;
            let vbit = 1u16 << (3 + a);
            if pos_fresh & pbit != 0
                && fresh & vbit == 0
                && self.initialized & pbit != 0
                && self.since_position > 0.0
            {
                let e_p = z[a] - x[a];
                z[3 + a] = x[3 + a] + (e_p - self.e_post[a]) / self.since_position;
                corr |= vbit;
            }
        }
        if pos_fresh != 0 {
            self.since_position = 0.0;
        }

        // One loop per kind of state, in the order of the states (positions and velocities,
        // the angles, the rates): no per-state test of the kind.
        for j in Bits(corr & 0x003F) {
            self.correct(j, z[j], &mut x, false, false);
        }
        for j in Bits(corr & 0x01C0) {
            self.correct(j, z[j], &mut x, true, false);
        }
        for j in Bits(corr & 0x0E00) {
            self.correct(j, z[j], &mut x, false, chatter);
        }
        // States seen for the first time: restart their chattering accumulations.
        let newly = corr & !self.initialized & mask::RATES;
        if chatter && fresh & (1 << 2) != 0 {
            self.chatter.vertical_measured(m.z[2]);
        }
        if chatter && newly != 0 {
            for a in 0..3 {
                if newly & (1 << (9 + a)) != 0 {
                    self.chatter.rate_measured(a, 0.0, 0.0, false);
                }
            }
        }
        self.initialized |= corr;
        report.corrected = corr;

        if fmath::all_finite(x.as_slice()) {
            self.x_post = x;
        } else {
            // Cannot happen with finite inputs and a validated model; keep a defined state.
            report.flags |= flags::STATE_RESET;
            let mut s = State::zeros();
            for j in 0..NX {
                if fresh & (1 << j) != 0 {
                    s[j] = m.z[j];
                }
            }
            self.x_post = s;
            self.initialized = fresh;
            self.e_post = [0.0; NX];
        }
        self.residual.push(&self.e_prior, corr);
        report
    }

    /// The correction of state `j` with its measurement `zj` (`angle`: a wrapped angle;
    /// `rate`: a body rate whose chattering regression is updated).
    #[inline(always)]
    fn correct(&mut self, j: usize, zj: f32, x: &mut State, angle: bool, rate: bool) {
        let bit = 1u16 << j;
        let mut e = zj - x[j];
        if angle {
            e = fmath::wrap_pi(e);
        }
        self.e_prior[j] = e;
        if self.initialized & bit == 0 {
            // First sample of this state: adopt it.
            x[j] = zj;
            self.e_post[j] = 0.0;
            self.e_prior[j] = 0.0;
            return;
        }
        let inv_psi = self.inv_boundary[j];
        let s = if inv_psi > 0.0 {
            sat(e * inv_psi)
        } else if e == 0.0 {
            0.0
        } else {
            1.0f32.copysign(e)
        };
        let k = (e.abs() + self.gamma[j] * self.e_post[j].abs()) * s;
        x[j] += k;
        // e_{k|k} = z - (x + K) = e - K (for angles e is already the wrapped difference,
        // so this is the wrapped a-posteriori error without a second wrap).
        let ep = e - k;
        if angle {
            x[j] = fmath::wrap_pi(x[j]);
        }
        // Chattering regressions use the previous a-posteriori error.
        if rate {
            self.chatter.rate_measured(j - 9, e, self.e_post[j], true);
        }
        self.e_post[j] = ep;
    }

    /// A-posteriori state `x_{k|k}`.
    pub fn x_post(&self) -> &State {
        &self.x_post
    }

    /// A-priori state `x_{k|k-1}` of the last tick.
    pub fn x_prior(&self) -> &State {
        &self.x_prior
    }

    /// A-priori errors `e_{k|k-1}` (each entry from the state's last correction).
    pub fn e_prior(&self) -> &[f32; NX] {
        &self.e_prior
    }

    /// A-posteriori errors `e_{k|k}` (each entry from the state's last correction).
    pub fn e_post(&self) -> &[f32; NX] {
        &self.e_post
    }

    /// Residual of eq. 5 over the window.
    pub fn residual(&self) -> &Residual<W, C> {
        &self.residual
    }

    /// Chattering estimator.
    pub fn chattering(&self) -> &Chattering {
        &self.chatter
    }

    /// `Ch` of eq. 6 at this tick.
    pub fn ch(&self) -> [f32; 4] {
        self.chatter.ch()
    }

    /// Parameter-group deviations, physical units.
    pub fn param_deviation(&self) -> ParamDeviation {
        self.chatter.deviation(self.model.groups())
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The tick, s ([`SvsfConfig::dt`]).
    pub fn dt(&self) -> f32 {
        self.model.dt()
    }

    /// The convergence rates `gamma_j` ([`SvsfConfig::gamma`]).
    pub fn gamma(&self) -> &[f32; NX] {
        &self.gamma
    }

    /// The chattering estimator runs ([`ChatterConfig::enabled`]).
    pub fn chattering_enabled(&self) -> bool {
        self.chatter.enabled()
    }

    /// Run the chattering estimator from now on, whatever the settings said (a detector that
    /// reads it; call before the first step).
    pub fn enable_chattering(&mut self) {
        self.chatter.enable();
    }

    // (The settings are not kept whole: the boundary layers are kept as their inverses, the
    // window by the residual, [`Residual::window`].)

    /// Rotor states of the model (normalised).
    pub fn rotor(&self) -> &Motors {
        &self.rotor
    }

    /// Trigonometry of the Euler angles the last prediction started from (reuse it rather than
    /// computing sines again).
    pub fn last_trig(&self) -> &Trig {
        &self.last_trig
    }
}
