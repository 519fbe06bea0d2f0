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
from dataclasses import replace
from typing import List, Optional, Sequence, Tuple

import numpy as np

from ..attacks import parse
from ..constants import SENSORS
from ..guard import GROUPS
from ..layout import DIAG, FRAME
from ..vehicles import load_preset
from .attitude_replay import attitude_recovery
from .calibration import RATE_TOLERANCE, LogDetector, detector_calibration, log_guard, online_calibration
from .config import ReplayConfig
from .frames import frames_from_record, inject
from .judged import blocker as log_blocker
from .judged import (CALIBRATION, JUDGED, envelope, envelope_limits, REASONS, STEP, TOO_SHORT, WARMUP, Stretch, labelled, stretches,
                     summary, timeline, why_not)
from .record import FlightRecord, check_record


SENSOR_NAMES = (None,) + SENSORS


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
        runs = stretches(t, labels, STEP)
        cand = [r for r in runs if r.label == JUDGED]
        how = ("airborne: mean motor command above the airborne level, "
               f"{cfg.margin_s:g} s trimmed at each end, with every stream present and valid")
        if not cand:
            loose = np.isin(np.asarray(labels, dtype=object), list(REASONS[3:]) + [JUDGED])
            cand = [r for r in stretches(t, list(np.where(loose, JUDGED, "x")), STEP) if r.label == JUDGED]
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


def _judged_block(record: FlightRecord, t: np.ndarray, lab: np.ndarray, facts: dict) -> dict:
    items = stretches(t, list(lab), STEP)
    items = [Stretch(x.t0, x.t1, why_not(record, x.label, x.t0, x.t1)) for x in items]
    out = summary(items, facts["airborne_s"])
    out.update(airborne_command=round(facts["airborne_command"], 4), loss_of_control_at=facts["loss_of_control_at"],
               envelope=facts.get("envelope"), stretches=[x.to_dict() for x in items])
    return out


def guard_replay(record: FlightRecord, cfg: ReplayConfig, stretch: Tuple[float, float],
                 window: int = 7, flying: bool = True, until: Optional[float] = None) -> dict:
    """The guard over every stretch of ``record`` it can judge (imuguard.logs.judged),
    calibrated on the first part of ``stretch`` (module docstring); its recovery and
    cross-check fit ``window`` position samples (the attitude calibration's choice). Returns
    the report's ``guard`` block (with ``judged``) plus ``"series"``; when nothing can be
    judged, ``skipped`` says why and ``judged`` shows the reasons per stretch."""
    blocker = log_blocker(record, cfg)
    if blocker is None and not flying:
        blocker = ("no airborne stretch in the motor commands (mean command above the airborne level for a "
                   "while): the model-based detector needs flight")
    t0, t1 = stretch
    split = cfg.calibration_end(t0, t1)
    preset = load_preset(cfg.vehicle)
    fleet = None
    if preset.log_detector and not cfg.self_calibrate:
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
                           f"{1.0 / dt:.1f} Hz (more than {100 * RATE_TOLERANCE:.0f} % off): calibrate on logs of this rate")
        else:
            tg, lab0, _ = labelled(record, cfg, None, None)  # the candidates, before calibration
            ok_frames = (lab0 == JUDGED)[np.clip((tf / STEP).astype(np.int64), 0, lab0.size - 1)]
            cal = ok_frames & (tf >= t0) & (tf < split)
            have = float(cal.sum()) * dt - cfg.warmup_s
            if have < cfg.min_calibration_s:
                blocker = (f"the calibration part of the nominal stretch ({t0:.1f}-{split:.1f} s) gives {max(have, 0.0):.1f} s "
                           f"after the {cfg.warmup_s:g} s warm-up; the detector needs at least {cfg.min_calibration_s:g} s "
                           "of nominal flight to calibrate its thresholds (or a vehicle file calibrated on other "
                           "flights: imuguard calibrate --from-logs)")
    limits = None
    if blocker is None:
        if fleet is not None:
            limits = fleet.envelope
        else:
            limits = envelope_limits(envelope(record, tg), (lab0 == JUDGED) & (tg >= t0) & (tg < split),
                                     cfg.envelope_margin)
    t, lab, facts = labelled(record, cfg, blocker, None if (blocker or fleet) else (t0, split), limits)
    if blocker is not None:
        return {"skipped": blocker, **_judged_block(record, t, lab, facts)}

    ticks = lambda x: max(1, int(round(x / dt)))  # noqa: E731
    warm, rel, conf = ticks(cfg.warmup_s), ticks(cfg.release_s), ticks(cfg.confirm_s)
    base = record.model(preset.model_params())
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
            calib = online_calibration(base, frames[cal], dt)
            params, refined, relative, calib_note = calib.params, list(calib.refined), list(calib.relative), None
        except ValueError as exc:
            # The regressions gave a physically impossible model (e.g. an inertia that breaks the
            # triangle inequality): keep the preset's model and say so.
            params, refined, relative = base, [], []
            calib_note = f"online calibration rejected ({exc}); the {cfg.vehicle} model is used as is"
        # The position fit spans window - 1 position periods; allow half as much again for jitter.
        fit = (int(window), float(1.5 * (window - 1) / max(record.position.rate_hz, 1e-6)))
        detector, evidence = detector_calibration(params, dt, frames[cal], cfg.persist, cfg.false_alarms_per_hour,
                                                   warm, rel, conf, fit)
        detector = replace(detector, imu_confirm=ticks(cfg.imu_confirm_s) if cfg.imu_confirm_s > 0 else 0)
        calibration = {"mode": "self", "from": t0, "to": split,
                       "note": "calibrated on the first part of this log's nominal stretch; judged elsewhere"}
    # One guard run per candidate stretch (the calibration part's included: the estimator
    # converges over its warm-up there); each stretch's first warmup_s is not judged.
    cand = (lab == JUDGED) | (lab == CALIBRATION)
    runs = [x for x in stretches(t, list(np.where(cand, JUDGED, "-")), STEP) if x.label == JUDGED]
    onsets, segments, series = [], [], []
    isolation = None
    for x in runs:
        sel = (tf >= x.t0) & (tf < x.t1)
        g_lab = (t >= x.t0) & (t < x.t1)
        if sel.sum() <= warm + ticks(1.0):
            lab[g_lab] = TOO_SHORT
            continue
        g = log_guard(params, dt, detector, True, *fit)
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
    judged_at = lambda x: lab[min(max(int(x / STEP), 0), lab.size - 1)] == JUDGED  # noqa: E731
    judged = [o for o in onsets if judged_at(o["t"])]
    end = math.inf if fleet is not None else t1  # with a vehicle file every judged stretch is held out
    held_out = _held_out(judged, split, end if until is None else min(end, until))
    in_cal = _held_out(onsets, t0, split)
    cat = (lambda k: np.concatenate([sr[k] for sr in series]) if series else np.zeros(0))
    return {
        "rate_hz": round(1.0 / dt, 2),
        "ticks": int(sum(sr[0].size for sr in series)),
        "from": float(series[0][0][0]) if series else max(t0, 0.0),
        "to": float(series[-1][0][-1]) if series else t1,
        "vehicle_model": cfg.vehicle,
        "frame": {"layout": params.layout, "motors": params.rotor_count,
                  "from": "the log" if record.layout else f"the {cfg.vehicle} preset"},
        "calibration": calibration,
        "recovery_fit": {"window": fit[0], "max_span_s": round(fit[1], 4)},
        "online_calibration": {"refined": refined, "relative": [round(v, 4) for v in relative],
                               "note": calib_note},
        "detector": {"nominal": list(detector.nominal), "threshold": list(detector.threshold),
                     "imu_confirm_s": round(detector.imu_confirm * dt, 4),
                     "calibration_seconds": evidence["seconds"], "persist": cfg.persist,
                     "false_alarms_per_hour_target": cfg.false_alarms_per_hour},
        "detections": onsets,
        "judged_detections": len(judged),
        "false_alarms_held_out": len(held_out),
        "held_out": [max(split, 0.0), None if math.isinf(end) else end],  # None: to the end of the log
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
    fleet = bool(load_preset(cfg.vehicle).log_detector) and not cfg.self_calibrate  # no calibration part
    if starts and not fleet and min(starts) < cfg.calibration_end(stretch_t0, stretch_t1):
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
        "invalid": record.summary()["invalid"],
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
