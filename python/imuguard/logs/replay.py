"""Offline replay of a real flight log: the attitude recovery against the log's own attitude,
and the guard run over the log at its own rates, both calibrated on a nominal stretch first.

Data flow: :class:`~imuguard.logs.FlightRecord` -> (attacks injected, optionally) ->
nominal stretch (airborne, before any attack) split into a *calibration* part and a
*held-out* part -> calibrations on the first -> results over the whole record, with false
alarms counted on the held-out part (docs/logs.md).

1. **Attitude recovery** (:mod:`.attitude_replay`; needs position and heading; the comparison needs the log's roll
   and pitch). Roll and pitch from the thrust direction ``a - g + k v_h`` (``a`` from the
   core's fixed-lag quadratic fit of the positions, ``k`` the rotor-drag coefficient per
   unit mass on the horizontal velocity) and the heading (:func:`imuguard.attitude_from_thrust`).
   Calibrated on the calibration part: the fit window (from ``windows``) and ``k`` that
   match the log's attitude best. The fitted acceleration refers to the window's mean time
   ``t_ref``; it is compared with the log's attitude at ``t_ref``.
2. **The guard** (needs the IMU, the attitude, position, heading and motor commands). One
   guard tick per IMU sample (``dt`` their median spacing); the other streams are held
   between their samples and flagged fresh on the tick after a new one. Calibrated on the
   calibration part: the model's parameter groups (online calibration, paper III-B;
   :func:`imuguard.refine_model`), then the detector's nominal values and thresholds (the
   procedure of :func:`imuguard.sim.calibrate_detector`, on the log). Then one replay over
   the whole record, in one Rust call.

Units: SI, seconds from the record's start, NED/FRD, rad (degrees only in the report).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import List, Optional, Sequence, Tuple

import numpy as np

from ..attacks import parse
from ..attitude import RecoveryConfig
from ..constants import SENSORS
from ..estimator import MASK, SvsfConfig, refine_model
from ..guard import GROUPS, DetectorConfig, GuardConfig, make_guard
from ..layout import DIAG, FRAME, FRESH, STATE
from ..thresholds import tail_threshold
from ..vehicles import load_preset
from .attitude_replay import attitude_recovery
from .frames import frames_from_record, inject
from .judged import CALIBRATION, JUDGED, REASONS, TOO_SHORT, WARMUP, Stretch, stretches, summary, timeline, why_not
from .record import FlightRecord, check_record

#: the grid of the judged-stretch timeline, s
JUDGE_STEP = 0.02

SENSOR_NAMES = (None,) + SENSORS


@dataclass(frozen=True)
class ReplayConfig:
    """Settings of a replay. ``nominal``: the nominal stretch (s, from the record's start);
    None finds the airborne stretch. Its first ``calibration_fraction`` calibrates, the rest
    is held out for the false-alarm count. ``vehicle``: the preset whose model the online
    calibration starts from."""

    vehicle: str = "f450"
    nominal: Optional[Tuple[float, float]] = None
    calibration_fraction: float = field(default=0.5, metadata={"unit": "-"})
    #: fit windows (position samples) the attitude calibration chooses from
    windows: Tuple[int, ...] = (5, 7, 9, 11)
    #: rotor-drag coefficient per unit mass allowed to the attitude calibration, 1/s
    drag_range: Tuple[float, float] = field(default=(0.0, 1.5), metadata={"unit": "1/s"})
    #: a constant wind is fitted only on calibration parts at least this long (on short
    #: stretches of steady flight drag and wind cannot be told apart), s
    wind_min_s: float = field(default=60.0, metadata={"unit": "s"})
    max_span_s: float = field(default=1.5, metadata={"unit": "s"})
    false_alarms_per_hour: float = field(default=0.01, metadata={"unit": "1/h"})
    persist: int = field(default=3, metadata={"unit": "ticks"})
    #: counts of the detector in seconds (converted to ticks at the log's rate)
    warmup_s: float = field(default=2.0, metadata={"unit": "s"})
    release_s: float = field(default=0.2, metadata={"unit": "s"})
    confirm_s: float = field(default=0.05, metadata={"unit": "s"})
    #: below this mean motor command (averaged over 1 s) the vehicle counts as on the ground
    airborne_command: float = field(default=0.25, metadata={"unit": "-"})
    #: beyond this tilt of the log's own attitude the flight is no longer nominal (from the
    #: first such sample after take-off on)
    max_tilt_deg: float = field(default=45.0, metadata={"unit": "deg"})
    #: trimmed from each end of the airborne stretch (take-off and landing transients), s
    margin_s: float = field(default=3.0, metadata={"unit": "s"})
    #: the detector is calibrated only on at least this much nominal flight after its warm-up, s
    min_calibration_s: float = field(default=20.0, metadata={"unit": "s"})
    #: the guard judges only logs whose IMU streams at least this fast (the model's rate
    #: prediction integrates between samples), Hz
    min_imu_hz: float = field(default=20.0, metadata={"unit": "Hz"})
    #: a moment is judged only with an IMU sample within this much of it, s
    imu_gap_s: float = field(default=0.25, metadata={"unit": "s"})
    #: ... with a valid position fix within this much of it (or 3 position periods), s
    position_gap_s: float = field(default=1.0, metadata={"unit": "s"})
    #: ... with an attitude and a heading sample within this much of it, s
    attitude_gap_s: float = field(default=1.0, metadata={"unit": "s"})
    #: calibrate on this log even when the vehicle file has a ``[log_detector]`` table
    self_calibrate: bool = False

    def __post_init__(self) -> None:
        if not 0.05 <= self.calibration_fraction <= 1.0:
            raise ValueError(f"calibration_fraction must be in [0.05, 1], got {self.calibration_fraction!r}")
        if self.nominal is not None:
            a, b = self.nominal
            if not (math.isfinite(a) and math.isfinite(b) and b > a):
                raise ValueError(f"nominal must be (t0, t1) with t1 > t0, got {self.nominal!r}")
        if not self.windows or any(not (3 <= w <= 16) for w in self.windows):
            raise ValueError(f"windows must be fit windows of 3 to 16 samples, got {self.windows!r}")

    def calibration_end(self, t0: float, t1: float) -> float:
        """Where the calibration part of the nominal stretch ``[t0, t1]`` ends (s): after its
        first ``calibration_fraction``, and at least the warm-up plus ``min_calibration_s``
        (and 1 s of margin) in, so that a short flight calibrates on what the detector needs
        and is judged on the rest (never beyond ``t1``)."""
        need = self.warmup_s + self.min_calibration_s + 1.0
        return min(t1, t0 + max(self.calibration_fraction * (t1 - t0), need))


def nominal_stretch(record: FlightRecord, cfg: ReplayConfig) -> Tuple[float, float, str]:
    """The nominal stretch (t0, t1) and how it was chosen: ``cfg.nominal``; else the longest
    stretch with the mean motor command above ``airborne_command`` (with a position), less
    ``margin_s`` at each end; else, without motors, the whole record where a position and a
    heading exist."""
    if cfg.nominal is not None:
        return float(cfg.nominal[0]), float(cfg.nominal[1]), "given"
    if record.motors is not None and len(record.motors) > 10:
        # The longest stretch the guard could judge (airborne, controlled, every stream
        # present and valid: imuguard.logs.judged); else the longest airborne, controlled one.
        t, labels, _ = timeline(record, cfg)
        runs = stretches(t, labels, JUDGE_STEP)
        cand = [r for r in runs if r.label == JUDGED]
        how = ("airborne: mean motor command above the airborne level, "
               f"{cfg.margin_s:g} s trimmed at each end, with every stream present and valid")
        if not cand:
            loose = np.isin(np.asarray(labels, dtype=object), list(REASONS[3:]) + [JUDGED])
            cand = [r for r in stretches(t, list(np.where(loose, JUDGED, "x")), JUDGE_STEP) if r.label == JUDGED]
            how = f"airborne: mean motor command above the airborne level, {cfg.margin_s:g} s trimmed at each end"
        if cand:
            best = max(cand, key=lambda r: r.seconds)
            if best.seconds > 1.0:
                return best.t0, best.t1, how
        how = "the whole record (the motor commands never stay above the airborne level for long)"
    else:
        how = "the whole record (no motor channel)"
    if record.meta.get("height_reference") == "takeoff" and record.position is not None and len(record.position):
        # Heights above the take-off point: airborne above 1 m, the longest such stretch.
        up = -record.position["p"][:, 2] > 1.0
        t = record.position.t
        edges = np.flatnonzero(np.diff(np.concatenate(([0], up.astype(np.int8), [0]))))
        runs = [(t[a], t[b - 1]) for a, b in zip(edges[::2], edges[1::2])]
        if runs:
            a, b = max(runs, key=lambda r: r[1] - r[0])
            if b - a > 2 * cfg.margin_s:
                return float(a + cfg.margin_s), float(b - cfg.margin_s), (
                    f"airborne: more than 1 m above take-off, {cfg.margin_s:g} s trimmed at each end")
    spans = [s.t for s in (record.position, record.heading) if s is not None and len(s)]
    if not spans:
        return 0.0, record.duration, "the whole record"
    return float(max(t[0] for t in spans)), float(min(t[-1] for t in spans)), how


def _guard(params, dt: float, detector: DetectorConfig, fdi: bool, window: int = 7, max_span_s: float = 0.5):
    g = GuardConfig(detector=detector, fdi=fdi, recover=True, chattering=False,
                    recovery=RecoveryConfig(window=window, max_span_s=max_span_s))
    return make_guard([params], replace(g, svsf=replace(g.svsf, dt=dt)), 1.0 / dt)


def _online_calibration(params, frames: np.ndarray, dt: float):
    """The model's parameter groups refined on ``frames`` (imuguard.refine_model)."""
    n = frames.shape[0]
    z = np.zeros((n, STATE.width))
    z[:, STATE.position] = frames[:, FRAME.position]
    z[:, STATE.attitude] = frames[:, FRAME.attitude]
    z[:, STATE.rates] = frames[:, FRAME.gyro]
    bits = frames[:, FRAME.fresh].astype(np.int64)
    fresh = np.full(n, MASK["rates"], dtype=np.int64)
    fresh[(bits & FRESH.position) != 0] |= MASK["position"]
    fresh[(bits & FRESH.attitude) != 0] |= MASK["roll_pitch"] | MASK["yaw"]
    u = frames[:, FRAME.u_prev]
    return refine_model(params, u, z, fresh.astype(np.uint16), SvsfConfig(dt=dt))


def _detector_calibration(params, dt: float, frames, persist: int, fa_per_hour: float,
                          warmup: int, release: int, confirm: int, fit: Tuple[int, float]
                          ) -> Tuple[DetectorConfig, dict]:
    """Nominal values and thresholds from monitoring replays over ``frames`` (one array, or
    a list of stretches, each replayed from its own start; the procedure of
    imuguard.sim.calibrate_detector, on logs): the mean ratio pooled over every tick after
    each warm-up, and the per-second maxima of all stretches in one tail fit."""
    parts = [frames] if isinstance(frames, np.ndarray) else list(frames)
    base = DetectorConfig(persist=persist, warmup=warmup, release=release, confirm=confirm)
    rs = []
    for fr in parts:
        diag, _ = _guard(params, dt, base, False, *fit).run(fr)
        if diag.shape[0] - warmup >= max(10, persist):
            rs.append(diag[warmup:, DIAG.ratio])
    if not rs:
        raise ValueError("the calibration part of the nominal stretch is too short for the detector")
    r_all = np.concatenate(rs)
    seen = r_all.sum(axis=0) > 0
    nominal = np.where(seen, r_all.mean(axis=0), 1.0)
    nominal = np.where(nominal > 0, nominal, 1.0)
    per_s = max(1, int(round(1.0 / dt)))
    blocks = []
    for r in rs:
        ratio = r / nominal
        held = np.lib.stride_tricks.sliding_window_view(ratio, persist, axis=0).min(axis=-1)
        m = held.shape[0] // per_s
        blocks.append(held[: m * per_s].reshape(m, per_s, -1).max(axis=1) if m else held.max(axis=0, keepdims=True))
    maxima = np.concatenate(blocks)
    rate = fa_per_hour / 3600.0 / len(GROUPS)
    thr, ev = [], {}
    for k, name in enumerate(GROUPS):
        if not seen[k]:
            thr.append(1e30)
            ev[name] = {"unused": True}
            continue
        x, e = tail_threshold(maxima[:, k], rate)
        thr.append(max(x, 1.0 + 1e-6))
        ev[name] = e
    d = DetectorConfig(nominal=tuple(float(v) for v in nominal), threshold=tuple(float(v) for v in thr),
                       persist=persist, warmup=warmup, release=release, confirm=confirm)
    return d, {"seconds": float(sum(b.shape[0] for b in blocks)), "evidence": ev}


def _onsets(diag: np.ndarray, t: np.ndarray) -> List[dict]:
    """Each run of ticks with anomaly bits set: its start and end (s), the groups that were
    anomalous during it, and the sensor isolated by its end (None if none)."""
    a = diag[:, DIAG.anomaly].astype(np.int64)
    out = []
    k = 0
    n = a.size
    while k < n:
        if a[k] == 0:
            k += 1
            continue
        j = k
        bits = 0
        while j < n and a[j] != 0:
            bits |= int(a[j])
            j += 1
        iso = int(diag[j - 1, DIAG.isolated])
        out.append({"t": float(t[k]), "until": float(t[j - 1]),
                    "groups": [g for b, g in enumerate(GROUPS) if bits & (1 << b)],
                    "isolated": SENSOR_NAMES[iso] if 0 <= iso < len(SENSOR_NAMES) else None})
        k = j
    return out


def _held_out(onsets: List[dict], t0: float, t1: float) -> List[dict]:
    """The detections that start in [t0, t1) (the held-out part: false alarms)."""
    return [o for o in onsets if t0 <= o["t"] < t1]


def _attack_verdict(detections: List[dict], attacks: Sequence[str], onset: float, clean_end: float,
                    isolated: Tuple[Optional[str], Optional[float]]) -> dict:
    """The report's ``attack`` block: the first detection from the onset to the end of the
    clean nominal stretch (later ones may be the log's own events, a crash, not the attack's)."""
    after = [d for d in detections if onset <= d["t"] < max(clean_end, onset)]
    first = after[0] if after else None
    return {"specs": list(attacks), "start": onset, "window_end": max(clean_end, onset),
            "detected_at": None if first is None else first["t"],
            "delay_s": None if first is None else first["t"] - onset,
            "groups": None if first is None else first["groups"],
            "isolated": isolated[0],
            "isolation_delay_s": None if isolated[1] is None else isolated[1] - onset}


def _blocker(record: FlightRecord, cfg: ReplayConfig) -> Optional[str]:
    """Why the guard cannot judge any of this log, or None."""
    need = {"imu": record.imu, "attitude": record.attitude, "position": record.position,
            "heading": record.heading, "motors": record.motors}
    missing = [k for k, st in need.items() if st is None or len(st) < 2]
    if missing:
        why = (f"the detector needs the {', '.join(missing)} stream{'s' if len(missing) > 1 else ''}, "
               "which the log does not have")
        if "position" in missing and any(k == "position" for k, *_ in record.invalid):
            whys = sorted({w for k, _, _, w in record.invalid if k == "position"})
            why += f" as valid samples (the log marks its position invalid: {'; '.join(whys)})"
        return why
    if record.motor_count != 4:
        return (f"the vehicle has {record.motor_count} rotors; the guard's model is a quadrotor's "
                "(multirotors are issue 17)")
    if record.imu.rate_hz < cfg.min_imu_hz:
        return (f"the IMU is logged at {record.imu.rate_hz:.1f} Hz, under the {cfg.min_imu_hz:g} Hz the "
                "model's rate prediction needs")
    return None


def _labelled(record: FlightRecord, cfg: ReplayConfig, blocker: Optional[str],
              calibration: Optional[Tuple[float, float]]) -> Tuple[np.ndarray, np.ndarray, dict]:
    """The timeline (imuguard.logs.judged) with the calibration part and the blocker in it."""
    t, labels, facts = timeline(record, cfg, JUDGE_STEP)
    lab = np.asarray(labels, dtype=object)
    if blocker is not None:
        lab[lab == JUDGED] = blocker
    elif calibration is not None:
        lab[(lab == JUDGED) & (t >= calibration[0]) & (t < calibration[1])] = CALIBRATION
    return t, lab, facts


def _judged_block(record: FlightRecord, t: np.ndarray, lab: np.ndarray, facts: dict) -> dict:
    items = stretches(t, list(lab), JUDGE_STEP)
    items = [Stretch(x.t0, x.t1, why_not(record, x.label, x.t0, x.t1)) for x in items]
    out = summary(items, facts["airborne_s"])
    out.update(airborne_command=round(facts["airborne_command"], 4), loss_of_control_at=facts["loss_of_control_at"],
               stretches=[x.to_dict() for x in items])
    return out


def guard_replay(record: FlightRecord, cfg: ReplayConfig, stretch: Tuple[float, float],
                 window: int = 7, flying: bool = True, until: Optional[float] = None) -> dict:
    """The guard over every stretch of ``record`` it can judge (imuguard.logs.judged),
    calibrated on the first part of ``stretch`` (module docstring); its recovery and
    cross-check fit ``window`` position samples (the attitude calibration's choice). Returns
    the report's ``guard`` block (with ``judged``) plus ``"series"``; when nothing can be
    judged, ``skipped`` says why and ``judged`` shows the reasons per stretch."""
    blocker = _blocker(record, cfg)
    if blocker is None and not flying:
        blocker = ("no airborne stretch in the motor commands (mean command above the airborne level for a "
                   "while): the model-based detector needs flight")
    t0, t1 = stretch
    split = cfg.calibration_end(t0, t1)
    preset = load_preset(cfg.vehicle)
    fleet = None
    if preset.log_detector and not cfg.self_calibrate:
        from .fleet import LogDetector

        fleet = LogDetector.from_table(preset.log_detector, preset.source)
        split = t0 = -math.inf  # no calibration part: every judged stretch is held out
    if blocker is None:
        dt = float(np.median(np.diff(record.imu.t)))
        t_start = max(st.t[0] for st in (record.imu, record.attitude, record.position, record.heading, record.motors))
        frames = frames_from_record(record, t_start, record.imu.t[-1])
        tf = frames[:, FRAME.t]
        if fleet is not None:
            if not fleet.fits(1.0 / dt):
                blocker = (f"the vehicle file's detector was calibrated at {fleet.rate_hz:.1f} Hz; this log's IMU runs at "
                           f"{1.0 / dt:.1f} Hz (more than {100 * 0.2:.0f} % off): calibrate on logs of this rate")
        else:
            _, lab0, _ = _labelled(record, cfg, None, None)
            ok_frames = (lab0 == JUDGED)[np.clip((tf / JUDGE_STEP).astype(np.int64), 0, lab0.size - 1)]
            cal = ok_frames & (tf >= t0) & (tf < split)
            have = float(cal.sum()) * dt - cfg.warmup_s
            if have < cfg.min_calibration_s:
                blocker = (f"the calibration part of the nominal stretch ({t0:.1f}-{split:.1f} s) gives {max(have, 0.0):.1f} s "
                           f"after the {cfg.warmup_s:g} s warm-up; the detector needs at least {cfg.min_calibration_s:g} s "
                           "of nominal flight to calibrate its thresholds (or a vehicle file calibrated on other "
                           "flights: imuguard calibrate --from-logs)")
    t, lab, facts = _labelled(record, cfg, blocker, None if (blocker or fleet) else (t0, split))
    if blocker is not None:
        return {"skipped": blocker, **_judged_block(record, t, lab, facts)}

    ticks = lambda x: max(1, int(round(x / dt)))  # noqa: E731
    warm, rel, conf = ticks(cfg.warmup_s), ticks(cfg.release_s), ticks(cfg.confirm_s)
    base = preset.model_params()
    if fleet is not None:
        params, refined, relative = base, [], []
        calib_note = f"the model of {preset.source} (calibrated on other flights), no per-log calibration"
        window = fleet.window
        fit = (int(window), float(1.5 * (window - 1) / max(record.position.rate_hz, 1e-6)))
        detector = fleet.detector(dt)
        warm = detector.warmup
        evidence = {"seconds": fleet.seconds}
        calibration = {"mode": "vehicle file", "file": preset.source, "logs": list(fleet.logs),
                       "seconds": fleet.seconds, "rate_hz": fleet.rate_hz,
                       "note": "thresholds and model from the vehicle file; every judged stretch is held out"}
    else:
        try:
            calib = _online_calibration(base, frames[cal], dt)
            params, refined, relative, calib_note = calib.params, list(calib.refined), list(calib.relative), None
        except ValueError as exc:
            # The regressions gave a physically impossible model (e.g. an inertia that breaks the
            # triangle inequality): keep the preset's model and say so.
            params, refined, relative = base, [], []
            calib_note = f"online calibration rejected ({exc}); the {cfg.vehicle} model is used as is"
        # The position fit spans window - 1 position periods; allow half as much again for jitter.
        fit = (int(window), float(1.5 * (window - 1) / max(record.position.rate_hz, 1e-6)))
        detector, evidence = _detector_calibration(params, dt, frames[cal], cfg.persist, cfg.false_alarms_per_hour,
                                                   warm, rel, conf, fit)
        calibration = {"mode": "self", "from": t0, "to": split,
                       "note": "calibrated on the first part of this log's nominal stretch; judged elsewhere"}
    # One guard run per candidate stretch (the calibration part's included: the estimator
    # converges over its warm-up there); each stretch's first warmup_s is not judged.
    cand = (lab == JUDGED) | (lab == CALIBRATION)
    runs = [x for x in stretches(t, list(np.where(cand, JUDGED, "-")), JUDGE_STEP) if x.label == JUDGED]
    onsets, segments, series = [], [], []
    isolation = None
    for x in runs:
        sel = (tf >= x.t0) & (tf < x.t1)
        g_lab = (t >= x.t0) & (t < x.t1)
        if sel.sum() <= warm + ticks(1.0):
            lab[g_lab] = TOO_SHORT
            continue
        g = _guard(params, dt, detector, True, *fit)
        diag, _ = g.run(frames[sel])
        ts = tf[sel]
        warm_end = ts[min(warm, ts.size - 1)]
        lab[g_lab & (t < warm_end) & (lab == JUDGED)] = WARMUP
        seg_onsets = _onsets(diag, ts)
        onsets += seg_onsets
        iso, at = g.isolated()[0], g.isolation_time()[0]
        segments.append({"from": x.t0, "to": x.t1, "isolated": iso, "isolation_time": None if iso is None else at})
        if iso is not None and isolation is None:
            isolation = (iso, at)
        series.append((ts, diag[:, DIAG.ratio] / np.asarray(detector.threshold), diag[:, DIAG.state], diag[:, DIAG.source]))
    judged_at = lambda x: lab[min(max(int(x / JUDGE_STEP), 0), lab.size - 1)] == JUDGED  # noqa: E731
    judged = [o for o in onsets if judged_at(o["t"])]
    end = math.inf if fleet is not None else t1  # with a vehicle file every judged stretch is held out
    held_out = _held_out(judged, split, end if until is None else min(end, until))
    in_cal = _held_out(onsets, t0, split)
    cat = (lambda k: np.concatenate([sr[k] for sr in series]) if series else np.zeros(0))
    return {
        "rate_hz": round(1.0 / dt, 2),
        "ticks": int(sum(sr[0].size for sr in series)),
        "from": float(series[0][0][0]) if series else t0,
        "to": float(series[-1][0][-1]) if series else t1,
        "vehicle_model": cfg.vehicle,
        "calibration": calibration,
        "recovery_fit": {"window": fit[0], "max_span_s": round(fit[1], 4)},
        "online_calibration": {"refined": refined, "relative": [round(v, 4) for v in relative],
                               "note": calib_note},
        "detector": {"nominal": list(detector.nominal), "threshold": list(detector.threshold),
                     "calibration_seconds": evidence["seconds"], "persist": cfg.persist,
                     "false_alarms_per_hour_target": cfg.false_alarms_per_hour},
        "detections": onsets,
        "judged_detections": len(judged),
        "false_alarms_held_out": len(held_out),
        "held_out": [max(split, 0.0), end],
        "detections_in_calibration": len(in_cal),
        "isolated": isolation[0] if isolation else None,
        "isolation_time": isolation[1] if isolation else None,
        "segments": segments,
        **_judged_block(record, t, lab, facts),
        "series": {"t": cat(0), "ratio_over_threshold": (np.concatenate([sr[1] for sr in series])
                                                          if series else np.zeros((0, len(GROUPS)))),
                   "state": cat(2), "source": cat(3)},
    }


# ---------------------------------------------------------------------------------------
# the whole replay


def replay(record: FlightRecord, cfg: ReplayConfig = ReplayConfig(), attacks: Sequence[str] = ()) -> dict:
    """Replay ``record`` (module docstring): returns the JSON report (without time series)
    and, under ``"_series"``, the arrays for the plot."""
    check_record(record)
    if not isinstance(cfg, ReplayConfig):
        raise TypeError(f"cfg must be a ReplayConfig, got {type(cfg).__name__}")
    if isinstance(attacks, (str, bytes)):
        raise TypeError("attacks must be a list of attack specs, not one string")
    stretch_t0, stretch_t1, how = nominal_stretch(record, cfg)
    starts = [parse(a).start for a in attacks]
    if starts and min(starts) < cfg.calibration_end(stretch_t0, stretch_t1):
        raise ValueError(f"the attack starts at {min(starts):g} s, inside the calibration part of the nominal "
                         f"stretch ({stretch_t0:.1f}-{cfg.calibration_end(stretch_t0, stretch_t1):.1f} s): start it later")
    clean_end = stretch_t1
    if starts:
        stretch_t1 = min(stretch_t1, min(starts))  # nothing after the onset is nominal
    rec = inject(record, attacks) if attacks else record
    att = attitude_recovery(rec, cfg, (stretch_t0, stretch_t1))
    window = (att.get("calibration") or {}).get("window", 7)
    flying = how == "given" or how.startswith("airborne")
    # The guard calibrates on the clean stretch's first part, whatever the attack's onset.
    grd = guard_replay(rec, cfg, (stretch_t0, clean_end), window, flying, until=min(starts) if starts else None)
    series = {"attitude": att.pop("series", None), "guard": grd.pop("series", None)}
    skipped = {k: v["skipped"] for k, v in (("attitude_recovery", att), ("guard", grd)) if "skipped" in v}
    report = {
        "log": record.path,
        "format": record.format,
        "samples": record.samples,
        "duration": round(record.duration, 3),
        "streams": record.summary()["streams"],
        "nominal_stretch": {"from": stretch_t0, "to": stretch_t1, "chosen": how,
                            "calibration_until": cfg.calibration_end(stretch_t0, clean_end)},
        "detections": grd.get("detections", []),
        "isolated": grd.get("isolated"),
        "attitude_recovery": att if "skipped" not in att else None,
        "guard": ({k: v for k, v in grd.items() if k != "detections"} if "skipped" not in grd
                  else {k: v for k, v in grd.items()}),
        "skipped": skipped,
        "notes": list(rec.notes),
        "events": [{"t": t, "text": s} for t, s in record.events],
    }
    if attacks:
        report["attack"] = _attack_verdict(report["detections"], attacks, min(starts), clean_end,
                                           (grd.get("isolated"), grd.get("isolation_time")))
    report["_series"] = series
    return report


__all__ = ["ReplayConfig", "replay", "nominal_stretch", "guard_replay"]
