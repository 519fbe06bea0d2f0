//! The detector: the anomaly counters (persistence and hysteresis per group), the chattering
//! bits and the rule that names the isolated sensor (see the module docs of [`super`]).

use super::{
    DetectorConfig, DetectorKind, Rule, Sensor, Settings, ANOMALY_HEADING_DRIFT, GROUPS,
    GROUP_CROSS, GROUP_HEADING, GROUP_POSITION, GROUP_RATES, GROUP_ROLL_PITCH,
};

/// The tests with an anomaly bit: the groups, then the long-window heading test.
const TESTS: usize = GROUPS + 1;

/// How long the long-window heading test's anomaly must stand before it names the compass,
/// s. The test compares the compass with the gyro, so a failing gyro crosses it too: a zeroed
/// gyro lets the vehicle turn, and the heading test rose 25 ms before the rates test did. A
/// slow heading drift loses nothing by waiting (0.005 rad at 0.01 rad/s); the fast tests
/// decide first. The test's own smoothing time ([`super::drift`]).
pub(super) const DRIFT_HOLD_S: f32 = 0.5;

/// `seconds` in ticks of `dt` (s), rounded, at least 1 and at most `u16::MAX` (the guard keeps
/// [`DRIFT_HOLD_S`] so: 500 ticks at 1 kHz, 200 at 400 Hz, 125 at 250 Hz).
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
pub(super) fn ticks_of(seconds: f32, dt: f32) -> u16 {
    let n = seconds / dt + 0.5;
    if n >= u16::MAX as f32 {
        u16::MAX
    } else if n >= 1.0 {
        n as u16
    } else {
        1
    }
}

/// Per group: consecutive ticks over the threshold and below half of it, the anomaly bits;
/// the rule's decision counter, the length of the current anomalous run and, per axis, the
/// ticks since the chattering last left its band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Detector {
    over: [u16; TESTS],
    under: [u16; TESTS],
    pub(super) anomaly: u8,
    /// Bit per test: settled, its anomaly bit clear and its over-count 0. A settled test's
    /// tick not over its threshold changes neither: it is skipped (its under-count, read
    /// only to clear a set bit, is not kept then).
    settled: u8,
    deciding: u16,
    /// Ticks since the current run of over-threshold ticks began (for the trusted start).
    pub(super) run: u16,
    chatter_age: [u16; 3],
    /// Ticks the rates and the heading anomaly bits have been set with the statistic at
    /// least half its threshold (for `imu_confirm`).
    rates_for: u16,
    heading_for: u16,
    /// Ticks the long-window heading test's anomaly bit has been set (for [`DRIFT_HOLD_S`]).
    drift_for: u16,
    /// Ticks the cross-check anomaly has lasted with no anomaly of the position, heading
    /// and rates tests (the roll/pitch group may be anomalous), and of those, the ticks its
    /// statistic was over the threshold (for `cross_impulse` and `cross_persist`).
    cross_len: u16,
    cross_for: u16,
    /// The current cross-check anomaly rose before the current roll/pitch one.
    cross_led: bool,
    /// Set by the guard while a motor fault's aftermath bends the fused attitude (its
    /// `disturbed`): the slow-attack rules, which read the fused attitude over seconds, are
    /// not taken.
    pub(super) slow_off: bool,
    /// A cross-check anomaly that led and cleared within `cross_impulse` ticks, with no
    /// position, heading or rates anomaly beside it (those isolate first), ended this tick:
    /// a jump of the position the vehicle did not make.
    cross_impulse: bool,
    /// The rule of the last sensor [`Detector::isolate`] named (set with each name; stale
    /// after a tick that named none).
    pub(super) rule: Rule,
}

impl Detector {
    pub(super) fn new() -> Self {
        Detector {
            over: [0; TESTS],
            under: [0; TESTS],
            anomaly: 0,
            settled: 0,
            deciding: 0,
            run: 0,
            chatter_age: [u16::MAX; 3],
            rates_for: 0,
            heading_for: 0,
            drift_for: 0,
            cross_len: 0,
            cross_for: 0,
            cross_led: false,
            slow_off: false,
            cross_impulse: false,
            rule: Rule::None,
        }
    }

    /// Forget everything.
    pub(super) fn reset(&mut self) {
        *self = Detector::new();
    }

    /// The chattering bits (p, q, r) of `chatter` against `bands`: a sample beyond its band
    /// counts for the next `window` ticks.
    #[inline]
    pub(super) fn chattering(&mut self, chatter: &[f32; 3], bands: &[f32; 3], window: u16) -> u8 {
        let mut chattering = 0u8;
        for (i, (age, (c, band))) in self
            .chatter_age
            .iter_mut()
            .zip(chatter.iter().zip(bands.iter()))
            .enumerate()
        {
            *age = if c.abs() > *band {
                0
            } else {
                age.saturating_add(1)
            };
            if *age < window {
                chattering |= 1 << i;
            }
        }
        chattering
    }

    /// [`Detector::test`], but for a settled test not over its threshold (NaN is not), whose
    /// tick changes none of its bits or over-count: skipped. Returns whether `r` is over.
    // (Apart from `test`: merged into it, the M4's worst tick rose from 2,440 to 2,480.)
    #[inline(always)]
    fn tick<const G: usize>(&mut self, r: f32, thr: f32, d: &DetectorConfig) -> bool {
        let over = r > thr;
        if self.settled & (1 << G) != 0 && !over {
            return false;
        }
        self.test::<G>(r, thr, d)
    }

    /// Test `G`'s tick (a group, or the long-window heading test): its statistic `r` over
    /// `thr` for `persist` consecutive ticks raises its bit, below half of it for `release`
    /// clears it. Returns whether `r` is over.
    #[inline(always)]
    fn test<const G: usize>(&mut self, r: f32, thr: f32, d: &DetectorConfig) -> bool {
        const { assert!(G < TESTS) };
        let bit = 1u8 << G;
        if r > thr {
            self.over[G] = self.over[G].saturating_add(1);
            self.under[G] = 0;
            self.settled &= !bit;
            if self.over[G] >= d.persist {
                self.anomaly |= bit;
            }
            true
        } else {
            self.over[G] = 0;
            if r < 0.5 * thr {
                self.under[G] = self.under[G].saturating_add(1);
                if self.under[G] >= d.release {
                    self.anomaly &= !bit;
                }
            } else {
                self.under[G] = 0;
            }
            if self.anomaly & bit == 0 {
                self.settled |= bit;
            }
            false
        }
    }

    /// One tick of the anomaly bits from the group ratios and the heading drift's.
    #[inline]
    pub(super) fn update(&mut self, ratio: &[f32; GROUPS], drift: f32, d: &DetectorConfig) {
        // (Each test written out, its index a constant: no loop on the 1 kHz path.)
        let th = &d.threshold;
        let mut any_over =
            self.tick::<GROUP_POSITION>(ratio[GROUP_POSITION], th[GROUP_POSITION], d);
        any_over |= self.tick::<GROUP_ROLL_PITCH>(ratio[GROUP_ROLL_PITCH], th[GROUP_ROLL_PITCH], d);
        any_over |= self.tick::<GROUP_HEADING>(ratio[GROUP_HEADING], th[GROUP_HEADING], d);
        any_over |= self.tick::<GROUP_RATES>(ratio[GROUP_RATES], th[GROUP_RATES], d);
        any_over |= self.tick::<GROUP_CROSS>(ratio[GROUP_CROSS], th[GROUP_CROSS], d);
        any_over |= self.tick::<ANOMALY_HEADING_DRIFT>(drift, d.heading_drift_threshold, d);
        self.drift_for = if self.anomaly & (1 << ANOMALY_HEADING_DRIFT) != 0 {
            self.drift_for.saturating_add(1)
        } else {
            0
        };
        // How long the anomaly has been up with its statistic still at least half its
        // threshold (the hysteresis hold after the statistic fell does not count).
        // (Only with `imu_confirm` set: the presets' 1 kHz tick does not pay for it.)
        if d.imu_confirm > 0 {
            let held = |g: usize, n: u16| {
                if self.anomaly & (1 << g) != 0 && ratio[g] >= 0.5 * d.threshold[g] {
                    n.saturating_add(1)
                } else {
                    0
                }
            };
            self.rates_for = held(GROUP_RATES, self.rates_for);
            self.heading_for = held(GROUP_HEADING, self.heading_for);
        }
        // (Only with `cross_persist` set, and only while a cross-check anomaly runs or has
        // just ended: the nominal tick pays one test.)
        let cross = self.anomaly & (1 << GROUP_CROSS) != 0;
        self.cross_impulse = false;
        if d.cross_persist > 0 && (cross || self.cross_len > 0) {
            let rp = self.anomaly & (1 << GROUP_ROLL_PITCH) != 0;
            let others = self.anomaly & !((1 << GROUP_CROSS) | (1 << GROUP_ROLL_PITCH)) != 0;
            // A cross-check anomaly that led, lasted less than `cross_impulse` ticks with no
            // other test beside it and cleared.
            self.cross_impulse =
                !cross && self.cross_len > 0 && self.cross_led && self.cross_len < d.cross_impulse;
            if cross && self.cross_len == 0 {
                // The cross-check's anomaly rises: did the fused attitude move first?
                self.cross_led = !rp;
            }
            if cross && !others {
                self.cross_len = self.cross_len.saturating_add(1);
                if ratio[GROUP_CROSS] > d.threshold[GROUP_CROSS] {
                    self.cross_for = self.cross_for.saturating_add(1);
                }
            } else {
                self.cross_len = 0;
                self.cross_for = 0;
            }
        }
        self.run = if any_over || self.anomaly != 0 {
            self.run.saturating_add(1)
        } else {
            0
        };
    }

    /// The sensor the rule of `d` names this tick from the anomaly bits, the `ratio`s and the
    /// `chattering` bits (None: not isolated, or not yet).
    #[inline]
    #[allow(clippy::needless_range_loop)] // g indexes the ratios and the thresholds
    pub(super) fn isolate(
        &mut self,
        s: &Settings,
        ratio: &[f32; GROUPS],
        chattering: u8,
    ) -> Sensor {
        // (The settings whole, not the detector's and the hold apart: a fifth argument went
        // on the stack, one SysTick count more on the M4's worst tick.)
        let (d, drift_hold) = (&s.detector, s.drift_hold);
        let a = match d.kind {
            DetectorKind::Innovation => self.anomaly,
            // The baselines read the estimator's residuals only.
            _ => self.anomaly & !(1 << GROUP_CROSS) & !(1 << ANOMALY_HEADING_DRIFT),
        };
        if a == 0 {
            self.deciding = 0;
            // (The cross-check impulse is named on the tick its anomaly cleared.)
            return if d.kind == DetectorKind::Innovation && self.cross_impulse && !self.slow_off {
                self.rule = Rule::CrossImpulse;
                Sensor::Position
            } else {
                Sensor::None
            };
        }
        let has = |g: usize| a & (1 << g) != 0;
        match d.kind {
            DetectorKind::Innovation => {
                // With `imu_confirm`, a rates anomaly needs the roll/pitch or cross-check
                // group beside it, or to last `imu_confirm` ticks; until then (and while a
                // heading anomaly waits as long) nothing is isolated.
                let agreed = has(GROUP_ROLL_PITCH) || has(GROUP_CROSS);
                // (With `imu_confirm` 0 no count is below it: nothing waits.)
                let waiting = (has(GROUP_RATES) && !agreed && self.rates_for < d.imu_confirm)
                    || (has(GROUP_HEADING) && self.heading_for < d.imu_confirm);
                if waiting {
                    Sensor::None
                } else if has(GROUP_RATES) {
                    self.rule = Rule::Rates;
                    Sensor::Imu
                } else if has(GROUP_POSITION) {
                    self.rule = Rule::Position;
                    Sensor::Position
                } else if has(GROUP_HEADING)
                    || (has(ANOMALY_HEADING_DRIFT)
                        && self.drift_for >= drift_hold
                        && !self.slow_off
                        && !has(GROUP_ROLL_PITCH))
                {
                    // (The heading drift, once it has stood DRIFT_HOLD_S: the compass
                    // denies a rotation the gyro saw. Beside a roll/pitch anomaly the gyro may
                    // be the one that is wrong: the rules below decide.)
                    self.rule = if has(GROUP_HEADING) {
                        Rule::Heading
                    } else {
                        Rule::HeadingDrift
                    };
                    Sensor::Compass
                } else if self.cross_impulse && !self.slow_off {
                    // The position-derived attitude jumped away from the fused attitude before
                    // the fused attitude moved, and came back: the position's acceleration
                    // had an impulse the vehicle did not make (a spoofed drift's onset).
                    self.rule = Rule::CrossImpulse;
                    Sensor::Position
                } else if d.cross_persist > 0 && self.cross_for >= d.cross_persist {
                    // The fused attitude has disagreed with the position-derived one, over the
                    // threshold, for `cross_persist` ticks with nothing else anomalous: a slow
                    // drift of the accelerometer or the gyro bending the fused attitude.
                    self.rule = Rule::CrossPersist;
                    Sensor::Imu
                } else if has(GROUP_ROLL_PITCH)
                    && has(GROUP_CROSS)
                    && !(d.cross_persist > 0 && self.cross_led)
                {
                    self.deciding = self.deciding.saturating_add(1);
                    if self.deciding >= d.confirm {
                        self.rule = Rule::AttitudeCross;
                        Sensor::Imu
                    } else {
                        Sensor::None
                    }
                } else {
                    self.deciding = 0;
                    Sensor::None
                }
            }
            DetectorKind::Paper => {
                // Chattering develops after the residual has jumped: watch it for `confirm`
                // ticks from the anomaly on before deciding (IMU as soon as it shows).
                self.deciding = self.deciding.saturating_add(1);
                if chattering != 0 {
                    self.rule = Rule::PaperChattering;
                    Sensor::Imu
                } else if self.deciding < d.confirm {
                    Sensor::None
                } else if has(GROUP_HEADING) && !has(GROUP_POSITION) {
                    self.rule = Rule::PaperHeading;
                    Sensor::Compass
                } else {
                    self.rule = Rule::PaperPosition;
                    Sensor::Position
                }
            }
            DetectorKind::ResidualOnly => {
                let mut best = (0.0f32, Sensor::None);
                for g in 0..GROUP_CROSS {
                    if !has(g) {
                        continue;
                    }
                    let score = ratio[g] / d.threshold[g];
                    let s = match g {
                        GROUP_POSITION => Sensor::Position,
                        GROUP_HEADING => Sensor::Compass,
                        _ => Sensor::Imu,
                    };
                    if best.1 == Sensor::None || score > best.0 {
                        best = (score, s);
                    }
                }
                self.rule = Rule::LargestRatio;
                best.1
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The heading test's hold is a time: the same 0.5 s at every loop rate, kept by `reset`.
    #[test]
    fn the_drift_hold_is_half_a_second_at_every_rate() {
        assert_eq!(ticks_of(DRIFT_HOLD_S, 1e-3), 500);
        assert_eq!(ticks_of(DRIFT_HOLD_S, 2.5e-3), 200);
        assert_eq!(ticks_of(DRIFT_HOLD_S, 4e-3), 125);
        // Rounded, at least one tick, saturated.
        assert_eq!((ticks_of(0.0026, 1e-3), ticks_of(1e-6, 4e-3)), (3, 1));
        assert_eq!(ticks_of(1e9, 1e-3), u16::MAX);
    }

    /// The counts as written before settled tests were skipped: per test, consecutive ticks
    /// over and under half the threshold, a bit each.
    struct Reference {
        over: [u16; TESTS],
        under: [u16; TESTS],
        anomaly: u8,
        run: u16,
    }

    impl Reference {
        #[allow(clippy::needless_range_loop)] // g indexes the counts, the bits and r
        fn update(&mut self, r: &[f32; TESTS], d: &DetectorConfig) {
            let mut any_over = false;
            for g in 0..TESTS {
                let thr = if g < GROUPS {
                    d.threshold[g]
                } else {
                    d.heading_drift_threshold
                };
                if r[g] > thr {
                    any_over = true;
                    self.over[g] = self.over[g].saturating_add(1);
                    self.under[g] = 0;
                    if self.over[g] >= d.persist {
                        self.anomaly |= 1 << g;
                    }
                } else {
                    self.over[g] = 0;
                    if r[g] < 0.5 * thr {
                        self.under[g] = self.under[g].saturating_add(1);
                        if self.under[g] >= d.release {
                            self.anomaly &= !(1 << g);
                        }
                    } else {
                        self.under[g] = 0;
                    }
                }
            }
            self.run = if any_over || self.anomaly != 0 {
                self.run.saturating_add(1)
            } else {
                0
            };
        }
    }

    /// Skipping the settled tests' quiet ticks changes no bit: against the plain counts,
    /// over random runs of quiet, middling, over-threshold and NaN statistics, at several
    /// persistence and release counts (0 included), and with the release changed in flight.
    #[test]
    fn skipping_settled_quiet_tests_gives_the_plain_counts_bits() {
        let mut seed = 0x2545_f491u32;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        let (mut shortcuts, mut skipped) = (0, 0);
        for (persist, release) in [(3, 20), (1, 0), (1, 1), (5, 3), (2, 60)] {
            let mut d = DetectorConfig {
                persist,
                release,
                ..DetectorConfig::default()
            };
            let mut det = Detector::new();
            let mut reference = Reference {
                over: [0; TESTS],
                under: [0; TESTS],
                anomaly: 0,
                run: 0,
            };
            // Long quiet stretches (so the tests settle), with bursts.
            let mut level = 0.1f32;
            for k in 0..20_000u32 {
                if next() % 97 == 0 {
                    level = [0.1, 0.3, 0.55, 0.9, 1.5, f32::NAN][(next() % 6) as usize];
                }
                if k == 10_000 {
                    d.release = d.release.saturating_mul(2).saturating_add(1);
                }
                let mut r = [0.0f32; TESTS];
                for (g, v) in r.iter_mut().enumerate() {
                    let thr = if g < GROUPS {
                        d.threshold[g]
                    } else {
                        d.heading_drift_threshold
                    };
                    // One test at the level, the others mostly quiet (0.55 and 0.9: between half the
                    // threshold and it, where a clear bit stays clear).
                    let own = if next() % TESTS as u32 == g as u32 {
                        level
                    } else {
                        0.1
                    };
                    *v = own * thr * (0.9 + 0.2 * (next() % 1000) as f32 / 1000.0);
                }
                let ratio = [r[0], r[1], r[2], r[3], r[4]];
                let all_settled = det.settled == (1 << TESTS) - 1;
                skipped += (0..TESTS).filter(|g| det.settled & (1 << g) != 0).count();
                det.update(&ratio, r[GROUPS], &d);
                reference.update(&r, &d);
                shortcuts += all_settled as u32;
                assert_eq!(det.anomaly, reference.anomaly, "tick {k}");
                assert_eq!(det.run, reference.run, "tick {k}");
                assert_eq!(det.over, reference.over, "tick {k}");
            }
        }
        // Tests were skipped, and often all of them.
        assert!(
            shortcuts > 10_000 && skipped > 6 * 10_000,
            "{shortcuts} {skipped}"
        );
    }

    /// The shortcut is taken: a settled test's tick not over its threshold leaves its counts
    /// as they were (its under-count too); an over tick of one test counts it alone.
    #[test]
    fn a_settled_tests_tick_not_over_is_skipped() {
        let d = DetectorConfig::default();
        let thr = |g: usize| {
            if g < GROUPS {
                d.threshold[g]
            } else {
                d.heading_drift_threshold
            }
        };
        let mut det = Detector::new();
        let at = |f: f32| -> [f32; TESTS] { core::array::from_fn(|g| f * thr(g)) };
        let step = |det: &mut Detector, r: [f32; TESTS]| {
            det.update(&[r[0], r[1], r[2], r[3], r[4]], r[GROUPS], &d);
        };
        step(&mut det, at(0.1));
        assert_eq!(det.settled, (1 << TESTS) - 1);
        for g in 0..TESTS {
            let under = det.under;
            // Quiet, then between half the threshold and it, then exactly at it: skipped.
            for f in [0.1, 0.9, 1.0] {
                let mut r = at(0.1);
                r[g] = f * thr(g);
                step(&mut det, r);
                assert_eq!(det.under, under, "test {g} at {f}");
            }
            // Over: counted, unsettled, and only that test.
            let mut r = at(0.1);
            r[g] = 1.5 * thr(g);
            step(&mut det, r);
            assert_eq!(det.over[g], 1, "test {g}");
            assert_eq!(det.settled, ((1 << TESTS) - 1) & !(1 << g), "test {g}");
            assert_eq!(det.under[g], 0);
            for h in (0..TESTS).filter(|&h| h != g) {
                assert_eq!(det.under[h], under[h], "test {h} beside {g}");
            }
            // Back under: settled again (its bit never rose: persist is 3).
            step(&mut det, at(0.1));
            assert_eq!(det.settled, (1 << TESTS) - 1);
        }
    }
}
