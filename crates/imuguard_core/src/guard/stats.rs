//! The estimator's tick and the statistics of its sensor groups: the SVSF predicts with the
//! commands and corrects with the fresh measurements; its windowed residual per group, over
//! the group's nominal, is the group's ratio; and while the actuator test can still decide,
//! it gathers its evidence from the same tick.

use super::{fresh, Frame, Guard, Output, GROUP_RATES};
use svsf_core::{idx, mask, Measurement};

impl<const W: usize, const H: usize> Guard<W, H> {
    /// The estimator step over `dt` s and the per-group statistics of one tick.
    pub(super) fn estimate(&mut self, f: &Frame, ok: u8, out: &mut Output, dt: f32) {
        // The estimator.
        let mut m = Measurement::default();
        if ok & fresh::POSITION != 0 {
            m.z[idx::X..idx::X + 3].copy_from_slice(&f.position);
            m.fresh |= mask::POSITION;
        }
        if ok & fresh::ATTITUDE != 0 {
            m.z[idx::ROLL] = f.attitude[0];
            m.z[idx::PITCH] = f.attitude[1];
            m.fresh |= mask::ROLL_PITCH;
        }
        if ok & fresh::HEADING != 0 {
            m.z[idx::YAW] = f.heading;
            m.fresh |= mask::YAW;
        }
        if ok & fresh::GYRO != 0 {
            m.z[idx::P..idx::P + 3].copy_from_slice(&f.gyro);
            m.fresh |= mask::RATES;
        }
        let before = self.svsf.x_post();
        let rates_before = [before[idx::P], before[idx::Q], before[idx::R]];
        out.report = self.svsf.step_dt(&f.u_prev, &m, dt);

        // Statistics: per group, the windowed squared innovations per measured tick, over the
        // nominal (written out per group: constant indices, no bounds checks).
        // (By state: constant columns, no bounds checks.)
        let r = self.svsf.residual();
        let (s, n) = (|j| r.sum(j), |j| r.count(j) as u32);
        let (x, y, z) = (idx::X, idx::X + 1, idx::X + 2);
        let group = [
            (s(x) + s(y) + s(z), n(x) + n(y) + n(z)),
            (s(idx::ROLL) + s(idx::PITCH), n(idx::ROLL) + n(idx::PITCH)),
            (s(idx::YAW), n(idx::YAW)),
            (
                s(idx::P) + s(idx::Q) + s(idx::R),
                n(idx::P) + n(idx::Q) + n(idx::R),
            ),
        ];
        for (g, (s, c)) in group.iter().enumerate() {
            if *c > 0 {
                let r = s / (*c as f32 * self.cfg.detector.nominal[g]);
                // (NaN cannot come out of the residual's sums; keep the ratio finite anyway.)
                self.ratio[g] = if fmath::finite(r) { r } else { 1.0e30 };
            }
        }

        // The actuator test's evidence, while it can still decide.
        if self.actuator_testing() {
            let d = &self.cfg.detector;
            // (After a motor was named, a run starts with the statistic over its threshold
            // again, not with the bit its fault left held.)
            let run = self.ratio[GROUP_RATES] > d.threshold[GROUP_RATES]
                || (self.detector.anomaly & (1 << GROUP_RATES) != 0 && !self.disturbed);
            if !run {
                self.actuator.clear();
            }
            let prior = self.svsf.x_prior();
            let rates_after = [prior[idx::P], prior[idx::Q], prior[idx::R]];
            self.actuator.update(
                (ok & fresh::GYRO != 0).then_some(&f.gyro),
                &rates_before,
                &rates_after,
                (ok & fresh::ACCEL != 0).then_some(f.accel[2]),
                self.svsf.thrust_accel(),
                run,
                self.svsf.model().dt(),
            );
        }
    }
}
