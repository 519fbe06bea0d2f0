//! A-priori chattering signals (eq. 6) and online estimates of the parameter deviations.
//!
//! The a-priori error of a model state is what the model did not explain since the state was
//! last corrected. For the rates it is, to first order (see `docs/model.md`),
//!
//! ```text
//! e_{p,k|k-1} - e_{p,k-1|k-1} = dt (dJ1 q r + d(C_L/Jx) s_x) + noise
//! e_{q,k|k-1} - e_{q,k-1|k-1} = dt (dJ2 (-p r) + d(C_L/Jy) s_y) + noise
//! e_{r,k|k-1} - e_{r,k-1|k-1} = dt (dJ3 p q + d(C_D/Jz) s_z) + noise
//! ```
//!
//! For the vertical channel velocity is not measured, and the filter's velocity estimate (from
//! position innovations) lags by half a sample interval, which would bias the estimate by a
//! factor of about two. So the vertical channel uses the second divided difference of three
//! successive *measured* positions `z0, z1, z2` (intervals `h1, h2`), which depends on the true
//! acceleration only:
//!
//! ```text
//! (z2 - z1)/h2 - (z1 - z0)/h1 = integral a_z(s) w(s) ds,   w = hat kernel, 1 at t1
//! y = that - integral a_z,model w ds = d(C_L/m) integral (-c_phi c_theta s_f) w ds + noise
//! ```
//!
//! Each channel's deviations are estimated by recursive least squares with exponential
//! forgetting (factor `lambda`; memory about `dt / (1 - lambda)` s) and a bound on the trace of
//! the covariance (no wind-up while the regressors are not excited). Internally the thrust and
//! torque groups are estimated as *relative* deviations (so all unknowns are O(1) and f32 is well
//! conditioned); [`ParamDeviation`] reports them in physical units.
//!
//! The chattering of eq. 6 is then `Ch_k = dt [d(C_L/m)(-c_phi c_theta s_f), dJ1 q r +
//! d(C_L/Jx) s_x, -dJ2 p r + d(C_L/Jy) s_y, dJ3 p q + d(C_D/Jz) s_z]` with the current estimates
//! and the current regressors: the part of each a-priori error that the drift of the physical
//! parameters explains. Units: m/s (vertical velocity) and rad/s (rates) per tick.

use crate::model::{Groups, Trig};
use crate::params::MixSums;
use crate::{Error, Field};

/// Recursive-least-squares settings of the chattering estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChatterConfig {
    /// Forgetting factor `lambda` in (0, 1]; memory about `dt / (1 - lambda)` seconds.
    pub forgetting: f32,
    /// Initial covariance (diagonal) of each relative deviation, dimensionless^2.
    pub initial_cov: f32,
    /// Upper bound on the covariance trace; past it the covariance is not inflated further.
    pub max_cov_trace: f32,
    /// Run the estimator (false: skip it; `ch()` and the deviations stay 0). It is a side
    /// computation that no state estimate depends on; about a fifth of a guard tick on the
    /// Cortex-M4, so a guard whose detector does not read it turns it off.
    pub enabled: bool,
}

impl Default for ChatterConfig {
    fn default() -> Self {
        ChatterConfig {
            forgetting: 0.998,
            initial_cov: 1.0,
            max_cov_trace: 100.0,
            enabled: true,
        }
    }
}

impl ChatterConfig {
    /// Validate the fields.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.forgetting.is_finite() && self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return Err(Error::InvalidConfig(Field::ChatteringForgetting));
        }
        if !(self.initial_cov.is_finite() && self.initial_cov > 0.0) {
            return Err(Error::InvalidConfig(Field::ChatteringInitialCov));
        }
        if !(self.max_cov_trace.is_finite() && self.max_cov_trace >= self.initial_cov) {
            return Err(Error::InvalidConfig(Field::ChatteringMaxCovTrace));
        }
        Ok(())
    }
}

/// Recursive least squares with exponential forgetting, two unknowns (symmetric covariance
/// kept as its three distinct entries; about 30 flops an update, written out because this runs
/// three times per 1 kHz tick).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rls2 {
    theta: [f32; 2],
    // [p11, p12, p22]
    cov: [f32; 3],
}

impl Rls2 {
    fn new(initial_cov: f32) -> Self {
        Rls2 {
            theta: [0.0; 2],
            cov: [initial_cov, 0.0, initial_cov],
        }
    }

    /// Current estimate.
    pub fn theta(&self) -> &[f32; 2] {
        &self.theta
    }

    /// Current covariance `[p11, p12, p22]`.
    pub fn cov(&self) -> &[f32; 3] {
        &self.cov
    }

    /// One update with regressor `phi` and observation `y`. Returns false, and leaves the
    /// state unchanged, when the sample could not be used (non-finite input or result).
    #[inline]
    fn update(&mut self, phi: [f32; 2], y: f32, cfg: &ChatterConfig, inv_lambda: f32) -> bool {
        let [p11, p12, p22] = self.cov;
        let pp0 = p11 * phi[0] + p12 * phi[1];
        let pp1 = p12 * phi[0] + p22 * phi[1];
        // denom >= lambda > 0 for finite inputs (P is kept positive semi-definite).
        let inv = 1.0 / (cfg.forgetting + phi[0] * pp0 + phi[1] * pp1);
        let (k0, k1) = (pp0 * inv, pp1 * inv);
        let err = y - (phi[0] * self.theta[0] + phi[1] * self.theta[1]);
        let theta = [
            (self.theta[0] + k0 * err).clamp(-MAX_DEVIATION, MAX_DEVIATION),
            (self.theta[1] + k1 * err).clamp(-MAX_DEVIATION, MAX_DEVIATION),
        ];
        // P - k (P phi)^T, symmetric by construction; diagonal kept >= 0 against rounding;
        // inflated by 1/lambda only while the trace is below its bound (no wind-up).
        let d0 = (p11 - k0 * pp0).max(0.0);
        let d2 = (p22 - k1 * pp1).max(0.0);
        let s = if d0 + d2 < cfg.max_cov_trace {
            inv_lambda
        } else {
            1.0
        };
        let c = [d0 * s, (p12 - k0 * pp1) * s, d2 * s];
        // One sum is non-finite if any input or entry was (NaN or inf propagate).
        if (theta[0] + theta[1] + c[0] + c[1] + c[2] + inv).is_finite() {
            self.theta = theta;
            self.cov = c;
            true
        } else {
            false
        }
    }
}

/// Recursive least squares with exponential forgetting, one unknown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rls1 {
    theta: f32,
    cov: f32,
}

impl Rls1 {
    fn new(initial_cov: f32) -> Self {
        Rls1 {
            theta: 0.0,
            cov: initial_cov,
        }
    }

    /// Current estimate.
    pub fn theta(&self) -> f32 {
        self.theta
    }

    /// Current variance.
    pub fn cov(&self) -> f32 {
        self.cov
    }

    #[inline]
    fn update(&mut self, phi: f32, y: f32, cfg: &ChatterConfig, inv_lambda: f32) -> bool {
        let pp = self.cov * phi;
        let k = pp / (cfg.forgetting + phi * pp);
        let theta = (self.theta + k * (y - phi * self.theta)).clamp(-MAX_DEVIATION, MAX_DEVIATION);
        let d = (self.cov - k * pp).max(0.0);
        let c = if d < cfg.max_cov_trace {
            d * inv_lambda
        } else {
            d
        };
        if (theta + c + k).is_finite() {
            self.theta = theta;
            self.cov = c;
            true
        } else {
            false
        }
    }
}

/// Deviations of the parameter groups of eq. 6 from the nominal model (estimate minus nominal),
/// in physical units.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct ParamDeviation {
    /// d(C_L/m), m/s^2 per unit `s_f`.
    pub cl_over_m: f32,
    /// dJ1, dimensionless.
    pub j1: f32,
    /// dJ2, dimensionless.
    pub j2: f32,
    /// dJ3, dimensionless.
    pub j3: f32,
    /// d(C_L/Jx), rad/s^2 per m of `s_x`.
    pub cl_over_jx: f32,
    /// d(C_L/Jy), rad/s^2 per m of `s_y`.
    pub cl_over_jy: f32,
    /// d(C_D/Jz), rad/s^2 per unit `s_z`.
    pub cd_over_jz: f32,
}

/// The data of one least-squares update, kept for calibration: the regressor (normalised as
/// the estimator uses it), the observation, and whether an update happened this tick.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RegressionSample {
    /// Regressor. Vertical channel: `[phi, 0]`; rate channels: `[J-term, torque term]`.
    pub phi: [f32; 2],
    /// Observation.
    pub y: f32,
    /// True when this tick produced an update of this channel.
    pub valid: bool,
}

/// Bound on each estimated deviation (relative for the thrust and torque groups, absolute
/// for J1..J3): a projection, as in adaptive control. Real drifts are a few tens of percent;
/// this only keeps garbage samples (tiny regressors with saturated observations, whose least
/// squares solution is astronomically large) from overflowing the reported deviations.
pub const MAX_DEVIATION: f32 = 1.0e3;

/// Bound on one observation of the regressions (m/s^2 or rad/s^2): an absurd sample is
/// clipped here so that one outlier cannot drive the estimates to overflow.
pub const MAX_OBSERVATION: f32 = 1.0e6;

/// Second-divided-difference regression of the vertical channel (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
struct Vertical {
    // Current interval since the last position sample: elapsed time, integrals of the model
    // acceleration and of the regressor, and the same weighted by the time into the interval.
    h: f32,
    a_m: f32,
    b_m: f32,
    a_phi: f32,
    b_phi: f32,
    // From the previous interval: its rising-kernel part, slope (z1 - z0)/h1, length.
    rise_m: f32,
    rise_phi: f32,
    slope: f32,
    h_prev: f32,
    z1: f32,
    // 0: no sample yet, 1: one sample, 2: slope known.
    n: u8,
}

impl Vertical {
    #[inline]
    fn accumulate(&mut self, dt: f32, a_model: f32, phi: f32) {
        let tau = self.h + 0.5 * dt;
        self.a_m += dt * a_model;
        self.b_m += dt * a_model * tau;
        self.a_phi += dt * phi;
        self.b_phi += dt * phi * tau;
        self.h += dt;
    }

    /// A new position sample; returns `(regressor, observation)` in m/s^2 when three samples
    /// are available.
    #[inline]
    fn sample(&mut self, z: f32) -> Option<(f32, f32)> {
        let h2 = self.h;
        let mut out = None;
        if self.n >= 1 && h2 > 0.0 {
            let slope = (z - self.z1) / h2;
            if self.n >= 2 {
                let fall_m = self.a_m - self.b_m / h2;
                let fall_phi = self.a_phi - self.b_phi / h2;
                let inv = 2.0 / (self.h_prev + h2);
                let y = (slope - self.slope - self.rise_m - fall_m) * inv;
                let phi = (self.rise_phi + fall_phi) * inv;
                if y.is_finite() && phi.is_finite() {
                    out = Some((phi, y.clamp(-MAX_OBSERVATION, MAX_OBSERVATION)));
                }
            }
            self.slope = slope;
            self.rise_m = self.b_m / h2;
            self.rise_phi = self.b_phi / h2;
            self.h_prev = h2;
            self.n = 2;
        } else {
            self.n = 1;
        }
        self.z1 = z;
        self.h = 0.0;
        self.a_m = 0.0;
        self.b_m = 0.0;
        self.a_phi = 0.0;
        self.b_phi = 0.0;
        out
    }
}

/// Channel indices of [`Chattering::ch`]: vertical velocity, p, q, r.
pub const CH_ZDOT: usize = 0;
/// Channel index of CH_p.
pub const CH_P: usize = 1;
/// Channel index of CH_q.
pub const CH_Q: usize = 2;
/// Channel index of CH_r.
pub const CH_R: usize = 3;

/// The chattering estimator: four RLS channels and their running regressors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chattering {
    cfg: ChatterConfig,
    z: Rls1,
    rates: [Rls2; 3],
    // Regressors of this tick (units of acceleration, per unit deviation).
    phi_z: f32,
    phi_rates: [[f32; 2]; 3],
    // Accumulated since the last correction of the channel.
    acc_rate: [[f32; 2]; 3],
    acc_rate_t: [f32; 3],
    // Ticks accumulated, saturating (only "exactly one" is read: a `u8` is enough).
    acc_rate_n: [u8; 3],
    vert: Vertical,
    // The last regression sample of each channel (phi, y) and whether this tick updated it
    // (bit per channel; [`Chattering::last_samples`] puts them together).
    last: [([f32; 2], f32); 4],
    last_valid: u8,
    dt: f32,
    inv_dt: f32,
    inv_lambda: f32,
}

impl Chattering {
    /// A new estimator (all deviations zero); `dt` is the tick, s.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn new(cfg: ChatterConfig, dt: f32) -> Result<Self, Error> {
        cfg.validate()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::InvalidConfig(Field::Dt));
        }
        Ok(Self::zeroed(cfg, dt))
    }

    /// The estimator runs ([`ChatterConfig::enabled`]; the filter reads it each tick).
    #[inline]
    pub(crate) fn enabled(&self) -> bool {
        self.cfg.enabled
    }

    /// Run from now on ([`ChatterConfig::enabled`]).
    pub(crate) fn enable(&mut self) {
        self.cfg.enabled = true;
    }

    /// [`Chattering::zeroed`] written into `slot` in place (the firmware's set-up stack).
    #[cfg_attr(
        all(target_os = "none", imuguard_size_setup),
        optimize(size),
        inline(never)
    )] // set-up, not the 1 kHz path; its own frame (its constants' temporaries)
    #[allow(unsafe_code)]
    pub(crate) fn zeroed_at(slot: &mut core::mem::MaybeUninit<Self>, cfg: ChatterConfig, dt: f32) {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written (a field added must be added here: the tests build
        // the estimator over two byte patterns and compare).
        unsafe {
            core::ptr::addr_of_mut!((*p).cfg).write(cfg);
            core::ptr::addr_of_mut!((*p).z).write(Rls1::new(cfg.initial_cov));
            core::ptr::addr_of_mut!((*p).rates).write([Rls2::new(cfg.initial_cov); 3]);
            core::ptr::addr_of_mut!((*p).phi_z).write(0.0);
            core::ptr::addr_of_mut!((*p).phi_rates).write([[0.0; 2]; 3]);
            core::ptr::addr_of_mut!((*p).acc_rate).write([[0.0; 2]; 3]);
            core::ptr::addr_of_mut!((*p).acc_rate_t).write([0.0; 3]);
            core::ptr::addr_of_mut!((*p).acc_rate_n).write([0; 3]);
            core::ptr::addr_of_mut!((*p).vert).write(Vertical::default());
            core::ptr::addr_of_mut!((*p).last).write([([0.0; 2], 0.0); 4]);
            core::ptr::addr_of_mut!((*p).last_valid).write(0);
            core::ptr::addr_of_mut!((*p).dt).write(dt);
            core::ptr::addr_of_mut!((*p).inv_dt).write(1.0 / dt);
            core::ptr::addr_of_mut!((*p).inv_lambda).write(1.0 / cfg.forgetting);
        }
    }

    pub(crate) fn zeroed(cfg: ChatterConfig, dt: f32) -> Self {
        Chattering {
            cfg,
            z: Rls1::new(cfg.initial_cov),
            rates: [Rls2::new(cfg.initial_cov); 3],
            phi_z: 0.0,
            phi_rates: [[0.0; 2]; 3],
            acc_rate: [[0.0; 2]; 3],
            acc_rate_t: [0.0; 3],
            acc_rate_n: [0; 3],
            vert: Vertical::default(),
            last: [([0.0; 2], 0.0); 4],
            last_valid: 0,
            dt,
            inv_dt: 1.0 / dt,
            inv_lambda: 1.0 / cfg.forgetting,
        }
    }

    /// Forget all estimates.
    pub fn reset(&mut self) {
        *self = Self::zeroed(self.cfg, self.dt);
    }

    /// Accumulate the regressors of one prediction step from state rates `(p, q, r)`, its
    /// trigonometry and mixer sums (all of the state the prediction started from).
    #[inline]
    pub fn accumulate(
        &mut self,
        g: &Groups,
        trig: &Trig,
        sums: &MixSums,
        pqr: [f32; 3],
        accel_z: f32,
    ) {
        let dt = self.dt;
        let (p, q, r) = (pqr[0], pqr[1], pqr[2]);
        self.phi_z = -g.cl_over_m * trig.c_phi * trig.c_theta * sums[0];
        self.phi_rates = [
            [q * r, g.cl_over_jx * sums[1]],
            [-p * r, g.cl_over_jy * sums[2]],
            [p * q, g.cd_over_jz * sums[3]],
        ];
        for i in 0..3 {
            self.acc_rate[i][0] += dt * self.phi_rates[i][0];
            self.acc_rate[i][1] += dt * self.phi_rates[i][1];
            self.acc_rate_t[i] += dt;
            self.acc_rate_n[i] = self.acc_rate_n[i].saturating_add(1);
        }
        self.vert.accumulate(dt, accel_z, self.phi_z);
        self.last_valid = 0;
    }

    /// A fresh measurement of rate `axis` (0 p, 1 q, 2 r) with a-priori error `e_prior` and the
    /// a-posteriori error `e_post_prev` left at its previous correction. `learn` false only
    /// restarts the accumulation (first measurement, or a rejected one).
    #[inline]
    pub fn rate_measured(&mut self, axis: usize, e_prior: f32, e_post_prev: f32, learn: bool) {
        if axis >= 3 {
            return;
        }
        let t = self.acc_rate_t[axis];
        if learn && t > 0.0 {
            // Measured every tick (the 1 kHz gyro): the regressor is this tick's, no division.
            let (inv, phi) = if self.acc_rate_n[axis] == 1 {
                (self.inv_dt, self.phi_rates[axis])
            } else {
                let inv = 1.0 / t;
                (
                    inv,
                    [self.acc_rate[axis][0] * inv, self.acc_rate[axis][1] * inv],
                )
            };
            let y = ((e_prior - e_post_prev) * inv).clamp(-MAX_OBSERVATION, MAX_OBSERVATION);
            let ok = self.rates[axis].update(phi, y, &self.cfg, self.inv_lambda);
            self.sampled(1 + axis, [phi[0], phi[1]], y, ok);
        }
        self.acc_rate[axis] = [0.0; 2];
        self.acc_rate_t[axis] = 0.0;
        self.acc_rate_n[axis] = 0;
    }

    /// A fresh, finite measurement `z` (m, NED down) of the vertical position.
    #[inline]
    pub fn vertical_measured(&mut self, z: f32) {
        if let Some((phi, y)) = self.vert.sample(z) {
            let ok = self.z.update(phi, y, &self.cfg, self.inv_lambda);
            self.sampled(CH_ZDOT, [phi, 0.0], y, ok);
        }
    }

    /// `Ch = [CH_zdot, CH_p, CH_q, CH_r]` of eq. 6 at the current tick (m/s, rad/s, rad/s,
    /// rad/s per tick).
    ///
    /// Computed on demand from the current estimates and regressors (four dot products), so
    /// the 1 kHz step does not pay for it unless it is read.
    pub fn ch(&self) -> [f32; 4] {
        let dt = self.dt;
        let mut ch = [0.0f32; 4];
        ch[CH_ZDOT] = dt * self.z.theta * self.phi_z;
        for i in 0..3 {
            let th = &self.rates[i].theta;
            ch[1 + i] = dt * (th[0] * self.phi_rates[i][0] + th[1] * self.phi_rates[i][1]);
        }
        // Absurd (finite) states can overflow the products: report 0 rather than inf.
        for c in ch.iter_mut() {
            if !c.is_finite() {
                *c = 0.0;
            }
        }
        ch
    }

    /// Estimated deviations in physical units, given the nominal groups.
    pub fn deviation(&self, g: &Groups) -> ParamDeviation {
        ParamDeviation {
            cl_over_m: self.z.theta * g.cl_over_m,
            j1: self.rates[0].theta[0],
            j2: self.rates[1].theta[0],
            j3: self.rates[2].theta[0],
            cl_over_jx: self.rates[0].theta[1] * g.cl_over_jx,
            cl_over_jy: self.rates[1].theta[1] * g.cl_over_jy,
            cd_over_jz: self.rates[2].theta[1] * g.cd_over_jz,
        }
    }

    /// Relative deviations as estimated: `[d(C_L/m)/(C_L/m), dJ1, dJ2, dJ3, d(C_L/Jx)/(C_L/Jx),
    /// d(C_L/Jy)/(C_L/Jy), d(C_D/Jz)/(C_D/Jz)]`.
    pub fn relative(&self) -> [f32; 7] {
        [
            self.z.theta,
            self.rates[0].theta[0],
            self.rates[1].theta[0],
            self.rates[2].theta[0],
            self.rates[0].theta[1],
            self.rates[1].theta[1],
            self.rates[2].theta[1],
        ]
    }

    /// The regression data of this tick, per channel (`CH_ZDOT`, `CH_P`, `CH_Q`, `CH_R`).
    pub fn last_samples(&self) -> [RegressionSample; 4] {
        let mut out = [RegressionSample::default(); 4];
        for (c, (o, &(phi, y))) in out.iter_mut().zip(self.last.iter()).enumerate() {
            *o = RegressionSample {
                phi,
                y,
                valid: self.last_valid & (1 << c) != 0,
            };
        }
        out
    }

    /// Keep channel `c`'s sample `(phi, y)`, `ok` when it updated the channel.
    #[inline]
    fn sampled(&mut self, c: usize, phi: [f32; 2], y: f32, ok: bool) {
        if let Some(s) = self.last.get_mut(c) {
            *s = (phi, y);
            let bit = 1u8 << c;
            self.last_valid = if ok {
                self.last_valid | bit
            } else {
                self.last_valid & !bit
            };
        }
    }

    /// The RLS state of a rate channel (0 p, 1 q, 2 r).
    pub fn rate_rls(&self, axis: usize) -> Option<&Rls2> {
        self.rates.get(axis)
    }

    /// The RLS state of the vertical channel.
    pub fn vertical_rls(&self) -> &Rls1 {
        &self.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_that_did_not_update_its_channel_is_invalid_and_the_others_keep_theirs() {
        let mut c = Chattering::new(ChatterConfig::default(), 1e-3).unwrap();
        c.sampled(1, [1.0, 2.0], 3.0, true);
        c.sampled(2, [4.0, 5.0], 6.0, true);
        c.sampled(1, [0.5, 0.0], 0.25, false);
        let s = c.last_samples();
        let valid: [bool; 4] = core::array::from_fn(|k| s[k].valid);
        assert_eq!(valid, [false, false, true, false]);
        assert_eq!((s[1].phi, s[1].y), ([0.5, 0.0], 0.25));
        assert_eq!((s[2].phi, s[2].y), ([4.0, 5.0], 6.0));
        // Valid again with the next sample that updates it, and still valid after another.
        c.sampled(1, [1.0, 1.0], 1.0, true);
        assert!(c.last_samples()[1].valid && c.last_samples()[2].valid);
        c.sampled(1, [1.0, 1.0], 1.0, true);
        assert!(c.last_samples()[1].valid && c.last_samples()[2].valid);
    }
}
