//! The INS step test: the accelerometer and the gyro, integrated, against the position fixes
//! (docs/fdi.md, "Slow attacks"). It names a position drift the windowed tests follow.
//!
//! - **An attitude of its own.** The gyro is integrated (Hamilton quaternion, body FRD to world
//!   NED) and pulled towards the flight software's fused attitude over [`TAU_S`]. Its bias is
//!   learned over `TAU_S * KI_TAU`. The fused attitude's fast errors (0.03-0.1 rad on a
//!   multirotor, whose accelerometer sees the thrust and not gravity) stay out; its slow
//!   truth is kept.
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
//! the cross-check's two ([`STAGE_INS`]): the attitude and the filter, then half the slots
//! each. Memory: fixed, [`SLOTS`] slots of 14 floats and the two filters.

use super::{fresh, DetectorConfig, Frame, Sensor};

/// The attitude's pull towards the fused attitude, time constant s.
pub(super) const TAU_S: f32 = 10.0;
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
        let [w, a, b, c] = self.q;
        let dvn = [
            (1.0 - 2.0 * (b * b + c * c)) * dvb[0]
                + 2.0 * (a * b - w * c) * dvb[1]
                + 2.0 * (a * c + w * b) * dvb[2],
            2.0 * (a * b + w * c) * dvb[0]
                + (1.0 - 2.0 * (a * a + c * c)) * dvb[1]
                + 2.0 * (b * c - w * a) * dvb[2],
        ];
        // (Gravity is along NED down: it adds nothing to the horizontal rows.)
        // The attitude: the gyro, less its bias, then the pull towards the fused attitude.
        let mut rot = [0.0; 3];
        for i in 0..3 {
            rot[i] = dth[i] - self.bias[i] * span;
        }
        self.q = rotate(self.q, rot);
        {
            let e = error(self.q, self.fused);
            let (kp, ki) = (span / TAU_S, span / (TAU_S * KI_TAU));
            let mut corr = [0.0; 3];
            for i in 0..3 {
                corr[i] = kp * e[i];
                self.bias[i] -= ki * e[i];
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
        if !fmath::all_finite(&[self.x[0][0], self.x[0][1], self.x[1][0], self.x[1][1]]) {
            // (Whatever came in: start again.)
            self.reset();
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
                self.named = if gv >= ga {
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

/// `q` turned by the small body-frame rotation vector `r` (rad), normalised.
#[inline(never)]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // 50 Hz
fn rotate(q: [f32; 4], r: [f32; 3]) -> [f32; 4] {
    let [w, x, y, z] = q;
    let [hx, hy, hz] = [0.5 * r[0], 0.5 * r[1], 0.5 * r[2]];
    let n = [
        w - x * hx - y * hy - z * hz,
        x + w * hx + y * hz - z * hy,
        y + w * hy - x * hz + z * hx,
        z + w * hz + x * hy - y * hx,
    ];
    let s = n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3];
    let inv = if s > 0.0 { 1.0 / fmath::sqrt(s) } else { 0.0 };
    if !(inv > 0.0 && inv.is_finite()) {
        return [1.0, 0.0, 0.0, 0.0];
    }
    [n[0] * inv, n[1] * inv, n[2] * inv, n[3] * inv]
}

/// The quaternion of the ZYX Euler attitude `e` (roll, pitch, yaw; rad): `q_z q_y q_x`.
#[inline(never)]
fn euler_quat(e: [f32; 3]) -> [f32; 4] {
    let (sr, cr) = fmath::sin_cos(0.5 * e[0]);
    let (sp, cp) = fmath::sin_cos(0.5 * e[1]);
    let (sy, cy) = fmath::sin_cos(0.5 * e[2]);
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// The body-frame rotation vector (rad, small-angle) from `q` to the ZYX Euler attitude `e`.
#[inline]
fn error(q: [f32; 4], e: [f32; 3]) -> [f32; 3] {
    let f = euler_quat(e);
    let [w, x, y, z] = q;
    // conj(q) f
    let ew = w * f[0] + x * f[1] + y * f[2] + z * f[3];
    let ex = w * f[1] - x * f[0] - y * f[3] + z * f[2];
    let ey = w * f[2] + x * f[3] - y * f[0] - z * f[1];
    let ez = w * f[3] - x * f[2] + y * f[1] - z * f[0];
    let s = if ew >= 0.0 { 2.0 } else { -2.0 };
    [s * ex, s * ey, s * ez]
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
        mut attack: impl FnMut(f32, &mut Frame),
    ) -> Vec<(f32, [f32; 2], Sensor)> {
        let mut ins = InsStep::new();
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
    fn the_attitude_follows_the_fused_one_and_learns_the_gyro_bias() {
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
        // 200 s: the bias loop (50 s) has settled on the gyro's constant rate.
        for (b, g) in ins.bias.iter().zip([0.01, -0.02, 0.005]) {
            assert!((b - g).abs() < 2e-4, "{:?}", ins.bias);
        }
        let e = error(ins.q, [0.1, -0.05, 1.0]);
        assert!(e.iter().all(|v| v.abs() < 1e-3), "{e:?}");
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
