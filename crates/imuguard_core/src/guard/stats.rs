//! The estimator's tick and the statistics of its sensor groups: the SVSF predicts with the
//! commands and corrects with the fresh measurements; its windowed residual per group, over
//! the group's nominal, is the group's ratio; and while the actuator test can still decide,
//! it gathers its evidence from the same tick.

use super::{
    fresh, Frame, Guard, Output, GROUP_HEADING, GROUP_POSITION, GROUP_RATES, GROUP_ROLL_PITCH,
};
use svsf_core::residual::{GROUP_STATES, SENSOR_GROUPS};
use svsf_core::{idx, mask, Measurement};

// The estimator's residual columns are the guard's first groups, in order.
const _: () = {
    assert!(SENSOR_GROUPS == GROUP_RATES + 1);
    assert!(GROUP_STATES[GROUP_POSITION] == mask::POSITION);
    assert!(GROUP_STATES[GROUP_ROLL_PITCH] == mask::ROLL_PITCH);
    assert!(GROUP_STATES[GROUP_HEADING] == mask::YAW);
    assert!(GROUP_STATES[GROUP_RATES] == mask::RATES);
};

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

        // Statistics: per group, the windowed squared innovations per measurement, over the
        // nominal (the residual's columns are the groups, `GROUP_POSITION` to `GROUP_RATES`).
        let r = self.svsf.residual();
        for (g, (s, c)) in r.sums().iter().zip(r.counts()).enumerate() {
            if *c > 0 {
                if let (Some(ratio), Some(nominal)) =
                    (self.ratio.get_mut(g), self.cfg.detector.nominal.get(g))
                {
                    let v = s / (*c as f32 * nominal);
                    // (NaN cannot come out of the residual's sums; keep the ratio finite.)
                    *ratio = if fmath::finite(v) { v } else { 1.0e30 };
                }
            }
        }

        // The actuator test's evidence, while it can still decide.
        if self.actuator_testing() {
            let run = self.actuator_run();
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
