//! Flight recovery with the IMU isolated: attitude and rate feedback for the unchanged
//! controller from the position fixes and the compass alone (paper section IV).
//!
//! Two modes, side by side:
//!
//! - [`RecoveryMode::Paper`]: the paper's plain recovery. Roll and pitch come from the thrust
//!   direction (eq. 7-9) of each fitted position acceleration, yaw from the compass; the
//!   controller gets them as they arrive (50 Hz, delayed), with rates from differencing
//!   consecutive values (the paper does not say how the rate feedback is formed; this is our
//!   reading).
//! - [`RecoveryMode::Observer`]: ours. The attitude and rates are propagated at the tick rate
//!   with the rigid-body model driven by the known motor commands (through the motor lag), and
//!   corrected by each recovered attitude against the model's attitude *at the time the
//!   fitted acceleration refers to* (transport delay and fit lag compensated). The correction
//!   `e` is applied as if at that time and carried forward, which is exact for the
//!   angle-rate-bias error dynamics: angle `+ (l1 + l2 s + l3 s^2 / 2) e`, rate
//!   `+ (l2 + l3 s) e`, torque bias `+ l3 e`, `s` the time since the reference. The stored
//!   history gets the same shift when it is read (the last 8 corrections are remembered). The thrust direction includes the body drag the paper neglects
//!   (`a - g + (c/m) v`). Yaw and yaw rate are corrected by the compass.
//!
//! Work: O(1) per tick; per position fix O(log H) for the history search plus O(8) for the
//! corrections it is read with. Bounded.

use attitude_recover::{attitude_from_thrust_sc, AccelFit, AccelFitConfig};

/// A recovered attitude, rad.
struct Recovered {
    roll: f32,
    pitch: f32,
}

/// A correction applied at `t_apply` as if at `t_ref` (us), of size `e` (roll, pitch rad).
/// History entries recorded in `[t_ref, t_apply]` predate it and are read with its shift
/// added (instead of rewriting them all on every fix).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Correction {
    t_ref: u32,
    t_apply: u32,
    e: [f32; 2],
}

/// Corrections remembered for reading the history (one per position fix: 8 cover 160 ms at
/// 50 Hz, more than the history's span).
const EVENTS: usize = 8;
use svsf_core::{Error, Model, State, VehicleParams};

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
    /// False until the first recovered attitude (the feedback then holds the start values).
    pub valid: bool,
}

#[inline]
fn after(t: u32, reference: u32) -> bool {
    (t.wrapping_sub(reference) as i32) >= 0
}

/// Least spacing of the attitude history's entries, us (2 ms at 1 kHz ticks: 56 entries cover 112 ms).
pub const HISTORY_SPACING_US: u32 = 1_900;

/// Recovery with an attitude history of `H` entries at least [`HISTORY_SPACING_US`] apart (it
/// must cover the fit lag plus the transport delay, 85 ms with the default 7-fix fit at 50 Hz
/// and 25 ms of delay: 56 entries at 1 kHz ticks span 112 ms).
#[derive(Clone, Debug)]
pub struct Recovery<const H: usize> {
    model: Model,
    cfg: RecoveryConfig,
    mode: RecoveryMode,
    x: State,
    rotor: [f32; 4],
    bias: [f32; 2],
    hist_t: [u32; H],
    pending: bool,
    events: [Correction; EVENTS],
    ev_head: usize,
    ev_len: usize,
    hist: [[f32; 2]; H],
    head: usize,
    len: usize,
    fit: AccelFit<16>,
    drag_over_m: f32,
    gravity: f32,
    valid: bool,
    // Paper mode: the last and previous recovered (t_ref, roll, pitch), and heading samples.
    rec: Option<(u32, f32, f32)>,
    rates: [f32; 3],
    heading: Option<(u32, f32)>,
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
        let fit = AccelFit::new(cfg.fit).map_err(|_| Error::InvalidConfig("fit"))?;
        if H < 2 {
            return Err(Error::InvalidConfig("history capacity"));
        }
        let finite = cfg
            .gains
            .iter()
            .chain(cfg.yaw_gains.iter())
            .all(|g| g.is_finite() && *g >= 0.0);
        if !finite {
            return Err(Error::InvalidConfig("gains"));
        }
        if !(cfg.min_specific_force.is_finite() && cfg.min_specific_force >= 0.0) {
            return Err(Error::InvalidConfig("min_specific_force"));
        }
        Ok(Recovery {
            model,
            cfg,
            mode,
            x: State::zeros(),
            rotor: [params.hover_command(); 4],
            bias: [0.0; 2],
            hist_t: [0; H],
            pending: false,
            events: [Correction::default(); EVENTS],
            ev_head: 0,
            ev_len: 0,
            hist: [[0.0; 2]; H],
            head: 0,
            len: 0,
            fit,
            drag_over_m: params.linear_drag / params.mass,
            gravity: params.gravity,
            valid: false,
            rec: None,
            rates: [0.0; 3],
            heading: None,
        })
    }

    /// Start recovering at `t_us` from the last trusted attitude (rad) and rates (rad/s), with
    /// the rotors at `rotor` (normalised); forgets everything else.
    pub fn start(&mut self, t_us: u32, attitude: [f32; 3], rates: [f32; 3], rotor: [f32; 4]) {
        let ok = attitude
            .iter()
            .chain(rates.iter())
            .chain(rotor.iter())
            .all(|v| v.is_finite());
        self.x = State::zeros();
        if ok {
            for i in 0..3 {
                self.x[6 + i] = attitude[i];
                self.x[9 + i] = rates[i];
            }
            self.rotor = rotor;
        }
        self.bias = [0.0; 2];
        self.len = 0;
        self.head = 0;
        self.ev_len = 0;
        self.ev_head = 0;
        self.pending = false;
        // The position fit is kept: fixes fed before the start (see `feed`) are still good.
        self.valid = false;
        self.rec = None;
        self.rates = [0.0; 3];
        self.heading = None;
        self.push_hist(t_us);
    }

    /// Feed a delivered position fix `(measurement time, NED m)` while the recovery is not
    /// active, so that the fit is warm when it starts.
    /// Returns true when the fix was accepted by the fit.
    pub fn feed(&mut self, position: (u32, [f32; 3])) -> bool {
        self.fit.push(position.0, position.1).is_accepted()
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
    pub fn fit_thrust(&self) -> Option<(u32, [f32; 3])> {
        let est = self.fit.fit();
        if !est.valid {
            return None;
        }
        let a = est.accel_ned;
        let v = est.vel_ned;
        let c = self.drag_over_m;
        Some((
            est.t_ref_us,
            [
                a[0] + c * v[0],
                a[1] + c * v[1],
                a[2] - self.gravity + c * v[2],
            ],
        ))
    }

    /// The second half of [`Recovery::fit_attitude`]: roll and pitch (rad) of a thrust
    /// direction at heading `yaw`, or None below the minimum specific force.
    pub fn thrust_attitude(&self, thrust: [f32; 3], yaw: f32) -> Option<(f32, f32)> {
        let n2 = thrust[0] * thrust[0] + thrust[1] * thrust[1] + thrust[2] * thrust[2];
        // (NaN fails this too.)
        if n2.is_nan() || n2 < self.cfg.min_specific_force * self.cfg.min_specific_force {
            return None;
        }
        let (s, co) = fmath::sin_cos(yaw);
        let r = attitude_from_thrust_sc(thrust, s, co);
        r.valid.then_some((r.roll, r.pitch))
    }

    fn push_hist(&mut self, t_us: u32) {
        let att = [self.x[6], self.x[7]];
        self.record(t_us, att);
    }

    /// Store `(t_us, [roll, pitch])` in the attitude history, at most one entry per
    /// [`HISTORY_SPACING_US`] (the recovery does this itself every tick while active; the guard
    /// uses it for the fused attitude while the recovery is idle, see [`Recovery::attitude_at`]).
    pub fn record(&mut self, t_us: u32, attitude: [f32; 2]) {
        if self.len > 0 {
            let last = if self.head == 0 { H - 1 } else { self.head - 1 };
            let t_last = self.hist_t.get(last).copied().unwrap_or(t_us);
            if t_us.wrapping_sub(t_last) < HISTORY_SPACING_US {
                return;
            }
        }
        if let (Some(t), Some(a)) = (self.hist_t.get_mut(self.head), self.hist.get_mut(self.head)) {
            *t = t_us;
            *a = attitude;
        }
        self.head = if self.head + 1 >= H { 0 } else { self.head + 1 };
        if self.len < H {
            self.len += 1;
        }
    }

    /// The newest stored attitude `[roll, pitch]` not after `t_us` (with the corrections
    /// made since it was stored), or None when the history does not reach back that far.
    /// O(log H + corrections).
    pub fn attitude_at(&self, t_us: u32) -> Option<[f32; 2]> {
        if self.len == 0 {
            return None;
        }
        // Ages k = 0 (newest) .. len-1; the age of an entry grows with k, so the first k whose
        // entry is not after `t_us` is found by bisection on the wrapping differences.
        let newest_idx = (self.head + H - 1) % H;
        let newest = self.hist_t.get(newest_idx).copied()?;
        let want = newest.wrapping_sub(t_us);
        if (want as i32) < 0 {
            // t_us is after the newest entry: the newest one.
            return self.hist.get(newest_idx).copied();
        }
        let age = |k: usize| -> u32 {
            let idx = (self.head + H - 1 - k) % H;
            newest.wrapping_sub(self.hist_t.get(idx).copied().unwrap_or(newest))
        };
        let (mut lo, mut hi) = (0usize, self.len);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if age(mid) >= want {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        if lo >= self.len {
            return None;
        }
        let idx = (self.head + H - 1 - lo) % H;
        let (t, mut att) = (self.hist_t.get(idx).copied()?, self.hist.get(idx).copied()?);
        let [l1, l2, l3] = self.cfg.gains;
        for k in 0..self.ev_len {
            let Some(c) = self.events.get((self.ev_head + EVENTS - 1 - k) % EVENTS) else {
                break;
            };
            if after(t, c.t_ref) && after(c.t_apply, t) {
                let s = t.wrapping_sub(c.t_ref) as f32 * 1.0e-6;
                let shift = l1 + l2 * s + 0.5 * l3 * s * s;
                att[0] += shift * c.e[0];
                att[1] += shift * c.e[1];
            }
        }
        Some(att)
    }

    /// Forget the attitude history (the position fit is kept).
    pub fn clear_history(&mut self) {
        self.len = 0;
        self.head = 0;
        self.ev_len = 0;
        self.ev_head = 0;
    }

    /// One tick at `t_us`: `u_prev` the motor commands sent last tick, `position` a delivered
    /// fix `(measurement time, NED m)` if one arrived, `heading` a compass sample (rad).
    pub fn step(
        &mut self,
        u_prev: &[f32; 4],
        t_us: u32,
        position: Option<(u32, [f32; 3])>,
        heading: Option<f32>,
    ) -> Feedback {
        let mut u = [0.0f32; 4];
        for i in 0..4 {
            u[i] = if u_prev[i].is_finite() {
                u_prev[i].clamp(0.0, 1.0)
            } else {
                self.rotor[i]
            };
        }
        if self.mode == RecoveryMode::Observer {
            self.model.motor_step(&mut self.rotor, &u);
            let x = &self.x;
            let att = [x[6], x[7], x[8], x[9], x[10], x[11]];
            let mut n = self.model.predict_attitude(&att, &self.rotor);
            n[3] += self.cfg.dt * self.bias[0];
            n[4] += self.cfg.dt * self.bias[1];
            if fmath::all_finite(&n) {
                for (i, v) in n.iter().enumerate() {
                    self.x[6 + i] = *v;
                }
            }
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
            if self.fit.push(tm, p).is_accepted() {
                self.pending = true;
            }
        }
        if let Some(h) = heading.filter(|h| h.is_finite()) {
            self.compass(t_us, h);
        }
        match self.mode {
            RecoveryMode::Observer => Feedback {
                attitude: [self.x[6], self.x[7], self.x[8]],
                rates: [self.x[9], self.x[10], self.x[11]],
                valid: self.valid,
            },
            RecoveryMode::Paper => Feedback {
                attitude: [self.x[6], self.x[7], self.x[8]],
                rates: self.rates,
                valid: self.valid,
            },
        }
    }

    fn compass(&mut self, t_us: u32, h: f32) {
        let e = fmath::wrap_pi(h - self.x[8]);
        match self.mode {
            RecoveryMode::Observer => {
                self.x[8] = fmath::wrap_pi(self.x[8] + self.cfg.yaw_gains[0] * e);
                self.x[11] += self.cfg.yaw_gains[1] * e;
            }
            RecoveryMode::Paper => {
                if let Some((t0, h0)) = self.heading {
                    let dt = t_us.wrapping_sub(t0) as f32 * 1.0e-6;
                    if dt > 0.0 {
                        self.rates[2] = fmath::wrap_pi(h - h0) / dt;
                    }
                }
                self.heading = Some((t_us, h));
                self.x[8] = h;
            }
        }
    }

    fn correct(&mut self, t_us: u32) {
        let Some((t_ref, roll, pitch)) = self.fit_attitude(self.x[8]) else {
            return;
        };
        let r = Recovered { roll, pitch };
        match self.mode {
            RecoveryMode::Paper => {
                if let Some((t0, r0, p0)) = self.rec {
                    let dt = t_ref.wrapping_sub(t0) as f32 * 1.0e-6;
                    if dt > 0.0 {
                        self.rates[0] = (r.roll - r0) / dt;
                        self.rates[1] = (r.pitch - p0) / dt;
                    }
                }
                self.rec = Some((t_ref, r.roll, r.pitch));
                self.x[6] = r.roll;
                self.x[7] = r.pitch;
                self.valid = true;
            }
            RecoveryMode::Observer => {
                // The model's attitude at t_ref: the newest stored entry not after it. Older
                // than the history: the correction is skipped (history too short).
                let Some(att) = self.attitude_at(t_ref) else {
                    return;
                };
                let e = [r.roll - att[0], r.pitch - att[1]];
                let [l1, l2, l3] = self.cfg.gains;
                let shift = |s: f32| l1 + l2 * s + 0.5 * l3 * s * s;
                // The stored history predating this correction is read with its shift added
                // (`attitude_at`), so one measurement is not corrected twice.
                if let Some(slot) = self.events.get_mut(self.ev_head) {
                    *slot = Correction {
                        t_ref,
                        t_apply: t_us,
                        e,
                    };
                }
                self.ev_head = (self.ev_head + 1) % EVENTS;
                self.ev_len = (self.ev_len + 1).min(EVENTS);
                let s = t_us.wrapping_sub(t_ref) as f32 * 1.0e-6;
                let s = if after(t_us, t_ref) { s } else { 0.0 };
                for (i, ei) in e.iter().enumerate() {
                    self.x[6 + i] += shift(s) * ei;
                    self.x[9 + i] += (l2 + l3 * s) * ei;
                    self.bias[i] += l3 * ei;
                }
                self.valid = true;
            }
        }
    }

    /// The estimated torque-bias angular accelerations (roll, pitch), rad/s^2.
    pub fn bias(&self) -> [f32; 2] {
        self.bias
    }

    /// The mode.
    pub fn mode(&self) -> RecoveryMode {
        self.mode
    }
}

/// The recovery with a 56-entry history (112 ms at 1 kHz ticks).
pub type DefaultRecovery = Recovery<56>;
