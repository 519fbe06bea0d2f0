//! A batch of simulated closed loops (`quadsim::sim::Loop`): the `Sim` class.

use numpy::{
    PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyReadwriteArray2, PyReadwriteArray3,
};
use pyo3::prelude::*;

use crate::batch::par_zip;
use crate::convert::config::{PyGains, PyParams, PySensorSpec};
use crate::convert::{check_len, check_rows, out_rows, row, rows, MOTORS, XYZ};
use crate::errors;
use crate::flight::{attack_of, CompiledAttack, Flight};
use crate::guard::PyGuard;
use crate::layout::{bus, cols, control, diag, feedback, record, reference};

/// A batch of closed loops (truth, sensors, flight software) advanced one tick per pair of
/// calls: `physics` (truth + sensor readings into the bus arrays), then attacks in Python,
/// then `control` (fusion + cascade PD, commands into `u`).
#[pyclass(name = "Sim", module = "imuguard._core")]
pub struct PySim {
    loops: Vec<quadsim::sim::Loop>,
    /// What the block loop (`run_block`) carries between ticks, per vehicle.
    flights: Vec<Flight>,
    /// The tick, s.
    dt: f64,
}

#[pymethods]
impl PySim {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        truth: Vec<PyParams>,
        model: Vec<PyParams>,
        sensors: Vec<PySensorSpec>,
        gains: PyGains,
        dt: f64,
        p0: PyReadonlyArray2<'_, f64>,
        yaw0: PyReadonlyArray1<'_, f64>,
        seeds: Vec<u64>,
    ) -> PyResult<Self> {
        let n = truth.len();
        let p0 = p0.as_array();
        let yaw0 = yaw0.as_array();
        if model.len() != n || sensors.len() != n || seeds.len() != n {
            return Err(errors::value(format!(
                "truth, model, sensors and seeds must have the same length ({n})"
            )));
        }
        check_rows("p0", &p0, XYZ, Some(n))?;
        check_len("yaw0", &yaw0, n)?;
        let g = gains.to_core();
        let mut loops = Vec::with_capacity(n);
        for i in 0..n {
            let l = quadsim::sim::Loop::new(
                truth[i].to_truth()?,
                model[i].to_truth()?,
                sensors[i].to_core()?,
                g,
                dt,
                row(&p0, i),
                yaw0[i],
                seeds[i],
            )
            .map_err(errors::truth)?;
            loops.push(l);
        }
        let flights = (0..n).map(|i| Flight::new(&[], seeds[i])).collect();
        Ok(PySim { loops, flights, dt })
    }

    fn __len__(&self) -> usize {
        self.loops.len()
    }

    /// Set each vehicle's truth motor efficiencies `eff` (N, 8), PX4 order: motor `i`'s
    /// thrust and reaction torque scaled by `eff[:, i]` in [0, 1] (1 healthy, 0 lost; values
    /// outside are clamped, non-finite ones read as 1). A physical fault: the flight software
    /// and the guard are not told.
    fn set_efficiency(&mut self, eff: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let e = eff.as_array();
        check_rows("eff", &e, MOTORS, Some(self.loops.len()))?;
        for (i, l) in self.loops.iter_mut().enumerate() {
            l.set_efficiency(&row(&e, i));
        }
        Ok(())
    }

    /// Set each vehicle's flight-software motor efficiencies `eff` (N, 8), PX4 order (the
    /// guard's estimate of a weak motor): the controller's allocation uses them
    /// (re-allocation). Values as `set_efficiency`.
    fn set_model_efficiency(&mut self, eff: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let e = eff.as_array();
        check_rows("eff", &e, MOTORS, Some(self.loops.len()))?;
        for (i, l) in self.loops.iter_mut().enumerate() {
            l.set_model_efficiency(&row(&e, i));
        }
        Ok(())
    }

    /// Give each vehicle its attacks for the block loop (`run_block`): per vehicle, the
    /// tuples `(channel, kind, start, end, axes bits, params)` of
    /// `imuguard.attacks.AttackSet.compiled`, in the order they apply; `seeds` (one per
    /// vehicle) seed their noise. Resets what the block loop carries (a new flight).
    fn set_attacks(&mut self, attacks: Vec<Vec<CompiledAttack>>, seeds: Vec<u64>) -> PyResult<()> {
        let n = self.loops.len();
        if attacks.len() != n || seeds.len() != n {
            return Err(errors::value(format!(
                "attacks and seeds must have one entry per vehicle ({n})"
            )));
        }
        let mut flights = Vec::with_capacity(n);
        for (list, seed) in attacks.iter().zip(seeds) {
            let list = list
                .iter()
                .map(attack_of)
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| errors::value(format!("attacks: {e}")))?;
            flights.push(Flight::new(&list, seed));
        }
        self.flights = flights;
        Ok(())
    }

    /// Per vehicle: the first time (s) of a ground contact faster than 1 m/s in the block
    /// loop, NaN for none.
    fn impact_time(&self) -> Vec<f64> {
        self.flights.iter().map(|f| f.impact_time).collect()
    }

    /// Run the ticks `k0 .. k0 + K` of every vehicle's whole closed loop (the tick of index
    /// `k` ends at `(k + 1) dt`): motor faults, physics, the attacks of `set_attacks`, the
    /// `guard` (an `imuguard._core.Guard`, or None), re-allocation when `reallocate`, the
    /// controller on the guard's feedback. `wind` (K or 1, N, 3) m/s NED per tick (one row
    /// for a steady wind), `reference` (K, 10) rows of `LAYOUTS["reference"]` (the same for
    /// every vehicle). Writes the log row (`LAYOUTS["record"]`) of every tick `k` with
    /// `(k + 1) % record_every == 0` or `k == ticks - 1` into row `k // record_every` of
    /// `record` (R, N, record width), and, when given, every tick's diagnostics into `diag`
    /// (K, N, diag width). GIL released; one thread task per vehicle for the whole block.
    #[pyo3(signature = (k0, wind, reference, record, ticks, record_every, guard=None, reallocate=false, diag=None))]
    #[allow(clippy::too_many_arguments)]
    fn run_block<'py>(
        &mut self,
        py: Python<'py>,
        k0: usize,
        wind: PyReadonlyArray3<'py, f64>,
        reference: PyReadonlyArray2<'py, f64>,
        mut record: PyReadwriteArray3<'py, f64>,
        ticks: usize,
        record_every: usize,
        mut guard: Option<PyRefMut<'py, PyGuard>>,
        reallocate: bool,
        mut diag: Option<PyReadwriteArray3<'py, f64>>,
    ) -> PyResult<()> {
        let n = self.loops.len();
        let rf = reference.as_array();
        check_rows("reference", &rf, reference::WIDTH, None)?;
        let k = rf.shape()[0];
        let w = wind.as_array();
        if w.shape()[1..] != [n, XYZ] || !(w.shape()[0] == k || w.shape()[0] == 1) {
            return Err(errors::value(format!(
                "wind must have shape ({k} or 1, {n}, 3), got {:?}",
                w.shape()
            )));
        }
        check_block(k0, k, ticks, record_every)?;
        let rows = ticks.div_ceil(record_every);
        let rec = out_rows("record", record.as_slice_mut(), rows * n, record::WIDTH)?;
        let (r0, r1) = (k0 / record_every, (k0 + k - 1) / record_every);
        let mut rec_rows: Vec<Vec<&mut [f64]>> =
            (0..n).map(|_| Vec::with_capacity(r1 - r0 + 1)).collect();
        for row in
            rec[r0 * n * record::WIDTH..(r1 + 1) * n * record::WIDTH].chunks_mut(n * record::WIDTH)
        {
            for (i, c) in row.chunks_mut(record::WIDTH).enumerate() {
                rec_rows[i].push(c);
            }
        }
        let mut diag_rows: Vec<Vec<&mut [f64]>> = (0..n).map(|_| Vec::new()).collect();
        if let Some(d) = diag.as_mut() {
            let d = out_rows("diag", d.as_slice_mut(), k * n, diag::WIDTH)?;
            for row in d.chunks_mut(n * diag::WIDTH) {
                for (i, c) in row.chunks_mut(diag::WIDTH).enumerate() {
                    diag_rows[i].push(c);
                }
            }
        }
        let (mut guards, clock) = match guard.as_mut() {
            Some(g) if g.vehicles() != n => {
                return Err(errors::value(format!(
                    "guard has {} vehicles, the simulator {n}",
                    g.vehicles()
                )))
            }
            Some(g) => {
                let (t, c) = g.tickers();
                (t.into_iter().map(Some).collect::<Vec<_>>(), Some(c))
            }
            None => ((0..n).map(|_| None).collect(), None),
        };
        let rf = rf.as_standard_layout();
        let steady = w.shape()[0] == 1;
        let dt = self.dt;
        let items = self
            .loops
            .iter_mut()
            .zip(self.flights.iter_mut())
            .zip(guards.iter_mut());
        let outs = rec_rows.into_iter().zip(diag_rows);
        py.detach(|| {
            par_zip(items, outs, |i, ((l, f), g), (rec, dg)| {
                for j in 0..k {
                    let kk = k0 + j;
                    let t = (kk + 1) as f64 * dt;
                    let wj = if steady { 0 } else { j };
                    let wind = [w[[wj, i, 0]], w[[wj, i, 1]], w[[wj, i, 2]]];
                    let r = rf.row(j);
                    let r = r.as_slice().unwrap_or(&[]);
                    let gt = match (g.as_mut(), clock) {
                        (Some(g), Some(c)) => Some((g, c)),
                        _ => None,
                    };
                    f.tick(l, gt, t, &wind, r, reallocate);
                    if let Some(d) = dg.get_mut(j) {
                        d.copy_from_slice(f.diag());
                    }
                    if logged(kk, ticks, record_every) {
                        f.record(l, r, rec[kk / record_every - r0]);
                    }
                }
            })
        });
        Ok(())
    }

    /// Advance the truth one tick and write the sensor readings into `bus` (N, 20) and the
    /// truth state into `truth` (N, 17). `wind` (N, 3) NED m/s. The bus row is the layout
    /// `LAYOUTS["bus"]` (`imuguard.layout.BUS`): gyro (rad/s FRD), accel (m/s^2 FRD), heading
    /// (rad), heading_fresh (0/1), position (m NED), position_time (s), position_fresh (0/1),
    /// velocity (m/s NED), velocity_fresh (0/1), on_ground (0/1), impact_speed (m/s), time (s).
    fn physics<'py>(
        &mut self,
        py: Python<'py>,
        wind: PyReadonlyArray2<'py, f64>,
        mut bus: PyReadwriteArray2<'py, f64>,
        mut truth: PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let n = self.loops.len();
        let wind = wind.as_array();
        check_rows("wind", &wind, XYZ, Some(n))?;
        let wv: Vec<[f64; XYZ]> = rows(&wind);
        let b = out_rows("bus", bus.as_slice_mut(), n, bus::WIDTH)?;
        let tx = out_rows("truth", truth.as_slice_mut(), n, quadsim::NS)?;
        let rows = b.chunks_mut(bus::WIDTH).zip(tx.chunks_mut(quadsim::NS));
        py.detach(|| {
            par_zip(&mut self.loops, rows, |i, l, (bo, to)| {
                let r = l.physics(&wv[i]);
                write_bus(bo, &r, l.time());
                to.copy_from_slice(l.truth());
            })
        });
        Ok(())
    }

    /// Run the flight software on the (attacked) readings in `bus` (N, 20, as `physics`
    /// wrote it). `reference` (N, 10) rows `[p (3), v (3), a (3), yaw]`; `feedback` (N, 7)
    /// rows `[use (0/1), roll, pitch, yaw, p, q, r]` replace the fusion's attitude and the
    /// gyro rates where `use` is 1. Writes `[u (4), fused roll, pitch, yaw]` into `out` (N, 7).
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        bus: PyReadonlyArray2<'py, f64>,
        reference: PyReadonlyArray2<'py, f64>,
        feedback: PyReadonlyArray2<'py, f64>,
        mut out: PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let n = self.loops.len();
        let (b, rf, fb) = (bus.as_array(), reference.as_array(), feedback.as_array());
        check_rows("bus", &b, bus::WIDTH, Some(n))?;
        check_rows("reference", &rf, reference::WIDTH, Some(n))?;
        check_rows("feedback", &fb, feedback::WIDTH, Some(n))?;
        let o = out_rows("out", out.as_slice_mut(), n, control::WIDTH)?;
        let inputs: Vec<(
            quadsim::sim::Readings,
            quadsim::sim::Reference,
            Option<quadsim::sim::Override>,
        )> = (0..n)
            .map(|i| {
                (
                    readings_of(|k| b[[i, k]]),
                    reference_of(|k| rf[[i, k]]),
                    override_of(|k| fb[[i, k]]),
                )
            })
            .collect();
        let rows = o.chunks_mut(control::WIDTH);
        py.detach(|| {
            par_zip(&mut self.loops, rows, |i, l, row| {
                let (r, rf, ov) = &inputs[i];
                write_control(row, &l.control(r, rf, ov.as_ref()));
            })
        });
        Ok(())
    }
}

/// A block of `k` ticks from tick `k0` of a flight of `ticks`, logged every `record_every`
/// ticks: a `ValueError` unless it is within the flight and `record_every` >= 1.
pub(crate) fn check_block(k0: usize, k: usize, ticks: usize, record_every: usize) -> PyResult<()> {
    if record_every == 0 || k == 0 || k0 + k > ticks {
        return Err(errors::value(format!(
            "record_every must be >= 1 and the block ({k} ticks from {k0}) within the {ticks} ticks"
        )));
    }
    Ok(())
}

/// Whether tick `k` of a flight of `ticks` has a log row: every `record_every` ticks, and the
/// flight's last (its row `k / record_every`).
pub(crate) fn logged(k: usize, ticks: usize, record_every: usize) -> bool {
    (k + 1).is_multiple_of(record_every) || k + 1 == ticks
}

/// The bus row of the readings `r` at `time` (s): the layout `bus`.
pub(crate) fn write_bus(bo: &mut [f64], r: &quadsim::sim::Readings, time: f64) {
    bo[cols(bus::GYRO, XYZ)].copy_from_slice(&r.gyro);
    bo[cols(bus::ACCEL, XYZ)].copy_from_slice(&r.accel);
    bo[bus::HEADING] = r.heading;
    bo[bus::HEADING_FRESH] = r.heading_fresh as u8 as f64;
    bo[cols(bus::POSITION, XYZ)].copy_from_slice(&r.position);
    bo[bus::POSITION_TIME] = r.position_time;
    bo[bus::POSITION_FRESH] = r.position_fresh as u8 as f64;
    bo[cols(bus::VELOCITY, XYZ)].copy_from_slice(&r.velocity);
    bo[bus::VELOCITY_FRESH] = r.velocity_fresh as u8 as f64;
    bo[bus::ON_GROUND] = r.on_ground as u8 as f64;
    bo[bus::IMPACT_SPEED] = r.impact_speed;
    bo[bus::TIME] = time;
}

/// The three columns from `at` of a row read by `get(k)` (column `k`).
fn three(get: &impl Fn(usize) -> f64, at: usize) -> [f64; 3] {
    [get(at), get(at + 1), get(at + 2)]
}

/// The readings of a bus row (`b(k)`: column `k`) as the flight software sees them (no
/// ground truth: contact and impact are the simulator's, not a sensor's).
pub(crate) fn readings_of(b: impl Fn(usize) -> f64) -> quadsim::sim::Readings {
    let three = |at| three(&b, at);
    quadsim::sim::Readings {
        gyro: three(bus::GYRO),
        accel: three(bus::ACCEL),
        heading: b(bus::HEADING),
        heading_fresh: b(bus::HEADING_FRESH) != 0.0,
        position: three(bus::POSITION),
        position_time: b(bus::POSITION_TIME),
        position_fresh: b(bus::POSITION_FRESH) != 0.0,
        velocity: three(bus::VELOCITY),
        velocity_fresh: b(bus::VELOCITY_FRESH) != 0.0,
        on_ground: false,
        impact_speed: 0.0,
    }
}

/// The reference of a reference row (`r(k)`: column `k`).
pub(crate) fn reference_of(r: impl Fn(usize) -> f64) -> quadsim::sim::Reference {
    let three = |at| three(&r, at);
    quadsim::sim::Reference {
        p: three(reference::P),
        v: three(reference::V),
        a: three(reference::A),
        yaw: r(reference::YAW),
    }
}

/// The attitude and rates of a feedback row (`f(k)`: column `k`) where its `use` is set.
pub(crate) fn override_of(f: impl Fn(usize) -> f64) -> Option<quadsim::sim::Override> {
    let three = |at| three(&f, at);
    (f(feedback::USE) != 0.0).then(|| quadsim::sim::Override {
        attitude: three(feedback::ATTITUDE),
        rates: three(feedback::RATES),
    })
}

/// The control row of the flight software's output `c`.
pub(crate) fn write_control(row: &mut [f64], c: &quadsim::sim::ControlOut) {
    row[cols(control::U, c.u.len())].copy_from_slice(&c.u);
    row[cols(control::FUSED, c.fused.len())].copy_from_slice(&c.fused);
}
