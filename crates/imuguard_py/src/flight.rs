//! The simulator's block loop: a block of ticks of every vehicle's whole closed loop
//! (truth and sensors, attacks, guard, controller, logging) in one call, with the GIL
//! released and one vehicle per thread task for the whole block (`Sim.run_block`).
//!
//! One tick of one vehicle, in this order (the order of the per-tick Python loop,
//! `imuguard.sim.runner`, which it reproduces bit for bit but for the attacks' seeded noise):
//! motor faults -> physics (truth RK4 + sensors) -> attacks on gyro, accelerometer, and a
//! fresh heading and fix -> impact bookkeeping -> guard -> re-allocation -> controller ->
//! the log row, every `record_every` ticks and at the flight's last tick.

use quadsim::attacks::{Attack, Attacks, Channel, Kind};
use quadsim::sim::{Loop, Readings};
use quadsim::Motors64;

use crate::guard::{AttitudeClock, GuardTick};
use crate::layout::{bus, cols, control, diag, feedback, record};
use crate::sim::{override_of, reference_of, write_bus, write_control};

/// An attack as Python compiles it (`imuguard.attacks.AttackSet.compiled`): `(channel, kind,
/// start s, end s, axes bits, params)`.
pub type CompiledAttack = (u8, u8, f64, f64, u8, [f64; 4]);

/// The attack of a [`CompiledAttack`], or why not.
pub fn attack_of(t: &CompiledAttack) -> Result<Attack, String> {
    let &(ch, kind, start, end, axes, p) = t;
    let channel = Channel::from_code(ch).ok_or_else(|| format!("unknown channel code {ch}"))?;
    let kind = Kind::from_code(kind, p).ok_or_else(|| format!("bad attack kind {kind} {p:?}"))?;
    Ok(Attack {
        channel,
        kind,
        start,
        end,
        axes: [axes & 1 != 0, axes & 2 != 0, axes & 4 != 0],
    })
}

/// What one vehicle's flight carries from tick to tick beside its loop and guard.
pub struct Flight {
    bus: [f64; bus::WIDTH],
    /// The commands and fused attitude of the last tick (zeros before the first, as the
    /// Python loop's `out`).
    out: [f64; control::WIDTH],
    feedback: [f64; feedback::WIDTH],
    diag: [f64; diag::WIDTH],
    /// The truth's motor efficiencies now, and the ones the controller was told.
    efficiency: Motors64,
    known: Motors64,
    /// First time of a ground contact faster than the crash limit, s (NaN: none).
    pub impact_time: f64,
    attacks: Attacks,
}

/// A ground contact faster than this is a crash, m/s (`imuguard.sim.runner.CRASH_IMPACT`).
pub const CRASH_IMPACT: f64 = 1.0;

impl Flight {
    /// A flight with `attacks` (their noise seeded by `seed`).
    pub fn new(attacks: &[Attack], seed: u64) -> Self {
        Flight {
            bus: [0.0; bus::WIDTH],
            out: [0.0; control::WIDTH],
            feedback: [0.0; feedback::WIDTH],
            diag: [0.0; diag::WIDTH],
            efficiency: [1.0; svsf_core::MAX_ROTORS],
            known: [1.0; svsf_core::MAX_ROTORS],
            impact_time: f64::NAN,
            attacks: Attacks::new(attacks, seed),
        }
    }

    /// One tick at `t` (s) under `wind` (m/s NED) and the reference row `reference`.
    pub fn tick(
        &mut self,
        l: &mut Loop,
        guard: Option<(&mut GuardTick<'_>, AttitudeClock)>,
        t: f64,
        wind: &[f64; 3],
        reference: &[f64],
        reallocate: bool,
    ) {
        if self.attacks.has(Channel::Motors) {
            let e = self.attacks.efficiency(t);
            if e != self.efficiency {
                self.efficiency = e;
                l.set_efficiency(&e);
            }
        }
        // The readings, attacked in place, then the bus row once (the guard's frame and the
        // log read it; the controller takes the readings themselves).
        let mut r = l.physics(wind);
        let a = &mut self.attacks;
        a.apply(Channel::Gyro, t, &mut r.gyro);
        a.apply(Channel::Accel, t, &mut r.accel);
        if r.heading_fresh && a.has(Channel::Heading) {
            let mut h = [r.heading, 0.0, 0.0];
            a.apply(Channel::Heading, t, &mut h);
            r.heading = h[0];
        }
        if r.position_fresh {
            a.apply(Channel::Position, t, &mut r.position);
        }
        let b = &mut self.bus;
        write_bus(b, &r, l.time());
        if r.on_ground && r.impact_speed > CRASH_IMPACT && self.impact_time.is_nan() {
            self.impact_time = t;
        }
        let over = match guard {
            Some((g, clock)) => {
                g.step(
                    t,
                    clock.due(t),
                    b,
                    &self.out,
                    &mut self.feedback,
                    &mut self.diag,
                );
                if reallocate {
                    let known = known_efficiency(&self.diag);
                    if known != self.known {
                        self.known = known;
                        l.set_model_efficiency(&known);
                    }
                }
                override_of(|k| self.feedback[k])
            }
            None => None,
        };
        // (Contact and impact are the simulator's, not a sensor's: the flight software does
        // not see them.)
        let seen = Readings {
            on_ground: false,
            impact_speed: 0.0,
            ..r
        };
        let c = l.control(&seen, &reference_of(|k| reference[k]), over.as_ref());
        write_control(&mut self.out, &c);
    }

    /// The log row of the tick just run: truth, bus, control, `reference`, diagnostics and
    /// feedback (the layout `record`).
    pub fn record(&self, l: &Loop, reference: &[f64], row: &mut [f64]) {
        row[cols(record::TRUTH, quadsim::NS)].copy_from_slice(l.truth());
        row[cols(record::BUS, bus::WIDTH)].copy_from_slice(&self.bus);
        row[cols(record::CONTROL, control::WIDTH)].copy_from_slice(&self.out);
        row[cols(record::REFERENCE, reference.len())].copy_from_slice(reference);
        row[cols(record::DIAG, diag::WIDTH)].copy_from_slice(&self.diag);
        row[cols(record::FEEDBACK, feedback::WIDTH)].copy_from_slice(&self.feedback);
    }

    /// The diagnostics row of the tick just run.
    pub fn diag(&self) -> &[f64; diag::WIDTH] {
        &self.diag
    }
}

/// The motor efficiencies the guard has named in its diagnostics row `d`: 1, except the
/// failing motor's (`imuguard.sim.runner._known_efficiency`).
fn known_efficiency(d: &[f64]) -> Motors64 {
    let mut e = [1.0; svsf_core::MAX_ROTORS];
    let m = d[diag::MOTOR];
    if m >= 1.0 {
        if let Some(v) = e.get_mut(m as usize - 1) {
            *v = d[diag::MOTOR_EFFICIENCY];
        }
    }
    e
}
