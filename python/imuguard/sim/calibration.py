"""Detector threshold calibration on nominal flight, aiming at a target false-alarm rate.

Procedure (docs/fdi.md):

1. Fly ``n`` (20) simulated vehicles per case of the ``nominal`` campaign suite (hover, waypoints,
   figure-8, 60 s each: ``imuguard/sim/suites/nominal.toml``) and per gust level
   (calm and 0.5 m/s Gauss-Markov gusts), with truth mass and inertia drawn uniformly within
   +-``spread`` of the nominal model (the vehicle as flown differs from its model), with the
   guard monitoring only (``fdi=False``), seeds distinct from any test or campaign seed, so
   that ``imuguard campaign --suite nominal`` is a held-out check of the false-alarm rate.
   This is the nominal envelope the thresholds promise; outside it (stronger wind,
   larger model error) false alarms are expected and measured, not promised.
2. ``nominal`` per group = the mean squared innovation per measured tick over all flights
   after the warm-up (so the ratio is 1 on average).
3. The test statistic as the detector sees it: the ratio, held for ``persist`` ticks (the
   minimum over the last ``persist`` ticks, since an anomaly needs that many in a row). Its
   maximum in each second of flight is one sample.
4. Peaks over threshold: above the 90th percentile ``u`` of the per-second maxima, the
   excesses are fitted with an exponential tail (maximum likelihood: their mean ``beta``).
   The rate of seconds whose maximum exceeds ``x`` is then ``0.1 exp(-(x - u) / beta)`` per
   second; the threshold is the ``x`` where that equals the target rate per group
   (``false_alarms_per_hour / 3600 / tests``, the five groups and the long-window heading
   test). The fit is made per case (scenario x gust level) and the largest threshold kept:
   the target must hold in every case of the envelope. Pooled, the calm and hovering
   seconds thin the tail the gusty figure-8 sets: on the f450 the pooled fit put the heading
   test's threshold at 2.1e-4 rad^2 where held-out figure-8 flights reached 3.2e-4 (3 compass
   isolations in 5 nominal hours); the figure-8's own fit gives 3.7e-4.
6. The INS step test (``ins.rs``): its filter's gain from the vehicle's position sensor
   (noise and rate; :func:`imuguard.ins_filter.ins_filter`), its two GLRs read raw (the
   thresholds at 1 while calibrating, the guard only monitoring) from
   ``INS_SETTLE_S`` on, and each threshold from the same tail fit of the per-second maxima
   at the same per-test share of the target (no ``persist`` hold: the test holds its own
   verdict for ``INS_HOLD_S``). The eight tests together then promise 8/6 of the target.
5. The chattering band of each axis is found the same way on the per-second maxima of
   ``|CH|`` (no persistence: the paper's rule reads it tick by tick).

The extrapolation is what allows a target of, e.g., one false alarm in 100 flight hours from
minutes of calibration flight; the held-out nominal flights of the tests check it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..guard import GROUPS, HEADING_DRIFT_LEARN_S, INS_SETTLE_S, INS_TESTS, DetectorConfig, GuardConfig, rate_table
from ..attitude import RecoveryConfig
from ..ins_filter import ins_filter
from ..layout import DIAG
from ..thresholds import tail_threshold
from ..vehicles import Preset, load_preset
from ..vehicles.position import PositionSensor, of_preset
from .runner import SimConfig, loop_dt, simulate
from .wind import parse_wind
from .suite import load_suite

#: The tests a calibration fits: the five groups and the long-window heading test.
TESTS = len(GROUPS) + 1
#: Ticks a cross-check anomaly must last alone before it names the IMU (a setting): longer
#: than the anomaly a position drift's onset raises (0.33-0.36 s on the slow suite), short
#: enough that a 0.3 rad/s^2 gyro ramp on the figure-8 is named within 0.5 m (at 1,000 ticks
#: it moved the vehicle 0.51 m first).
CROSS_PERSIST = 700
#: Ticks within which a cross-check anomaly that led and cleared is a position jump (a
#: setting): a drift's onset raises one of 317-457 ticks (0.3-0.5 m/s, slow suite), the
#: cross-check's response to 1 m/s gusts on the figure-8 (beyond the calibration's
#: envelope) lasts 517 ticks and more.
CROSS_IMPULSE = 480


@dataclass(frozen=True)
class CalibrationResult:
    """Calibrated detector values and the evidence behind them."""

    nominal: Tuple[float, ...]
    threshold: Tuple[float, ...]
    chatter_band: Tuple[float, ...]
    persist: int
    warmup: int
    flight_seconds: float
    target_false_alarms_per_hour: float
    envelope: str = ""
    #: per group / axis: observed max of the per-second maxima, the tail's u and beta
    evidence: Dict[str, Dict[str, float]] = field(default_factory=dict)
    #: the long-window heading test: nominal (rad^2) and threshold (ratio)
    heading_drift_nominal: float = 1.0
    heading_drift_threshold: float = 1e30
    #: the cross-check persistence (a setting, ticks)
    cross_persist: int = CROSS_PERSIST
    cross_impulse: int = CROSS_IMPULSE
    #: the INS step test: its filter (from the position sensor's spec) and its thresholds
    ins_gain: Tuple[float, ...] = (0.0,) * 4
    ins_innovation_var: float = 1.0
    ins_fix_dt: float = 0.02
    ins_threshold: Tuple[float, ...] = (1e30,) * 2
    #: the loop rate it was calibrated at, Hz (its counts are still in ticks of 1 kHz)
    loop_rate: float = 1000.0

    def detector(self, kind: str = "innovation", **overrides) -> DetectorConfig:
        d = DetectorConfig(kind=kind, nominal=self.nominal, threshold=self.threshold,
                           chatter_band=self.chatter_band, persist=self.persist, warmup=self.warmup,
                           heading_drift_nominal=self.heading_drift_nominal,
                           heading_drift_threshold=self.heading_drift_threshold,
                           cross_persist=self.cross_persist, cross_impulse=self.cross_impulse,
                           ins_gain=self.ins_gain, ins_innovation_var=self.ins_innovation_var,
                           ins_fix_dt=self.ins_fix_dt, ins_threshold=self.ins_threshold)
        return replace(d, **overrides) if overrides else d

    def to_toml(self) -> str:
        """The ``[detector]`` table for a vehicle preset."""
        def arr(v):
            return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"
        lines = [
            "[detector]",
            f"# Calibrated by imuguard.sim.calibrate_detector: {self.flight_seconds:.0f} s of nominal flight,",
            f"# target {self.target_false_alarms_per_hour:g} false alarms per flight hour (docs/fdi.md).",
            f"# Envelope: {self.envelope}.",
            *([] if self.loop_rate == 1000.0 else
              [f"# At a {self.loop_rate:g} Hz loop; the counts below are in ticks of 1 kHz (ms), as everywhere."]),
            "# Per group: position, roll_pitch, heading, rates, cross_check; per axis: CH_p, CH_q, CH_r.",
            f"nominal = {arr(self.nominal)}  # m^2, rad^2, rad^2, (rad/s)^2, rad^2; mean squared innovation, calibrated",
            f"threshold = {arr(self.threshold)}  # ratio to nominal; peaks-over-threshold fit, calibrated",
            f"chatter_band = {arr(self.chatter_band)}  # rad/s per tick; peaks-over-threshold fit, calibrated",
            f"persist = {self.persist}  # ticks of 1 kHz (ms); consecutive ticks over threshold (setting)",
            f"warmup = {self.warmup}  # ticks of 1 kHz (ms); estimator convergence before testing (setting)",
            f"heading_drift_nominal = {self.heading_drift_nominal:.6g}  # rad^2; long-window heading test, calibrated",
            f"heading_drift_threshold = {self.heading_drift_threshold:.6g}  # ratio to nominal; peaks-over-threshold fit, calibrated",
            f"cross_persist = {self.cross_persist}  # ticks of 1 kHz (ms); a cross-check anomaly alone over its threshold this long names the IMU (setting)",
            f"cross_impulse = {self.cross_impulse}  # ticks of 1 kHz (ms); one that led and cleared within this names the position (setting)",
            f"ins_gain = {arr(self.ins_gain)}  # 1, 1/s, 1/s^2, 1/s^3; INS step test's steady-state Kalman gain, from the position sensor's spec (imuguard.ins_filter)",
            f"ins_innovation_var = {self.ins_innovation_var:.6g}  # m^2; its innovation variance, from the spec",
            f"ins_fix_dt = {self.ins_fix_dt:.6g}  # s; the position fixes' interval, from the spec",
            f"ins_threshold = {arr(self.ins_threshold)}  # GLR (velocity step, acceleration step); peaks-over-threshold fit, calibrated",
        ]
        return "\n".join(lines) + "\n"


def _monitor(warmup: int, persist: int, loop_rate: float = 1000.0):
    """A guard monitor for one flight, and what it accumulates: the sums and counts of the raw
    ratios after the warm-up, and per second the maxima of the held ratio and of |CH|. The
    long-window heading test counts only once it has learned the gyro's bias
    (``HEADING_DRIFT_LEARN_S`` after the first compass sample; until then it reads 0): NaN
    before, and a second without it has NaN in its column."""
    m = _Monitor(warmup, persist, loop_rate)
    return m, m.acc


class _Monitor:
    """:func:`_monitor`'s callback: tick by tick (``__call__``) or a block of ticks at once
    (``block``, which the simulator's block loop prefers), the same sums in the same order."""

    def __init__(self, warmup: int, persist: int, loop_rate: float) -> None:
        self.acc = {"sums": np.zeros(TESTS), "count": np.zeros(TESTS), "rows_r": [], "rows_c": [], "rows_i": []}
        self.ring: List[np.ndarray] = []
        self.sec = {"r": None, "c": None, "i": None, "k": 0}
        # (The compass's first sample is within its first period; a little margin past it.)
        self.learnt = HEADING_DRIFT_LEARN_S + 0.05
        # (`warmup` in ms; `persist` in ticks of the loop; a second is `loop_rate` ticks.)
        self.warmup, self.persist = warmup, persist
        self.per_second = int(round(loop_rate))

    def _inputs(self, t, d):
        """The raw ratios (with the heading NaN before it learnt), |CH| and the INS GLRs
        (NaN while it settles) of diagnostics ``d`` (..., N, width) at times ``t``."""
        t = np.asarray(t, float)
        r = np.concatenate([d[..., DIAG.ratio], d[..., DIAG.heading_drift, None]], axis=-1)
        r[..., -1] = np.where((t < self.learnt)[..., None], np.nan, r[..., -1])
        c = np.abs(d[..., DIAG.ch])
        # (The INS step test reads 0 while it settles, from its first fix: NaN until then.)
        ins = np.where((t >= INS_SETTLE_S + 0.5)[..., None, None], d[..., DIAG.ins], np.nan)
        return r, c, ins

    def __call__(self, t, d) -> None:
        if t * 1000.0 <= self.warmup + 0.5:
            return
        r, c, ins = self._inputs(t, d)
        ring = self.ring
        ring.append(r.copy())
        if len(ring) > self.persist:
            ring.pop(0)
        held = np.min(ring, axis=0) if len(ring) == self.persist else np.full_like(r, np.nan)
        self.acc["sums"] += np.nansum(r, axis=0)
        self.acc["count"] += np.isfinite(r).sum(axis=0)
        self._second(held[None], c[None], ins[None])

    def block(self, t, d) -> None:
        """``K`` ticks at once: ``t`` (K,), ``d`` (K, N, width)."""
        t = np.asarray(t, float)
        keep = t * 1000.0 > self.warmup + 0.5
        if not keep.any():
            return
        r, c, ins = self._inputs(t[keep], d[keep])
        k, p = r.shape[0], self.persist
        rows = np.concatenate([np.asarray(self.ring).reshape((-1,) + r.shape[1:]), r], axis=0)
        start = rows.shape[0] - k
        held = np.full_like(r, np.nan)
        first = max(0, p - 1 - start)  # (ticks before the ring is full hold NaN)
        if first < k:
            win = np.lib.stride_tricks.sliding_window_view(rows, p, axis=0)
            held[first:] = win[start - (p - 1) + first:start - (p - 1) + k].min(axis=-1)
        self.ring = [x.copy() for x in rows[-p:]]
        sums = np.nansum(r, axis=1)
        for j in range(k):  # (in the tick order: the same rounding as tick by tick)
            self.acc["sums"] += sums[j]
        self.acc["count"] += np.isfinite(r).sum(axis=(0, 1))
        self._second(held, c, ins)

    def _second(self, held, c, ins) -> None:
        """Fold ``K`` ticks' held ratios, |CH| and GLRs into the per-second maxima."""
        sec, j, k = self.sec, 0, held.shape[0]
        while j < k:
            n = min(k - j, self.per_second - sec["k"])
            hr = np.fmax.reduce(held[j:j + n], axis=0)
            hc = np.maximum.reduce(c[j:j + n], axis=0)
            hi = np.fmax.reduce(ins[j:j + n], axis=0)
            if sec["r"] is None:
                sec["r"], sec["c"], sec["i"] = hr, hc, hi
            else:
                np.fmax(sec["r"], hr, out=sec["r"])
                np.maximum(sec["c"], hc, out=sec["c"])
                np.fmax(sec["i"], hi, out=sec["i"])
            sec["k"] += n
            j += n
            if sec["k"] == self.per_second:
                self.acc["rows_r"].append(sec["r"])
                self.acc["rows_c"].append(sec["c"])
                self.acc["rows_i"].append(sec["i"])
                sec["r"], sec["k"] = None, 0


def _worst_case(maxima: List[np.ndarray], k: int, rate: float, names: List[str]):
    """The threshold of column ``k`` at ``rate`` per second: the tail fit of each case's
    per-second maxima, and the largest of them (the target holds in every case of the
    envelope, not only on their mixture: pooled, the calm and hovering seconds thin the tail
    that the gusty figure-8 sets, and a fitted exponential falls short of it). Returns the
    threshold (None: no case has a sample) and the governing case's fit."""
    best, ev, n = None, {"samples": 0}, 0
    for m, name in zip(maxima, names):
        col = m[:, k]
        col = col[np.isfinite(col)]
        n += col.size
        if not col.size:
            continue
        x, e = tail_threshold(col, rate)
        if best is None or x > best:
            best, ev = x, {**e, "case": name}
    ev["samples_all_cases"] = n
    return best, ev


def calibrate_detector(
    vehicle="paper",
    n: int = 20,
    duration: Optional[float] = None,
    scenarios: Optional[Sequence[str]] = None,
    gusts: Sequence[float] = (0.0, 0.5),
    spread: float = 0.1,
    seed: int = 1000,
    false_alarms_per_hour: float = 0.01,
    persist: int = 3,
    warmup: int = 1000,
    svsf=None,
    suite: str = "nominal",
    fly=None,
    winds: Optional[Sequence[str]] = None,
    loop_rate: float = 1000.0,
) -> CalibrationResult:
    """Calibrate the detector of ``vehicle`` (preset name, path or :class:`Preset`) on
    ``n`` x cases x ``len(gusts)`` nominal flights, gusts in m/s, mass and inertia spread as a
    fraction (see the module docs). The cases are those of the campaign ``suite`` (a name or
    a TOML path; every case attack-free), each with its own scenario and length; ``scenarios``
    and ``duration`` (s) replace them when given.

    ``fly(config, monitor)``: another engine (e.g. :func:`imuguard.rotorpy.engine.simulate_rotorpy`),
    flying one vehicle per call, as shipped: no mass or inertia spread (its vehicle is the
    foreign simulator's own), gusts as its wind model ``gust:sigma=``.

    ``winds``: wind specs (:mod:`imuguard.sim.wind`, ``"none"`` for calm air) flown instead of
    ``gusts``, e.g. ``("none", "dryden:sigma=0.3")``.

    ``loop_rate``: the loop (Hz) the flights and the guard tick at; ``persist`` and ``warmup``
    stay in ticks of 1 kHz (ms) and are converted (:meth:`GuardConfig.at_rate`)."""
    loop_dt(loop_rate)
    preset = vehicle if isinstance(vehicle, Preset) else load_preset(vehicle)
    if not (false_alarms_per_hour > 0):
        raise ValueError(f"false_alarms_per_hour must be > 0, got {false_alarms_per_hour!r}")
    if scenarios is None:
        cases = load_suite(suite).cases
        attacked = [c.name for c in cases if c.attack]
        if attacked:
            raise ValueError(f"suite {suite!r}: calibration needs attack-free cases, {', '.join(attacked)} are not")
        plan = [(c.scenario, duration if duration is not None else c.duration) for c in cases]
        source = f"suite {suite}"
    else:
        plan = [(sc, duration if duration is not None else 60.0) for sc in scenarios]
        source = "scenarios " + ", ".join(scenarios)
    # The INS step test's filter from the position sensor's spec; its GLRs read raw.
    pos = preset.sensors["position"]
    fix_dt = 1.0 / float(pos["rate_hz"])
    ins_gain, ins_var = ins_filter(float(pos["noise_sigma"]), fix_dt)
    base = DetectorConfig(persist=persist, warmup=warmup, ins_gain=ins_gain, ins_innovation_var=ins_var,
                          ins_fix_dt=fix_dt, ins_threshold=(1.0, 1.0))
    # The chattering estimator runs (the paper's rule reads it; its bands are calibrated here).
    # The recovery's fit and history from the position sensor's spec (the cross-check reads
    # them; for the presets' motion capture these are the defaults).
    g = GuardConfig(detector=base, recovery=RecoveryConfig.for_position_sensor(of_preset(preset)), fdi=False,
                    recover=False, chattering=True)
    if svsf is not None:
        g = replace(g, svsf=svsf)
    g = g.at_rate(loop_rate)
    sums = np.zeros(TESTS)
    count = np.zeros(TESTS)
    # Per case (scenario x air), the per-second maxima of its flights.
    ratio_max: List[List[np.ndarray]] = []
    ch_max: List[List[np.ndarray]] = []
    ins_max: List[List[np.ndarray]] = []
    rng = np.random.default_rng(seed)
    if winds is not None:
        if not winds:
            raise ValueError("winds: give at least one wind spec (none for calm air)")
        for w in winds:
            parse_wind(w)
    airs = list(gusts) if winds is None else [None if w == "none" else w for w in winds]
    runs = [(sc, du, air) for sc, du in plan for air in airs]
    for j, (sc, du, air) in enumerate(runs):
        # A gust sigma (m/s) for the built-in engine's gusts, or a wind spec for either engine.
        if winds is None:
            gs, wind = air, (f"gust:sigma={air!r}" if air > 0 else None)
        else:
            gs, wind = 0.0, air
        if fly is None:
            ms = 1.0 + rng.uniform(-spread, spread, n)
            js = 1.0 + rng.uniform(-spread, spread, (n, 3))
            flights = [(SimConfig(vehicle=preset, scenario=sc, duration=du, n=n, seed=seed + 100 * j,
                                  gust_sigma=gs, wind_model=None if winds is None else wind, mass_scale=ms,
                                  inertia_scale=js, guard=g, loop_rate=loop_rate), simulate)]
        else:
            flights = [(SimConfig(vehicle=preset, scenario=sc, duration=du, n=1, seed=seed + 100 * j + i,
                                  wind_model=wind, guard=g, loop_rate=loop_rate), fly) for i in range(n)]
        ratio_max.append([])
        ch_max.append([])
        ins_max.append([])
        for cfg, engine in flights:
            mon, acc = _monitor(warmup, g.detector.persist, loop_rate)
            engine(cfg, monitor=mon)
            sums += acc["sums"]
            count += acc["count"]
            ratio_max[-1].append(np.concatenate(acc["rows_r"]) if acc["rows_r"] else np.zeros((0, TESTS)))
            ch_max[-1].append(np.concatenate(acc["rows_c"]) if acc["rows_c"] else np.zeros((0, 3)))
            ins_max[-1].append(np.concatenate(acc["rows_i"]) if acc["rows_i"] else np.zeros((0, len(INS_TESTS))))
    names = [f"{sc} {du:g} s, " + (f"gusts {air:g} m/s" if winds is None else f"wind {air or 'none'}")
             for sc, du, air in runs]
    # (Flights too short for the heading test to learn leave it no sample: it stays off.)
    learnt = count > 0
    nominal = np.where(learnt, sums / np.maximum(count, 1), 1.0)  # the ratios were raw means (nominal 1)
    # Per case, the per-second maxima as ratios.
    rmax = [np.concatenate(r) / nominal for r in ratio_max]
    cmax = [np.concatenate(c) for c in ch_max]
    imax = [np.concatenate(i) for i in ins_max]
    # The target is split evenly over the tests: the five groups and the heading drift.
    rate = false_alarms_per_hour / 3600.0 / TESTS
    thr, bands, ins_thr, ev = [], [], [], {}
    for k, name in enumerate(GROUPS + ("heading_drift",)):
        x, e = _worst_case(rmax, k, rate, names)
        if x is None:
            x = 1e30  # off, as in DetectorConfig
            e["note"] = f"no flight outlasted the {HEADING_DRIFT_LEARN_S:g} s learning: off"
        thr.append(x)
        ev[name] = e
    for k, name in enumerate(("ch_p", "ch_q", "ch_r")):
        x, e = _worst_case(cmax, k, false_alarms_per_hour / 3600.0 / 3, names)
        bands.append(x)
        ev[name] = e
    for k, name in enumerate(INS_TESTS):
        x, e = _worst_case(imax, k, rate, names)
        if x is None:
            x = 1e30
            e["note"] = f"no flight outlasted the {INS_SETTLE_S:g} s settling: off"
        ins_thr.append(x)
        ev[f"ins_{name}"] = e
    secs = float(sum(r.shape[0] for r in rmax))
    air = (f"gusts {', '.join(f'{x:g}' for x in gusts)} m/s" if winds is None else f"winds {', '.join(winds)}")
    env = (f"{source} ({', '.join(f'{sc} {du:g} s' for sc, du in plan)}); {air}; "
           + (f"mass and inertia +-{100 * spread:g} %" if fly is None else f"{getattr(fly, '__name__', 'another engine')}, "
              "the vehicle as shipped"))
    g = len(GROUPS)
    return CalibrationResult(tuple(float(v) for v in nominal[:g]), tuple(thr[:g]), tuple(bands), persist, warmup,
                             secs, false_alarms_per_hour, env, ev, float(nominal[g]), float(thr[g]),
                             ins_gain=tuple(ins_gain), ins_innovation_var=ins_var, ins_fix_dt=fix_dt,
                             ins_threshold=tuple(ins_thr), loop_rate=float(loop_rate))


def write_preset(preset: Preset, result: CalibrationResult, options: str = "") -> str:
    """Replace (or add) the preset's TOML file's ``[detector]`` table, or, for a preset whose
    position sensor is another kind (at that kind's defaults), its ``[detector.KIND]`` table
    (the other tables are kept as they are); returns the file's path. ``options``: the
    calibrate options to name in the table's "Regenerate" line (e.g. the engine)."""
    from importlib import resources
    from pathlib import Path

    sensor = of_preset(preset)
    if sensor.kind != "mocap" and sensor != PositionSensor.default(sensor.kind):
        raise ValueError(f"the [detector.{sensor.kind}] table is the calibration at the kind's defaults "
                         f"({PositionSensor.default(sensor.kind)}), not at {sensor}")
    if preset.source.startswith("imuguard/vehicles/presets/"):
        path = Path(str(resources.files("imuguard.vehicles").joinpath("presets", Path(preset.source).name)))
    else:
        path = Path(preset.source)
    text = path.read_text()
    marker = "# ---- Detector (imuguard.guard)"
    head, tables = text, {}
    for cut in (marker, "[detector]"):
        if cut in text:
            head = text[: text.index(cut)]
            tables = _detector_tables(text[text.index(cut):])
            break
    name = preset.source if not preset.source.startswith("imuguard/") else Path(preset.source).stem
    kind = "" if sensor.kind == "mocap" else sensor.kind
    rate = rate_table(result.loop_rate)
    key = ".".join(filter(None, (kind, rate)))
    body = result.to_toml()
    if key:
        body = body.replace("[detector]", f"[detector.{key}]", 1)
    if kind:
        options = " ".join(filter(None, (options, f"--position-sensor {kind}")))
    if rate:
        options = " ".join(filter(None, (options, f"--loop-rate {result.loop_rate:g}")))
    tables[key] = ("# Regenerate: imuguard calibrate " + name + (" " + options if options else "") + " --write\n"
                   + body)
    if "" not in tables:
        raise ValueError(f"{path}: calibrate its own position sensor first (the [detector] table)")
    out = head.rstrip() + "\n\n" + marker + " " + "-" * 58 + "\n" + tables[""].rstrip() + "\n"
    for k in sorted(k for k in tables if k):
        out += "\n" + tables[k].rstrip() + "\n"
    path.write_text(out)
    return str(path)


def _detector_tables(section: str) -> Dict[str, str]:
    """The detector section of a preset file split into its tables: ``""`` for
    ``[detector]``, ``KIND`` for ``[detector.KIND]``, each with the comment lines before it
    (the marker line dropped)."""
    tables: Dict[str, str] = {}
    lines = [ln for ln in section.splitlines() if not ln.startswith("# ---- Detector")]
    pending: List[str] = []
    key = None
    for ln in lines:
        head = ln.strip()
        if head.startswith("[detector") and head.endswith("]"):
            key = head[len("[detector"):-1].lstrip(".")
            tables[key] = "\n".join(pending + [ln]) + "\n"
            pending = []
        elif key is None or (ln.startswith("# Regenerate:")):
            pending.append(ln)
        else:
            if pending:  # comments inside a table
                tables[key] += "\n".join(pending) + "\n"
                pending = []
            tables[key] += ln + "\n"
    return tables


__all__ = ["calibrate_detector", "CalibrationResult", "write_preset"]
