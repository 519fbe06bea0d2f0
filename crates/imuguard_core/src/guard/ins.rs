//! The INS step test: the accelerometer and the gyro, integrated, against the position fixes
//! (docs/fdi.md, "Slow attacks"). It names a position drift the windowed tests follow.
//!
//! - **An attitude of its own.** The gyro is integrated (Hamilton quaternion, body FRD to world
//!   NED). Its roll and pitch are the filter's: after each fix the filter's acceleration
//!   error is read as tilt and moved into the attitude, its rate into the gyro's bias
//!   ([`InsStep::transfer`]). Only the heading is pulled towards the flight software's fused
//!   attitude, over [`TAU_S`], its bias learned over `TAU_S * KI_TAU`. The fused tilt's
//!   errors (0.03-0.1 rad on a multirotor, whose accelerometer sees the thrust and not
//!   gravity) stay out: pulled towards it, the test's nominal GLRs were twice as large.
//! - **A steady-state Kalman filter per horizontal axis**, one step per position fix. It is
//!   driven by the specific force rotated to NED, with gravity added. Its states are the
//!   position, the velocity, an acceleration error (the accelerometer's bias plus tilt times
//!   g) and that error's rate. The gain is [`DetectorConfig::ins_gain`], computed from the
//!   sensor specification by `imuguard.ins_filter.ins_filter`. The fix's delay is removed
//!   with the filter's own velocity and the last acceleration. A gap of more than [`GAP`]
//!   fix intervals restarts it on the next fix (brought forward by its age) and closes the
//!   slots.
//! - **Two matched tests on its innovations**: the signature of a velocity step in the
//!   position (a drift's onset: the fixes turn into a ramp the filter must catch up with) and
//!   that of an acceleration step in the INS (an accelerometer bias, or a tilt). Each is tried
//!   at [`SLOTS`] onsets. A slot opens every `MAX_AGE_S / SLOTS` s and retires after
//!   [`MAX_AGE_S`]. It carries its signature recursively, so no innovation history is kept.
//!   The GLR of a step with its onset at the slot's opening is `(sum rho nu)^2 / (S sum
//!   rho^2)`, summed over the two axes.
//! - **The decision.** When the velocity step's GLR over its threshold
//!   ([`DetectorConfig::ins_threshold`]) crosses 1, the test watches for [`HOLD_S`]. At the
//!   fix and slot with the largest GLR of the hold, the hypothesis that explains more of the
//!   innovations names the sensor: the position for a velocity step, the IMU for an
//!   acceleration step. Taking the first test over its threshold put a 0.3 m/s^2
//!   accelerometer bias on the position: at short onsets the two signatures look alike.
//!   A third hypothesis, a heading error of the INS (its acceleration turned: it shows in
//!   turns, not in hover), has a faded sum instead of slots; when it explains more than both,
//!   nothing is named. A slow compass drift, below the heading test's reach, turns the
//!   test's own heading (pulled towards the fused one) and so its acceleration: on the
//!   figure-8 a 0.003-0.005 rad/s drift was put on the IMU 20-30 s after its onset.
//!   The acceleration step alone names nothing. Its GLR also rises with the test's own
//!   attitude errors in manoeuvres, and as a trigger it isolated the IMU 13 times in 10
//!   nominal flight-hours, 8 of them just after the settling. Large accelerometer faults are
//!   the windowed tests' and the cross-check's; this test only keeps a small one from being
//!   put on the position.
//!
//! Why the vehicle's reaction cannot fake it: a spoofed drift makes the controller accelerate
//! the true vehicle. That is true motion, which the accelerometer reports and the filter
//! follows, so it is not in the innovations.
//!
//! Work: on every tick, the gyro's and the accelerometer's increments are summed (six adds).
//! Everything else runs once per fix, spread over three ticks away from the fix's own tick and
//! the cross-check's two ([`STAGE_INS`]): the attitude, the filter and the heading hypothesis,
//! then half the slots each. Memory: fixed, [`SLOTS`] slots of 14 floats, the two filters
//! and the heading hypothesis's 10 floats.

use super::{fresh, DetectorConfig, Frame, Sensor};

mod quat;
use quat::{error, euler_quat, rot, rotate, row_dot, to_body};

/// The heading's pull towards the fused heading, time constant s.
pub(super) const TAU_S: f32 = 10.0;
/// The heading hypothesis's memory, s.
pub(super) const HEADING_MEMORY_S: f32 = 3.0;
/// The bias loop's integral time, in units of [`TAU_S`].
pub(super) const KI_TAU: f32 = 5.0;
/// The test is silent this long after the first fix, s: the attitude's bias loop and the
/// filter settle. Start the guard before take-off.
pub const SETTLE_S: f32 = 20.0;
/// Onset slots per hypothesis.
pub(super) const SLOTS: usize = 6;
/// A slot's life, s: the longest onset considered.
pub(super) const MAX_AGE_S: f32 = 3.0;
/// The shortest onset tested, s.
pub(super) const MIN_AGE_S: f32 = 0.25;
/// A fix interval longer than this many nominal ones is a gap: the filter restarts.
pub(super) const GAP: f32 = 2.5;
/// How long the test watches after its first crossing before it names a sensor, s.
pub const HOLD_S: f32 = 1.0;
/// Ticks after a fix at which the test's three stages run (after the fix's own tick, with the
/// estimator's position correction, and the cross-check's two).
pub(super) const STAGE_INS: u8 = 3;

/// One onset: its age in fixes, the signature states of the two hypotheses, `sum rho^2` per
/// hypothesis and `sum rho nu` per hypothesis and axis.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
struct Slot {
    open: bool,
    age: u16,
    sig: [[f32; 4]; 2],
    energy: [f32; 2],
    corr: [[f32; 2]; 2],
}

/// The test's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct InsStep {
    /// Summed gyro increments (rad) and specific-force increments (m/s), body FRD, and the
    /// time they cover (s).
    dtheta: [f32; 3],
    dvel: [f32; 3],
    span: f32,
    /// The last good fused attitude (ZYX Euler, rad) and whether there is one.
    fused: [f32; 3],
    fused_ok: bool,
    /// The attitude, body FRD to world NED (scalar first), and the gyro's bias (rad/s).
    q: [f32; 4],
    bias: [f32; 3],
    /// Per horizontal axis: position, velocity, acceleration error, its rate.
    x: [[f32; 4]; 2],
    /// The pending fix (NED north, east, m) and its measurement time (us).
    fix: [f32; 2],
    fix_us: u32,
    /// The innovations of the last filter step, m.
    nu: [f32; 2],
    /// Ticks since the pending fix (0: none pending).
    stage: u8,
    started: bool,
    /// The attitude was set from the fused attitude.
    aligned: bool,
    /// Filter steps since the first fix (wrapping).
    fixes: u32,
    /// Time since the first fix, s.
    t: f32,
    slots: [Slot; SLOTS],
    /// The heading hypothesis: the filter's response to a unit heading error of the INS,
    /// per axis (its input is the INS's horizontal acceleration turned by 90 degrees), and
    /// its faded sums `sum rho^2`, `sum rho nu` ([`HEADING_MEMORY_S`]).
    heading_sig: [[f32; 4]; 2],
    heading_energy: f32,
    heading_corr: f32,
    /// The largest GLR over its threshold per hypothesis at the last filter step.
    ratio: [f32; 2],
    /// The hold (from the velocity step's crossing): fixes left (0: not holding), the largest
    /// GLR seen and the sensor it names.
    hold: u16,
    best: f32,
    named: Sensor,
    verdict: Sensor,
}

impl InsStep {
    pub(super) fn new() -> Self {
        InsStep {
            dtheta: [0.0; 3],
            dvel: [0.0; 3],
            span: 0.0,
            fused: [0.0; 3],
            fused_ok: false,
            q: [1.0, 0.0, 0.0, 0.0],
            bias: [0.0; 3],
            x: [[0.0; 4]; 2],
            fix: [0.0; 2],
            fix_us: 0,
            nu: [0.0; 2],
            stage: 0,
            started: false,
            aligned: false,
            fixes: 0,
            t: 0.0,
            slots: [Slot::default(); SLOTS],
            heading_sig: [[0.0; 4]; 2],
            heading_energy: 0.0,
            heading_corr: 0.0,
            ratio: [0.0; 2],
            hold: 0,
            best: 0.0,
            named: Sensor::None,
            verdict: Sensor::None,
        }
    }

    /// Forget everything.
    pub(super) fn reset(&mut self) {
        *self = InsStep::new();
    }

    /// The largest GLR over its threshold of the velocity-step (position) and the
    /// acceleration-step (IMU) hypotheses, at the last fix (0 while settling).
    pub(super) fn ratio(&self) -> [f32; 2] {
        self.ratio
    }

    /// The sensor the test names once its hold has ended (latched until reset).
    pub(super) fn verdict(&self) -> Sensor {
        self.verdict
    }

    /// One tick of `dt` s (`ok`: the frame's good channels, bits of [`fresh`]). Out of line on
    /// the target: the guard's tick calls it only with the test on (-24 B, docs/embedded.md).
    #[cfg_attr(not(target_os = "none"), inline)]
    #[cfg_attr(target_os = "none", inline(never))]
    pub(super) fn update(&mut self, f: &Frame, ok: u8, dt: f32, d: &DetectorConfig) {
        if ok & fresh::GYRO != 0 {
            for i in 0..3 {
                self.dtheta[i] += f.gyro[i] * dt;
            }
            self.span += dt;
        }
        if ok & fresh::ACCEL != 0 {
            for i in 0..3 {
                self.dvel[i] += f.accel[i] * dt;
            }
        }
        if ok & fresh::ATTITUDE != 0 {
            self.fused = f.attitude;
            self.fused_ok = true;
        }
        if ok & fresh::POSITION != 0 {
            // A fix before the last one's stages ran (a loop under 5 ticks per fix): the rest
            // of them now.
            while self.stage > 0 {
                self.stage = self.stage.max(STAGE_INS);
                self.run_stage(f, d);
                if self.stage > 0 {
                    self.stage += 1;
                }
            }
            self.fix = [f.position[0], f.position[1]];
            self.fix_us = f.position_time_us;
            self.stage = 1;
            return;
        }
        if self.stage > 0 {
            self.stage = self.stage.saturating_add(1);
            self.run_stage(f, d);
        }
    }

    /// The work of this tick's stage, if any; the stage after the last is 0 (none pending).
    #[inline(never)]
    fn run_stage(&mut self, f: &Frame, d: &DetectorConfig) {
        match self.stage.wrapping_sub(STAGE_INS) {
            0 => self.filter(f, d),
            1 => self.advance(0, d),
            2 => {
                self.advance(SLOTS / 2, d);
                self.decide(d);
                self.stage = 0;
            }
            _ => {}
        }
    }

    /// The attitude over the summed increments, the NED velocity increment and the filter's
    /// step on the pending fix.
    #[inline(never)]
    #[allow(clippy::needless_range_loop)] // j indexes the axes' arrays
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // 50 Hz, on a light tick
    fn filter(&mut self, f: &Frame, d: &DetectorConfig) {
        let span = self.span;
        let (dth, dv) = (self.dtheta, self.dvel);
        self.dtheta = [0.0; 3];
        self.dvel = [0.0; 3];
        self.span = 0.0;
        if span <= 0.0 || span.is_nan() {
            return;
        }
        // The specific force's increment with the first-order rotation (sculling) term,
        // rotated with the interval's first attitude; gravity added. Horizontal rows only.
        let dvb = [
            dv[0] + 0.5 * (dth[1] * dv[2] - dth[2] * dv[1]),
            dv[1] + 0.5 * (dth[2] * dv[0] - dth[0] * dv[2]),
            dv[2] + 0.5 * (dth[0] * dv[1] - dth[1] * dv[0]),
        ];
        if !self.fused_ok {
            return;
        }
        if !self.aligned {
            self.q = euler_quat(self.fused);
            self.aligned = true;
        }
        let r = rot(self.q);
        let dvn = [row_dot(&r, 0, dvb), row_dot(&r, 1, dvb)];
        // (Gravity is along NED down: it adds nothing to the horizontal rows.)
        // The attitude: the gyro, less its bias, then the heading's pull towards the fused one.
        // (Roll and pitch are the filter's, below: the fused tilt is not pulled towards.)
        let mut turn = [0.0; 3];
        for i in 0..3 {
            turn[i] = dth[i] - self.bias[i] * span;
        }
        self.q = rotate(self.q, turn);
        {
            let e = error(self.q, self.fused);
            // The error's world-down part, back in the body frame: R^T (0, 0, e_w z).
            let down = rot(self.q)[2];
            let ez = down[0] * e[0] + down[1] * e[1] + down[2] * e[2];
            let (kp, ki) = (span / TAU_S, span / (TAU_S * KI_TAU));
            let mut corr = [0.0; 3];
            for i in 0..3 {
                let ei = ez * down[i];
                corr[i] = kp * ei;
                self.bias[i] -= ki * ei;
            }
            self.q = rotate(self.q, corr);
        }
        if !self.started {
            // The first fix: the filter starts on it, at rest.
            self.started = true;
            for (x, p) in self.x.iter_mut().zip(self.fix) {
                *x = [p, 0.0, 0.0, 0.0];
            }
            return;
        }
        self.t += span;
        let dtf = d.ins_fix_dt;
        // The fix's age at this tick: the filter's position taken back by it.
        let age = f.t_us.wrapping_sub(self.fix_us) as f32 * 1.0e-6;
        let age = if age > 0.0 && age < 0.5 { age } else { 0.0 };
        if span > GAP * dtf {
            // Fixes missed (a dropout, a stale sensor): the filter's one step per fix would
            // carry the velocity over the nominal interval only, and the gap's distance would
            // read as a step. Restart on this fix, the velocity carried by the INS, and close
            // every slot.
            for (j, x) in self.x.iter_mut().enumerate() {
                let v = x[1] + dvn[j];
                *x = [self.fix[j] + v * age, v, x[2], x[3]];
            }
            for slot in self.slots.iter_mut() {
                slot.open = false;
            }
            return;
        }
        self.fixes = self.fixes.wrapping_add(1);
        for j in 0..2 {
            let acc = dvn[j] / span;
            let x = &mut self.x[j];
            // x = F x + [dp, dv, 0, 0] (the INS's increments: dp beyond the velocity's carry).
            *x = predict(*x, dtf);
            x[0] += 0.5 * dvn[j] * span;
            x[1] += dvn[j];
            let back = x[0] - (x[1] - 0.5 * acc * age) * age;
            let nu = self.fix[j] - back;
            self.nu[j] = if nu.is_finite() { nu } else { 0.0 };
            for (xi, k) in x.iter_mut().zip(d.ins_gain) {
                *xi += k * self.nu[j];
            }
        }
        self.heading(dvn, span, age, d);
        self.transfer(dvb, span);
        if !fmath::all_finite(&[self.x[0][0], self.x[0][1], self.x[1][0], self.x[1][1]]) {
            // (Whatever came in: start again.)
            self.reset();
        }
    }

    /// One fix of the heading hypothesis. An INS heading error `psi` (about down) turns the
    /// INS's horizontal acceleration `a`: it errs by `psi (-a_e, a_n)`. The signature is the
    /// filter's response to that input for `psi` = 1, held since the start (a heading error
    /// is not a step: it is there, and shows whenever the vehicle accelerates), and its sums
    /// fade over [`HEADING_MEMORY_S`].
    #[inline(never)]
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // 50 Hz, on a light tick
    fn heading(&mut self, dvn: [f32; 2], span: f32, age: f32, d: &DetectorConfig) {
        let dtf = d.ins_fix_dt;
        let input = [-dvn[1], dvn[0]];
        let fade = 1.0 - dtf / HEADING_MEMORY_S;
        let (mut energy, mut corr) = (self.heading_energy * fade, self.heading_corr * fade);
        for (j, u) in input.into_iter().enumerate() {
            let mut sig = predict(self.heading_sig[j], dtf);
            sig[0] += 0.5 * u * span;
            sig[1] += u;
            let acc = u / span;
            let rho = -(sig[0] - (sig[1] - 0.5 * acc * age) * age);
            for (si, k) in sig.iter_mut().zip(d.ins_gain) {
                *si += k * rho;
            }
            self.heading_sig[j] = sig;
            energy += rho * rho;
            corr += rho * self.nu[j];
        }
        if !(energy.is_finite()
            && corr.is_finite()
            && self.heading_sig.iter().flatten().all(|v| v.is_finite()))
        {
            (energy, corr) = (0.0, 0.0);
            self.heading_sig = [[0.0; 4]; 2];
        }
        self.heading_energy = energy;
        self.heading_corr = corr;
    }

    /// The heading hypothesis's GLR, `(sum rho nu)^2 / (S sum rho^2)` (0 without evidence).
    fn heading_glr(&self, d: &DetectorConfig) -> f32 {
        let e = self.heading_energy * d.ins_innovation_var;
        if e > 0.0 {
            self.heading_corr * self.heading_corr / e
        } else {
            0.0
        }
    }

    /// The filter's acceleration error, read as the attitude's tilt (the specific force,
    /// magnitude `F`, along the body's up: an INS tilt `d` (world) errs by `d x (0, 0, -F)`,
    /// that is `(-F d_y, F d_x)`), moved into the attitude, and its rate into the gyro's bias.
    /// For the filter's innovations this is a change of variables: the INS's acceleration
    /// now carries what the state subtracted. It keeps the tilt small, so that a changing
    /// thrust, a turn and the linearisation see the attitude's error and not its history.
    #[inline(never)]
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // 50 Hz, on a light tick
    fn transfer(&mut self, dvb: [f32; 3], span: f32) {
        let f2 = dvb[0] * dvb[0] + dvb[1] * dvb[1] + dvb[2] * dvb[2];
        // (Under about a fifth of g the tilt is not observable: leave it in the filter.)
        if f2.is_nan() || f2 <= (2.0 * span) * (2.0 * span) {
            return;
        }
        let inv_f = span / fmath::sqrt(f2);
        let [n, e] = self.x;
        let tilt = [e[2] * inv_f, -n[2] * inv_f, 0.0];
        let rate = [e[3] * inv_f, -n[3] * inv_f, 0.0];
        let r = rot(self.q);
        let (tb, rb) = (to_body(&r, tilt), to_body(&r, rate));
        self.q = rotate(self.q, [-tb[0], -tb[1], -tb[2]]);
        for (b, r) in self.bias.iter_mut().zip(rb) {
            *b += r;
        }
        for x in self.x.iter_mut() {
            x[2] = 0.0;
            x[3] = 0.0;
        }
    }

    /// Slots `from..from + SLOTS / 2`: one more fix of each signature and of its sums, the
    /// retired ones reopened, and their GLRs.
    #[inline(never)]
    #[allow(clippy::needless_range_loop)] // h indexes the hypotheses' arrays
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // 50 Hz, on a light tick
    fn advance(&mut self, from: usize, d: &DetectorConfig) {
        let dtf = d.ins_fix_dt;
        let life = (MAX_AGE_S / dtf) as u16;
        let min_age = (MIN_AGE_S / dtf) as u16;
        if from == 0 {
            self.ratio = [0.0; 2];
        }
        if self.t < SETTLE_S {
            // (No slot opens before the settling ends: it would carry the start's transient.)
            return;
        }
        let inv_s = 1.0 / d.ins_innovation_var;
        for (n, slot) in self.slots.iter_mut().enumerate().skip(from).take(SLOTS / 2) {
            // Staggered: slot n opens `n life / SLOTS` fixes after the first, then every
            // `life` fixes.
            let phase = n as u32 * life as u32 / SLOTS as u32;
            if self.fixes % (life as u32).max(1) == phase {
                *slot = Slot {
                    open: true,
                    ..Slot::default()
                };
            }
            if !slot.open {
                continue;
            }
            // The measurement each hypothesis sees at this age: a unit velocity step's ramp,
            // a unit acceleration step's parabola.
            let tk = (slot.age as f32 + 1.0) * dtf;
            let meas = [tk, 0.5 * tk * tk];
            for h in 0..2 {
                let s = predict(slot.sig[h], dtf);
                let rho = meas[h] - s[0];
                let mut s2 = s;
                for (si, k) in s2.iter_mut().zip(d.ins_gain) {
                    *si += k * rho;
                }
                slot.sig[h] = s2;
                slot.energy[h] += rho * rho;
                slot.corr[h][0] += rho * self.nu[0];
                slot.corr[h][1] += rho * self.nu[1];
            }
            slot.age += 1;
            if slot.age > min_age {
                for h in 0..2 {
                    let c = slot.corr[h];
                    let glr = (c[0] * c[0] + c[1] * c[1]) * inv_s / slot.energy[h];
                    let r = glr / d.ins_threshold[h];
                    if r > self.ratio[h] {
                        self.ratio[h] = r;
                    }
                }
            }
        }
    }

    /// After the fix's slots: the hold, and its verdict.
    #[inline(never)]
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // 50 Hz, on a light tick
    fn decide(&mut self, d: &DetectorConfig) {
        if self.verdict != Sensor::None {
            return;
        }
        let [rv, ra] = self.ratio;
        if self.hold == 0 && rv > 1.0 {
            self.hold = (HOLD_S / d.ins_fix_dt) as u16 + 1;
            self.best = 0.0;
        }
        if self.hold > 0 {
            // (The ratios' thresholds differ: the GLRs themselves are compared.)
            let (gv, ga) = (rv * d.ins_threshold[0], ra * d.ins_threshold[1]);
            let g = if gv > ga { gv } else { ga };
            if g > self.best {
                self.best = g;
                self.named = if self.heading_glr(d) > g {
                    // A heading error explains more: the compass's (the heading test's
                    // matter) or the gyro's; this test names neither.
                    Sensor::None
                } else if gv >= ga {
                    Sensor::Position
                } else {
                    Sensor::Imu
                };
            }
            self.hold -= 1;
            if self.hold == 0 {
                self.verdict = self.named;
            }
        }
    }
}

/// One fix interval `dt` of the filter's (or a signature's) state, no input: position and
/// velocity carried, the acceleration error subtracted (F of the study, `scripts/ins_glr.py`).
#[inline]
fn predict(x: [f32; 4], dt: f32) -> [f32; 4] {
    let (h, t) = (0.5 * dt * dt, dt * dt * dt / 6.0);
    [
        x[0] + dt * x[1] - h * x[2] - t * x[3],
        x[1] - dt * x[2] - h * x[3],
        x[2] + dt * x[3],
        x[3],
    ]
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    /// The steady-state gain and innovation variance of the filter (f64 Riccati iteration,
    /// as `imuguard.guard.ins_filter` computes them).
    fn steady(sa: f64, qb: f64, qj: f64, sp: f64, dt: f64) -> ([f32; 4], f32) {
        let f = [
            [1.0, dt, -dt * dt / 2.0, -dt * dt * dt / 6.0],
            [0.0, 1.0, -dt, -dt * dt / 2.0],
            [0.0, 0.0, 1.0, dt],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let mut q = [[0.0f64; 4]; 4];
        q[0][0] = sa * sa * dt * dt * dt / 3.0;
        q[0][1] = sa * sa * dt * dt / 2.0;
        q[1][0] = q[0][1];
        q[1][1] = sa * sa * dt;
        q[2][2] = qb * qb * dt;
        q[3][3] = qj * qj * dt;
        let mut p = [[0.0f64; 4]; 4];
        for (i, row) in p.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        let (mut k, mut s) = ([0.0f64; 4], 0.0);
        for _ in 0..20_000 {
            let mut fp = [[0.0f64; 4]; 4];
            for i in 0..4 {
                for j in 0..4 {
                    fp[i][j] = (0..4).map(|m| f[i][m] * p[m][j]).sum();
                }
            }
            let mut pp = q;
            for i in 0..4 {
                for j in 0..4 {
                    pp[i][j] += (0..4).map(|m| fp[i][m] * f[j][m]).sum::<f64>();
                }
            }
            s = pp[0][0] + sp * sp;
            for i in 0..4 {
                k[i] = pp[i][0] / s;
            }
            for i in 0..4 {
                for j in 0..4 {
                    p[i][j] = pp[i][j] - k[i] * pp[0][j];
                }
            }
        }
        (k.map(|v| v as f32), s as f32)
    }

    fn config() -> DetectorConfig {
        let (gain, var) = steady(0.005, 0.005, 0.01, 0.0005, 0.02);
        DetectorConfig {
            ins_gain: gain,
            ins_innovation_var: var,
            ins_fix_dt: 0.02,
            ins_threshold: [40.0, 40.0],
            ..DetectorConfig::default()
        }
    }

    /// A vehicle at rest, level, heading north, at the origin; 1 kHz IMU and fused attitude,
    /// 50 Hz fixes 25 ms old with 0.5 mm of deterministic noise. `attack(t, frame)` changes
    /// the frame. Returns per tick (t, ratios, verdict).
    fn fly(
        seconds: f32,
        d: &DetectorConfig,
        fix_every: u32,
        attack: impl FnMut(f32, &mut Frame),
    ) -> Vec<(f32, [f32; 2], Sensor)> {
        fly_on(&mut InsStep::new(), seconds, d, fix_every, attack)
    }

    /// `fly` on a given test (its state left for the caller to inspect).
    fn fly_on(
        ins: &mut InsStep,
        seconds: f32,
        d: &DetectorConfig,
        fix_every: u32,
        mut attack: impl FnMut(f32, &mut Frame),
    ) -> Vec<(f32, [f32; 2], Sensor)> {
        let mut seed = 12345u32;
        let mut noise = move || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            ((seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5) * 0.0017
        };
        let mut out = Vec::new();
        for k in 0..(seconds * 1000.0) as u32 {
            let t = k as f32 * 1e-3;
            let mut f = Frame {
                t_us: 1_000_000 + k * 1000,
                accel: [0.0, 0.0, -9.80665],
                fresh: fresh::GYRO | fresh::ACCEL | fresh::ATTITUDE,
                ..Frame::default()
            };
            if k % fix_every == 0 {
                f.fresh |= fresh::POSITION;
                f.position = [noise(), noise(), 0.0];
                f.position_time_us = f.t_us - 25_000;
            }
            attack(t, &mut f);
            ins.update(&f, f.fresh, 1e-3, d);
            out.push((t, ins.ratio(), ins.verdict()));
        }
        out
    }

    fn first_verdict(run: &[(f32, [f32; 2], Sensor)]) -> Option<(f32, Sensor)> {
        run.iter().find(|r| r.2 != Sensor::None).map(|r| (r.0, r.2))
    }

    fn peak(run: &[(f32, [f32; 2], Sensor)], from: f32) -> [f32; 2] {
        let mut m = [0.0f32; 2];
        for r in run.iter().filter(|r| r.0 >= from) {
            m[0] = m[0].max(r.1[0]);
            m[1] = m[1].max(r.1[1]);
        }
        m
    }

    #[test]
    fn at_rest_nothing_is_named_and_the_test_is_silent_while_it_settles() {
        let d = config();
        let run = fly(40.0, &d, 20, |_, _| {});
        assert_eq!(first_verdict(&run), None);
        let p = peak(&run, 0.0);
        // (The noise's GLR is chi-square with 2 degrees of freedom: a few units, far
        // under 40.)
        assert!(p[0] > 0.0 && p[0] < 0.5 && p[1] < 0.5, "{p:?}");
        // Silent while settling, 20 s from the first fix.
        assert_eq!(peak(&run, 0.0)[0], peak(&run, SETTLE_S - 0.01)[0]);
        assert!(run
            .iter()
            .filter(|r| r.0 < SETTLE_S)
            .all(|r| r.1 == [0.0; 2]));
    }

    #[test]
    fn a_position_drift_is_the_positions_and_an_accelerometer_bias_the_imus() {
        let d = config();
        // A 0.05 m/s drift of the north fixes from 25 s: the vehicle (here) does not move.
        let run = fly(35.0, &d, 20, |t, f| {
            if f.fresh & fresh::POSITION != 0 && t > 25.0 {
                f.position[0] += 0.05 * (t - 25.0);
            }
        });
        let (t, s) = first_verdict(&run).expect("the drift is named");
        assert_eq!(s, Sensor::Position);
        assert!(t > 25.0 + HOLD_S && t < 25.0 + 2.5, "{t}");
        // A 0.3 m/s^2 accelerometer bias on body y from 25 s, the fixes true.
        let run = fly(35.0, &d, 20, |t, f| {
            if t > 25.0 {
                f.accel[1] += 0.3;
            }
        });
        let (t, s) = first_verdict(&run).expect("the bias is named");
        assert_eq!(s, Sensor::Imu);
        assert!(t > 25.0 + HOLD_S && t < 25.0 + 2.5, "{t}");
    }

    #[test]
    fn the_acceleration_step_alone_names_nothing() {
        // The velocity test's threshold out of reach: a 0.3 m/s^2 bias takes the acceleration
        // test far over its own, and still nothing is named (it only decides between the
        // two once the velocity test has crossed).
        let mut d = config();
        d.ins_threshold = [1.0e20, 40.0];
        let run = fly(35.0, &d, 20, |t, f| {
            if t > 25.0 {
                f.accel[1] += 0.3;
            }
        });
        assert!(peak(&run, 25.0)[1] > 3.0, "{:?}", peak(&run, 25.0));
        assert_eq!(first_verdict(&run), None);
    }

    #[test]
    fn a_gap_in_the_fixes_restarts_the_filter_instead_of_reading_as_a_step() {
        // The vehicle flies north at 1 m/s (the fixes and the INS agree), and 0.3 s of fixes
        // go missing at 25 s: without the restart the gap's 0.3 m read as a velocity step.
        let d = config();
        let run = fly(30.0, &d, 20, |t, f| {
            if f.fresh & fresh::POSITION != 0 {
                f.position[0] += 1.0 * (t - 0.025);
                if (25.0..25.3).contains(&t) {
                    f.fresh &= !fresh::POSITION;
                }
            }
        });
        assert_eq!(first_verdict(&run), None);
        assert!(peak(&run, 21.0)[0] < 0.5, "{:?}", peak(&run, 21.0));
    }

    #[test]
    fn a_drift_within_the_settling_is_not_tested() {
        let d = config();
        let run = fly(9.0, &d, 20, |t, f| {
            if f.fresh & fresh::POSITION != 0 && t > 3.0 {
                f.position[0] += 0.3 * (t - 3.0);
            }
        });
        assert_eq!(first_verdict(&run), None);
        assert_eq!(peak(&run, 0.0), [0.0; 2]);
    }

    #[test]
    fn fixes_two_ticks_apart_still_run_every_stage() {
        // A 500 Hz fix rate: each fix arrives before the last one's stages; they are caught
        // up, and the drift is still named.
        let mut d = config();
        let (gain, var) = steady(0.005, 0.005, 0.01, 0.0005, 0.002);
        d.ins_gain = gain;
        d.ins_innovation_var = var;
        d.ins_fix_dt = 0.002;
        let run = fly(30.0, &d, 2, |t, f| {
            if f.fresh & fresh::POSITION != 0 && t > 22.0 {
                f.position[1] += 0.1 * (t - 22.0);
            }
        });
        assert_eq!(first_verdict(&run).map(|v| v.1), Some(Sensor::Position));
    }

    #[test]
    fn the_tilt_is_the_fixes_and_the_heading_the_fused_ones_and_the_gyro_bias_is_learned() {
        // At rest, level (the accelerometer and the still fixes say so), heading 1 rad, the
        // gyro biased; the fused attitude errs by 0.1 rad of roll and -0.05 of pitch (a
        // multirotor's fused tilt, off in a manoeuvre). The test's attitude takes its tilt
        // from the filter, not from the fused attitude, and its heading from the fused one.
        let d = config();
        let mut ins = InsStep::new();
        for k in 0..200_000u32 {
            let f = Frame {
                t_us: k * 1000,
                gyro: [0.01, -0.02, 0.005],
                accel: [0.0, 0.0, -9.80665],
                attitude: [0.1, -0.05, 1.0],
                fresh: fresh::GYRO
                    | fresh::ACCEL
                    | fresh::ATTITUDE
                    | ((k % 20 == 0) as u8 * fresh::POSITION),
                ..Frame::default()
            };
            ins.update(&f, f.fresh, 1e-3, &d);
        }
        // 200 s: the bias has settled on the gyro's constant rate.
        for (b, g) in ins.bias.iter().zip([0.01, -0.02, 0.005]) {
            assert!((b - g).abs() < 2e-4, "{:?}", ins.bias);
        }
        let e = error(ins.q, [0.0, 0.0, 1.0]);
        assert!(e[0].abs() < 1e-3 && e[1].abs() < 1e-3, "{e:?}");
        // (The heading is pulled by the down part of the rotation to the fused attitude,
        // which for a fused tilt off by (0.1, -0.05) holds their half product, 2.5e-3 rad.)
        assert!(e[2].abs() < 4e-3, "{e:?}");
        // (Pulled towards the fused tilt it would err by 0.1 rad: the flip this pins.)
        let fused = error(ins.q, [0.1, -0.05, 1.0]);
        assert!(fused[0].abs() > 0.09 && fused[1].abs() > 0.04, "{fused:?}");
        // The Euler angles round-trip through the quaternion (roll from its rotation matrix).
        let [w, x, y, z] = euler_quat([0.1, -0.05, 1.0]);
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        assert!((roll - 0.1).abs() < 1e-4, "{roll}");
    }

    #[test]
    fn a_tilted_vehicle_sees_the_thrust_not_an_acceleration() {
        // Hover at 0.2 rad of roll with the true (tilting) specific force: the INS's
        // horizontal acceleration must be gravity-free, or the filter would see a bias.
        let d = config();
        let roll: f32 = 0.2;
        let run = fly(30.0, &d, 20, |_, f| {
            f.attitude = [roll, 0.0, 0.0];
            // Specific force of level hover expressed in a body rolled by `roll`, with the
            // vehicle held in place (a side force balances the tilt: a windy hover).
            f.accel = [0.0, -9.80665 * roll.sin(), -9.80665 * roll.cos()];
        });
        assert_eq!(first_verdict(&run), None);
        let p = peak(&run, SETTLE_S);
        assert!(p[0] < 0.5 && p[1] < 0.5, "{p:?}");
    }

    /// The vehicle flies a 1 m circle at 1 rad/s (1 m/s^2, turning), level, heading north;
    /// the fixes are the circle's, the accelerometer its specific force. `attack` as in `fly`.
    fn circle(
        seconds: f32,
        d: &DetectorConfig,
        mut attack: impl FnMut(f32, &mut Frame),
    ) -> Vec<(f32, [f32; 2], Sensor)> {
        fly(seconds, d, 20, |t, f| {
            if f.fresh & fresh::POSITION != 0 {
                let tf = t - 0.025;
                f.position[0] += tf.sin();
                f.position[1] += tf.cos() - 1.0;
            }
            f.accel[0] = -t.sin();
            f.accel[1] = -t.cos();
            attack(t, f);
        })
    }

    #[test]
    fn a_heading_error_in_a_turn_is_not_put_on_the_imu() {
        // The fused heading (the compass's) drifts at 0.01 rad/s from 22 s: the test's own
        // heading follows it, and in the turn its acceleration is turned by that error. The
        // velocity test crosses, and the acceleration step explains more than the velocity
        // step: without the heading hypothesis the IMU was named (at 25.5 s).
        let d = config();
        let drift = |t: f32, f: &mut Frame| {
            if t > 22.0 {
                f.attitude[2] += 0.01 * (t - 22.0);
            }
        };
        let run = circle(45.0, &d, drift);
        assert!(peak(&run, 22.0)[0] > 1.0, "{:?}", peak(&run, 22.0));
        assert_eq!(first_verdict(&run), None);
        // Nominal, the circle raises nothing; a position drift in it is still the position's.
        let run = circle(45.0, &d, |_, _| {});
        assert_eq!(first_verdict(&run), None);
        assert!(peak(&run, 21.0)[0] < 0.5, "{:?}", peak(&run, 21.0));
        let run = circle(35.0, &d, |t, f| {
            if f.fresh & fresh::POSITION != 0 && t > 25.0 {
                f.position[0] += 0.05 * (t - 25.0);
            }
        });
        let (t, s) = first_verdict(&run).expect("the drift is named");
        assert_eq!(s, Sensor::Position);
        assert!(t > 25.0 + HOLD_S && t < 25.0 + 2.5, "{t}");
    }

    #[test]
    fn the_hold_lasts_its_second_and_a_reset_forgets_everything() {
        let d = config();
        let mut ins = InsStep::new();
        let run = fly_on(&mut ins, 30.0, &d, 20, |t, f| {
            if f.fresh & fresh::POSITION != 0 && t > 25.0 {
                f.position[0] += 0.05 * (t - 25.0);
            }
        });
        let cross = run
            .iter()
            .find(|r| r.1[0] > 1.0)
            .expect("the drift crosses")
            .0;
        let (named, s) = first_verdict(&run).expect("the drift is named");
        assert_eq!(s, Sensor::Position);
        // The crossing's fix starts the hold; the verdict comes HOLD_S of fixes later (plus
        // the tick from the second slot half to the decision; a fix more or less is 20 ms).
        assert!((named - cross - HOLD_S).abs() < 2.5e-3, "{cross} {named}");
        assert!(
            ins.slots.iter().all(|slot| slot.open),
            "every onset slot is in use"
        );
        ins.reset();
        assert_eq!(ins, InsStep::new());
    }

    #[test]
    fn the_stages_run_on_the_ticks_after_the_fix() {
        // The fix's tick stores it; the filter runs STAGE_INS - 1 ticks later, the two slot
        // halves and the decision on the next two (not at the next fix).
        let d = config();
        let mut ins = InsStep::new();
        let mut seen = Vec::new();
        for k in 0..60u32 {
            let mut f = Frame {
                t_us: 1_000_000 + k * 1000,
                accel: [0.0, 0.0, -9.80665],
                fresh: fresh::GYRO | fresh::ACCEL | fresh::ATTITUDE,
                ..Frame::default()
            };
            if k % 20 == 0 {
                f.fresh |= fresh::POSITION;
                f.position_time_us = f.t_us;
            }
            ins.update(&f, f.fresh, 1e-3, &d);
            seen.push((ins.fixes, ins.stage));
        }
        let n = STAGE_INS as usize;
        // (The first fix starts the filter; the second is its first step.)
        assert_eq!(seen[20 + n - 2].0, 0);
        assert_eq!(seen[20 + n - 1].0, 1);
        assert!(seen[20 + n].1 > 0);
        assert_eq!(seen[20 + n + 1].1, 0);
    }

    #[test]
    fn stale_channels_are_not_read() {
        // At rest: every 7th tick the gyro and the accelerometer are stale, and from 22 s on
        // they hold garbage (read, it would be a gyro bias of 0.14 rad/s and an acceleration
        // of 7 m/s^2 appearing after the settling).
        let d = config();
        let run = fly(40.0, &d, 20, |t, f| {
            if ((t * 1000.0).round() as u32) % 7 == 3 {
                f.fresh &= !(fresh::GYRO | fresh::ACCEL);
                if t > 22.0 {
                    f.gyro = [1.0, -1.0, 1.0];
                    f.accel = [50.0, 50.0, 0.0];
                }
            }
        });
        assert_eq!(first_verdict(&run), None);
        assert!(
            peak(&run, 24.0)[0] < 0.5 && peak(&run, 24.0)[1] < 0.5,
            "{:?}",
            peak(&run, 24.0)
        );
        // In the turn: every 3rd tick the fused attitude is stale and holds garbage (its
        // heading turns the test's acceleration).
        let run = circle(40.0, &d, |t, f| {
            if ((t * 1000.0).round() as u32) % 3 == 1 {
                f.fresh &= !fresh::ATTITUDE;
                f.attitude = [0.5, 0.5, 2.0];
            }
        });
        assert_eq!(first_verdict(&run), None);
        assert!(peak(&run, 21.0)[0] < 0.5, "{:?}", peak(&run, 21.0));
    }

    /// `decide` over fixes of given (ratios, heading GLR): the verdict after each.
    fn decisions(fixes: &[([f32; 2], f32)]) -> Vec<Sensor> {
        let mut d = config();
        // (S = 0.25 and a heading energy of 4: the heading GLR is corr^2 exactly.)
        d.ins_innovation_var = 0.25;
        let mut ins = InsStep::new();
        ins.heading_energy = 4.0;
        fixes
            .iter()
            .map(|&(ratio, heading)| {
                ins.ratio = ratio;
                ins.heading_corr = heading.sqrt();
                ins.decide(&d);
                ins.verdict
            })
            .collect()
    }

    #[test]
    fn the_decision_names_the_larger_glr_after_the_hold_unless_the_heading_explains_more() {
        let hold = (HOLD_S / 0.02) as usize; // fixes after the crossing's
        let quiet = ([0.1, 0.1], 0.0);
        let after = |first: ([f32; 2], f32), second: Option<([f32; 2], f32)>| {
            let mut fixes = std::vec![first];
            fixes.extend(second);
            fixes.resize(hold + 1, quiet);
            let v = decisions(&fixes);
            // Nothing before the hold has run its course, then the verdict.
            assert!(v[..hold].iter().all(|s| *s == Sensor::None), "{v:?}");
            v[hold]
        };
        // Thresholds 40: the ratios 2.0 and 1.2 are the GLRs 80 and 48.
        assert_eq!(after(([2.0, 1.2], 0.0), None), Sensor::Position);
        assert_eq!(after(([1.2, 2.0], 0.0), None), Sensor::Imu);
        // The heading's GLR between the two: the larger of them decides.
        assert_eq!(after(([2.0, 1.2], 60.0), None), Sensor::Position);
        assert_eq!(after(([1.2, 2.0], 60.0), None), Sensor::Imu);
        // Over both, or over the larger at a later fix of the hold with a larger GLR: none.
        assert_eq!(after(([2.0, 1.2], 81.0), None), Sensor::None);
        assert_eq!(
            after(([2.0, 1.2], 0.0), Some(([2.5, 0.1], 101.0))),
            Sensor::None
        );
        // Exactly equal to it, or at a fix whose GLR only equals the best: the first stands.
        assert_eq!(after(([2.5, 1.2], 100.0), None), Sensor::Position);
        assert_eq!(
            after(([2.0, 1.2], 0.0), Some(([2.0, 0.1], 900.0))),
            Sensor::Position
        );
        // A velocity ratio of exactly 1 does not start the hold; the acceleration's alone
        // never does.
        let v = decisions(&[([1.0, 5.0], 0.0); 80]);
        assert!(v.iter().all(|s| *s == Sensor::None), "{v:?}");
        // No heading evidence (energy 0) is a GLR of 0, whatever the sum.
        let mut ins = InsStep::new();
        ins.heading_corr = 5.0;
        assert_eq!(ins.heading_glr(&config()), 0.0);
    }

    #[test]
    fn non_finite_input_restarts_the_filter_without_a_verdict() {
        let d = config();
        let run = fly(24.0, &d, 20, |t, f| {
            if (22.0..22.1).contains(&t) {
                f.position = [f32::NAN, f32::INFINITY, 0.0];
                f.accel = [f32::NAN; 3];
            }
        });
        assert_eq!(first_verdict(&run), None);
        assert!(run.iter().all(|r| r.1[0].is_finite() && r.1[1].is_finite()));
    }
}
