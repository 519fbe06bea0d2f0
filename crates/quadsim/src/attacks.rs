//! The attack library in compiled form: what `imuguard.attacks` does to a batch's sensor
//! streams, for one vehicle inside the simulator's block loop (`Loop` ticks in Rust, no
//! Python call per tick).
//!
//! The Python side (`imuguard.attacks.AttackSet.compiled`) resolves each attack to one
//! [`Attack`] per channel it acts on, in the order `AttackSet.apply` applies them, with its
//! parameters already per channel (the resonance's accelerometer amplitude is the accel
//! channel's amplitude). The arithmetic is the Python's, operation for operation, so the two
//! agree bit for bit; the exceptions are the seeded noise of `gyro-noise` and `gps-glitch`,
//! drawn here from the vehicle's own stream rather than from NumPy's batch generator (the
//! same distributions, other draws).
//!
//! Units: SI; gyro rad/s FRD, accelerometer m/s^2 FRD, heading rad, position m NED, motor
//! efficiencies in [0, 1] (PX4 order).

use std::collections::VecDeque;

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::Motors64;

/// A stream an attack acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Gyro, rad/s FRD (3 axes).
    Gyro = 0,
    /// Accelerometer, m/s^2 FRD (3 axes).
    Accel = 1,
    /// Position fix, m NED (3 axes).
    Position = 2,
    /// Heading, rad (1 value).
    Heading = 3,
    /// The truth's motor efficiencies (a physical fault).
    Motors = 4,
}

impl Channel {
    /// The channel of code `c` (the order of `imuguard.attacks.spec.CHANNELS`' sensors:
    /// 0 gyro, 1 accel, 2 position, 3 heading, 4 motors).
    pub fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0 => Channel::Gyro,
            1 => Channel::Accel,
            2 => Channel::Position,
            3 => Channel::Heading,
            4 => Channel::Motors,
            _ => return None,
        })
    }
}

/// What an attack does to its channel's values (the kinds of `imuguard.attacks.spec.KINDS`,
/// their parameters resolved for the channel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// `x += value` (every `-bias` kind, `position-jump`).
    Bias { value: f64 },
    /// `x += rate * ramp_time(tau, rise)` (the ramps and drifts).
    Ramp { rate: f64, rise: f64 },
    /// `x += amplitude * sin(2 pi freq tau + phase)`.
    Resonance {
        amplitude: f64,
        freq: f64,
        phase: f64,
    },
    /// `x += amplitude * (sin(2 pi low tau) + sin(2 pi high tau)) / 2`.
    Rocking { amplitude: f64, low: f64, high: f64 },
    /// `x` frozen at its value at the onset.
    Stuck,
    /// `x = 0`.
    Zero,
    /// `x += sigma * N(0, 1)`.
    Noise { sigma: f64 },
    /// `x` replaced by the genuine reading of `delay` s ago.
    Replay { delay: f64 },
    /// `x += value + wander (Gauss-Markov, sigma wander, time constant tau) + noise * N(0, 1)`.
    Glitch {
        value: f64,
        wander: f64,
        tau: f64,
        noise: f64,
    },
    /// The efficiency of motor `motor` (from 0) multiplied by `efficiency`.
    Motor { motor: usize, efficiency: f64 },
}

impl Kind {
    /// The kind of code `code` with parameters `p` (the compiled form `imuguard.attacks.
    /// AttackSet.compiled` writes): 0 bias `[value]`, 1 ramp `[rate, rise]`, 2 resonance
    /// `[amplitude, freq, phase]`, 3 rocking `[amplitude, low, high]`, 4 stuck, 5 zero,
    /// 6 noise `[sigma]`, 7 replay `[delay]`, 8 glitch `[value, wander, tau, noise]`, 9 motor
    /// `[motor from 0, efficiency]`. None for an unknown code or a motor past the slots.
    pub fn from_code(code: u8, p: [f64; 4]) -> Option<Self> {
        Some(match code {
            0 => Kind::Bias { value: p[0] },
            1 => Kind::Ramp {
                rate: p[0],
                rise: p[1],
            },
            2 => Kind::Resonance {
                amplitude: p[0],
                freq: p[1],
                phase: p[2],
            },
            3 => Kind::Rocking {
                amplitude: p[0],
                low: p[1],
                high: p[2],
            },
            4 => Kind::Stuck,
            5 => Kind::Zero,
            6 => Kind::Noise { sigma: p[0] },
            7 => Kind::Replay { delay: p[0] },
            8 => Kind::Glitch {
                value: p[0],
                wander: p[1],
                tau: p[2],
                noise: p[3],
            },
            9 if p[0] >= 0.0 && p[0] < crate::MAX_ROTORS as f64 && p[0].fract() == 0.0 => {
                Kind::Motor {
                    motor: p[0] as usize,
                    efficiency: p[1],
                }
            }
            _ => return None,
        })
    }
}

/// One attack on one channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attack {
    pub channel: Channel,
    pub kind: Kind,
    /// Onset, s.
    pub start: f64,
    /// End of the window (start + duration; infinite for ever), s.
    pub end: f64,
    /// The axes it touches (the first only for the heading).
    pub axes: [bool; 3],
}

/// The offset of a ramp of unit rate `tau` s after its onset (s): `imuguard.attacks.library.
/// ramp_time`, the same operations.
pub fn ramp_time(tau: f64, rise: f64) -> f64 {
    if rise <= 0.0 || tau >= rise {
        return tau - 0.5 * rise.max(0.0);
    }
    0.5 * tau * tau / rise
}

/// An attack and what it remembers between samples.
#[derive(Clone, Debug)]
struct Live {
    attack: Attack,
    /// `Stuck`: the values at the onset.
    held: Option<[f64; 3]>,
    /// `Replay`: the genuine samples (time, values) of the last `delay` s and one more.
    history: VecDeque<(f64, [f64; 3])>,
    /// `Glitch`: the Gauss-Markov state per axis (m) and the time of the previous sample (s).
    wander: Option<[f64; 3]>,
    last_t: f64,
}

/// One vehicle's attacks.
#[derive(Clone, Debug)]
pub struct Attacks {
    live: Vec<Live>,
    rng: Xoshiro256PlusPlus,
    /// Which channels have an attack (bit = channel code).
    channels: u8,
}

impl Attacks {
    /// The attacks `list` (applied in this order on each channel), their noise drawn from a
    /// stream seeded by `seed`.
    pub fn new(list: &[Attack], seed: u64) -> Self {
        Attacks {
            live: list
                .iter()
                .map(|&attack| Live {
                    attack,
                    held: None,
                    history: VecDeque::new(),
                    wander: None,
                    last_t: 0.0,
                })
                .collect(),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xA076_1D64_78BD_642F),
            channels: list.iter().fold(0, |m, a| m | 1 << a.channel as u8),
        }
    }

    /// Whether any attack acts on `ch`.
    pub fn has(&self, ch: Channel) -> bool {
        self.channels & (1 << ch as u8) != 0
    }

    /// The values a sample of `ch` at `t` (s) reads after the attacks: `x` (3 values; the
    /// first only for the heading) changed in place.
    pub fn apply(&mut self, ch: Channel, t: f64, x: &mut [f64; 3]) {
        if !self.has(ch) {
            return;
        }
        for l in self.live.iter_mut().filter(|l| l.attack.channel == ch) {
            l.apply(t, x, &mut self.rng);
        }
    }

    /// The truth's motor efficiencies at `t` (s): 1, times every active motor fault's.
    pub fn efficiency(&self, t: f64) -> Motors64 {
        let mut e = [1.0; crate::MAX_ROTORS];
        for l in &self.live {
            let a = &l.attack;
            if let Kind::Motor { motor, efficiency } = a.kind {
                if a.start <= t && t < a.end {
                    if let Some(m) = e.get_mut(motor) {
                        *m *= efficiency;
                    }
                }
            }
        }
        e
    }
}

impl Live {
    fn apply(&mut self, t: f64, x: &mut [f64; 3], rng: &mut Xoshiro256PlusPlus) {
        let a = self.attack;
        if let Kind::Replay { delay } = a.kind {
            // The stream as it reaches this attack (after the channel's earlier attacks),
            // kept for `delay` s and one sample more, as the Python's deque.
            self.history.push_back((t, *x));
            while self.history.len() > 1 && self.history[1].0 <= t - delay {
                self.history.pop_front();
            }
        }
        if !(a.start <= t && t < a.end) {
            return;
        }
        let tau = t - a.start;
        let axes = if a.channel == Channel::Heading {
            [true, false, false]
        } else {
            a.axes
        };
        let n = if a.channel == Channel::Heading { 1 } else { 3 };
        match a.kind {
            Kind::Bias { value } => each(x, &axes, n, |v| *v += value),
            Kind::Ramp { rate, rise } => {
                let d = rate * ramp_time(tau, rise);
                each(x, &axes, n, |v| *v += d);
            }
            Kind::Resonance {
                amplitude,
                freq,
                phase,
            } => {
                let d = amplitude * (2.0 * core::f64::consts::PI * freq * tau + phase).sin();
                each(x, &axes, n, |v| *v += d);
            }
            Kind::Rocking {
                amplitude,
                low,
                high,
            } => {
                let two_pi = 2.0 * core::f64::consts::PI;
                let w = 0.5 * ((two_pi * low * tau).sin() + (two_pi * high * tau).sin());
                let d = amplitude * w;
                each(x, &axes, n, |v| *v += d);
            }
            Kind::Stuck => {
                let held = *self.held.get_or_insert(*x);
                for i in 0..n {
                    if axes[i] {
                        x[i] = held[i];
                    }
                }
            }
            Kind::Zero => each(x, &axes, n, |v| *v = 0.0),
            Kind::Noise { sigma } => each(x, &axes, n, |v| {
                let z: f64 = StandardNormal.sample(rng);
                *v += sigma * z
            }),
            Kind::Replay { .. } => {
                let old = self.history.front().map_or(*x, |h| h.1);
                for i in 0..n {
                    if axes[i] {
                        x[i] = old[i];
                    }
                }
            }
            Kind::Glitch {
                value,
                wander,
                tau: tc,
                noise,
            } => {
                let mut w = [0.0; 3];
                match self.wander {
                    None => {
                        for i in 0..n {
                            if axes[i] {
                                let z: f64 = StandardNormal.sample(rng);
                                w[i] = wander * z;
                            }
                        }
                    }
                    Some(prev) => {
                        let dt = (t - self.last_t).max(0.0);
                        let k = (-dt / tc).exp();
                        for i in 0..n {
                            if axes[i] {
                                let z: f64 = StandardNormal.sample(rng);
                                w[i] = k * prev[i] + wander * (1.0 - k * k).sqrt() * z;
                            }
                        }
                    }
                }
                self.wander = Some(w);
                self.last_t = t;
                for i in 0..n {
                    if axes[i] {
                        let z: f64 = StandardNormal.sample(rng);
                        x[i] += value + w[i] + noise * z;
                    }
                }
            }
            Kind::Motor { .. } => {}
        }
    }
}

/// `f` on each chosen axis of the first `n` values.
fn each(x: &mut [f64; 3], axes: &[bool; 3], n: usize, mut f: impl FnMut(&mut f64)) {
    for (v, &on) in x.iter_mut().zip(axes).take(n) {
        if on {
            f(v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attack(kind: Kind, start: f64, end: f64) -> Attack {
        Attack {
            channel: Channel::Gyro,
            kind,
            start,
            end,
            axes: [false, true, false],
        }
    }

    #[test]
    fn a_bias_acts_in_its_window_on_its_axes_only() {
        let mut a = Attacks::new(&[attack(Kind::Bias { value: 0.5 }, 1.0, 2.0)], 0);
        for (t, want) in [(0.999, 0.0), (1.0, 0.5), (1.999, 0.5), (2.0, 0.0)] {
            let mut x = [0.0; 3];
            a.apply(Channel::Gyro, t, &mut x);
            assert_eq!(x, [0.0, want, 0.0], "t = {t}");
        }
        let mut x = [0.0; 3];
        a.apply(Channel::Accel, 1.5, &mut x);
        assert_eq!(x, [0.0; 3], "another channel is untouched");
    }

    #[test]
    fn the_ramped_form_is_continuous_with_a_continuous_slope() {
        assert_eq!(ramp_time(3.0, 0.0), 3.0);
        assert_eq!(ramp_time(1.0, 2.0), 0.25);
        assert_eq!(ramp_time(2.0, 2.0), 1.0);
        assert_eq!(ramp_time(3.0, 2.0), 2.0);
    }

    #[test]
    fn stuck_holds_the_onset_value_and_replay_gives_the_reading_of_delay_ago() {
        let mut s = Attacks::new(&[attack(Kind::Stuck, 0.002, f64::INFINITY)], 0);
        let mut r = Attacks::new(
            &[attack(Kind::Replay { delay: 0.003 }, 0.005, f64::INFINITY)],
            0,
        );
        let mut got = Vec::new();
        for k in 1..=8 {
            let t = k as f64 * 1e-3;
            let mut x = [0.0, k as f64, 0.0];
            s.apply(Channel::Gyro, t, &mut x);
            let mut y = [0.0, k as f64, 0.0];
            r.apply(Channel::Gyro, t, &mut y);
            got.push((x[1], y[1]));
        }
        let held: Vec<f64> = got.iter().map(|g| g.0).collect();
        assert_eq!(held, [1.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]);
        let replayed: Vec<f64> = got.iter().map(|g| g.1).collect();
        assert_eq!(
            replayed[..4],
            [1.0, 2.0, 3.0, 4.0],
            "before the onset: genuine"
        );
        // At t = 5 ms the sample of 2 ms is the oldest kept (3 ms <= 5 - 3 ms is not yet
        // dropped: the deque keeps one sample past the delay).
        assert_eq!(replayed[4..], [2.0, 3.0, 4.0, 5.0]);
    }

    #[test]
    fn noise_has_its_sigma_and_motor_faults_multiply() {
        let mut a = Attacks::new(&[attack(Kind::Noise { sigma: 0.2 }, 0.0, f64::INFINITY)], 7);
        let n = 20_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let mut x = [0.0; 3];
            a.apply(Channel::Gyro, k as f64 * 1e-3, &mut x);
            assert_eq!((x[0], x[2]), (0.0, 0.0));
            s += x[1];
            s2 += x[1] * x[1];
        }
        let sd = (s2 / n as f64 - (s / n as f64).powi(2)).sqrt();
        assert!((sd - 0.2).abs() < 0.01, "sd {sd}");
        let m = |motor, efficiency, start| Attack {
            channel: Channel::Motors,
            kind: Kind::Motor { motor, efficiency },
            start,
            end: f64::INFINITY,
            axes: [true; 3],
        };
        let f = Attacks::new(&[m(1, 0.5, 1.0), m(1, 0.5, 2.0), m(3, 0.0, 0.0)], 0);
        assert_eq!(f.efficiency(0.5)[..4], [1.0, 1.0, 1.0, 0.0]);
        assert_eq!(f.efficiency(1.5)[..4], [1.0, 0.5, 1.0, 0.0]);
        assert_eq!(f.efficiency(2.5)[..4], [1.0, 0.25, 1.0, 0.0]);
        assert!(f.has(Channel::Motors) && !f.has(Channel::Gyro));
    }
}
