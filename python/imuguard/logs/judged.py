"""Which stretches of a log the guard can judge, and why not the rest.

The guard judges a moment of a flight only when everything it reads is there and means what
the model assumes: the vehicle is airborne and under control, the position is a valid fix,
the IMU, attitude and heading stream at usable rates, and the vehicle is one the model
describes. :func:`timeline` labels the whole record on a fine time grid with the first reason
that fails, in the order of :data:`REASONS`, and returns the stretches of equal label.

Units: s from the record's start.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..vehicles import LAYOUTS
from .record import FlightRecord

#: Labels in the order they are tested; the first that applies names a moment.
REASONS = (
    "on the ground",            # mean motor command under the airborne level (or no motors)
    "take-off or landing",      # within margin_s of leaving or reaching the ground
    "loss of control",          # after the log's own attitude first tilts beyond max_tilt
    "no IMU",                   # no IMU sample within imu_gap_s (or no IMU stream)
    "no valid position",        # no valid position fix within position_gap_s
    "no attitude or heading",   # no attitude / heading sample within attitude_gap_s
)
JUDGED = "judged"
#: the timeline's grid, s
STEP = 0.02
#: Labels the replay adds inside the candidate stretches.
CALIBRATION = "calibration part (self-calibration)"
OUTSIDE = "outside the calibrated envelope"
WARMUP = "estimator warm-up"
TOO_SHORT = "stretch too short to judge"


@dataclass(frozen=True)
class Stretch:
    """``[t0, t1)`` in s with one label (:data:`JUDGED` or a reason)."""

    t0: float
    t1: float
    label: str

    @property
    def seconds(self) -> float:
        return self.t1 - self.t0

    def to_dict(self) -> dict:
        return {"from": round(self.t0, 3), "to": round(self.t1, 3), "judged": self.label == JUDGED,
                "reason": None if self.label == JUDGED else self.label}


def _near(t_grid: np.ndarray, t_samples: Optional[np.ndarray], gap: float) -> np.ndarray:
    """Per grid time: is there a sample within ``gap`` s before it (the sample held until
    then) and within ``gap`` s after it?"""
    if t_samples is None or t_samples.size == 0:
        return np.zeros(t_grid.size, bool)
    k = np.searchsorted(t_samples, t_grid, side="right")
    before = np.where(k > 0, t_grid - t_samples[np.maximum(k - 1, 0)], np.inf)
    after = np.where(k < t_samples.size, t_samples[np.minimum(k, t_samples.size - 1)] - t_grid, np.inf)
    return (before <= gap) & (after <= gap)


def airborne_mask(record: FlightRecord, t_grid: np.ndarray, cfg) -> Tuple[np.ndarray, float]:
    """Per grid time: is the vehicle airborne, and the command level used? Airborne: the mean
    motor command over 1 s above ``min(cfg.airborne_command, 0.6 x hover)``, hover being the
    75th percentile of the commands of the armed vehicle (a vehicle that hovers at 0.2 must
    not count as landed). Before the position first moves (an EKF origin not set) counts as
    not airborne, as a vehicle cannot be judged there."""
    m = record.motors
    if m is None or len(m) < 10:
        return np.zeros(t_grid.size, bool), cfg.airborne_command
    mean_u = m["u"].mean(axis=1)
    width = max(1, int(round(1.0 / max(float(np.median(np.diff(m.t))), 1e-6))))
    smooth = np.convolve(mean_u, np.ones(width) / width, mode="same")
    armed = smooth[smooth > 0.05]
    level = cfg.airborne_command
    if armed.size:
        level = min(level, 0.6 * float(np.quantile(armed, 0.75)))
    level = max(level, 0.08)
    on = np.interp(t_grid, m.t, (smooth > level).astype(float)) > 0.5
    on &= (t_grid >= m.t[0]) & (t_grid <= m.t[-1])
    return on, level


def _trim(mask: np.ndarray, dt: float, margin: float) -> np.ndarray:
    """``mask`` with ``margin`` s removed at both ends of each run."""
    k = int(round(margin / dt))
    if k <= 0:
        return mask.copy()
    out = mask.copy()
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    for a, b in zip(edges[::2], edges[1::2]):
        out[a : min(a + k, b)] = False
        out[max(b - k, a) : b] = False
    return out


def tilt_onset(record: FlightRecord, after: float, max_tilt_deg: float) -> float:
    """The first time after ``after`` the log's own attitude tilts beyond ``max_tilt_deg``
    (inf if never, or without an attitude)."""
    a = record.attitude
    if a is None or len(a) < 2:
        return math.inf
    e = a["euler"]
    tilt = np.arccos(np.clip(np.cos(e[:, 0]) * np.cos(e[:, 1]), -1.0, 1.0))
    bad = a.t[(tilt > math.radians(max_tilt_deg)) & (a.t > after)]
    return float(bad[0]) if bad.size else math.inf


def timeline(record: FlightRecord, cfg, step: float = 0.02) -> Tuple[np.ndarray, List[str], Dict[str, float]]:
    """The record on a grid of ``step`` s: grid times, the label of each (:data:`REASONS`
    or :data:`JUDGED`, "judged" meaning only "a candidate" before the replay takes out its
    calibration part and warm-ups), and facts for the report (airborne level and seconds)."""
    t_end = record.duration
    t = np.arange(0.0, max(t_end, step), step)
    labels = np.full(t.size, JUDGED, dtype=object)
    airborne, level = airborne_mask(record, t, cfg)
    flying = _trim(airborne, step, cfg.margin_s)
    first_up = float(t[np.argmax(airborne)]) if airborne.any() else math.inf
    lost = tilt_onset(record, first_up, cfg.max_tilt_deg)
    imu = record.imu.t if record.imu is not None else None
    pos = record.position.t if record.position is not None else None
    att_t = record.attitude.t if record.attitude is not None else None
    hd_t = record.heading.t if record.heading is not None else None
    pos_gap = cfg.position_gap_s
    if record.position is not None and len(record.position) > 1:
        pos_gap = max(pos_gap, 3.0 / max(record.position.rate_hz, 1e-6))
    tests = (
        ("on the ground", ~airborne),
        ("take-off or landing", airborne & ~flying),
        ("loss of control", t >= lost),
        ("no IMU", ~_near(t, imu, cfg.imu_gap_s)),
        ("no valid position", ~_near(t, pos, pos_gap)),
        ("no attitude or heading", ~(_near(t, att_t, cfg.attitude_gap_s) & _near(t, hd_t, cfg.attitude_gap_s))),
    )
    for name, bad in tests:
        labels[(labels == JUDGED) & bad] = name
    facts = {"airborne_s": float(airborne.sum() * step), "airborne_command": float(level),
             "loss_of_control_at": None if math.isinf(lost) else lost}
    return t, list(labels), facts


def envelope(record: FlightRecord, t: np.ndarray) -> np.ndarray:
    """Per grid time (N, 2): how hard the vehicle is flown, from what an attack on the
    sensors does not change: the largest tilt of the log's own attitude (rad) and the largest
    spread of the motor commands about their mean (the torque demand, 0..1), each over the
    1 s up to that time. NaN where a stream is missing."""
    out = np.full((t.size, 2), np.nan)
    width = max(1, int(round(1.0 / (t[1] - t[0])))) if t.size > 1 else 1

    def running_max(x: np.ndarray) -> np.ndarray:
        if x.size < width:
            return np.maximum.accumulate(x)
        w = np.lib.stride_tricks.sliding_window_view(np.concatenate((np.full(width - 1, x[0]), x)), width)
        return w.max(axis=1)

    a, m = record.attitude, record.motors
    if a is not None and len(a) > 1:
        e = a["euler"]
        tilt = np.arccos(np.clip(np.cos(e[:, 0]) * np.cos(e[:, 1]), -1.0, 1.0))
        k = np.clip(np.searchsorted(a.t, t, side="right") - 1, 0, len(a) - 1)
        out[:, 0] = running_max(tilt[k])
    if m is not None and len(m) > 1:
        u = m["u"]
        spread = np.abs(u - u.mean(axis=1, keepdims=True)).max(axis=1)
        k = np.clip(np.searchsorted(m.t, t, side="right") - 1, 0, len(m) - 1)
        out[:, 1] = running_max(spread[k])
    return out


def envelope_limits(env: np.ndarray, mask: np.ndarray, margin: float) -> Tuple[float, float]:
    """``margin`` times the largest envelope values over ``mask`` (inf where none)."""
    lim = []
    for j in range(2):
        x = env[mask, j]
        x = x[np.isfinite(x)]
        lim.append(float(margin * x.max()) if x.size else float("inf"))
    return lim[0], lim[1]


def stretches(t: np.ndarray, labels: List[str], step: float) -> List[Stretch]:
    """Runs of equal labels as :class:`Stretch` es."""
    out: List[Stretch] = []
    if not len(labels):
        return out
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            out.append(Stretch(float(t[start]), float(t[i - 1] + step), labels[start]))
            start = i
    return out


def why_not(record: FlightRecord, label: str, t0: float, t1: float) -> str:
    """The label with the log's own reason where the reader recorded one (e.g. PX4's
    ``xy_valid`` false) for the stretch ``[t0, t1)``."""
    if label != "no valid position":
        return label
    whys = sorted({why for name, a, b, why in record.invalid if name == "position" and a < t1 and b >= t0})
    return label + (f": {'; '.join(whys)}" if whys else "")


def summary(items: List[Stretch], airborne_s: float) -> dict:
    """Judged seconds, their share of the airborne time, and seconds per reason."""
    judged = sum(s.seconds for s in items if s.label == JUDGED)
    reasons: Dict[str, float] = {}
    for s in items:
        if s.label != JUDGED:
            reasons[s.label] = reasons.get(s.label, 0.0) + s.seconds
    return {"judged_s": round(judged, 2),
            "judged_fraction": round(judged / airborne_s, 4) if airborne_s > 0 else 0.0,
            "airborne_s": round(airborne_s, 2),
            "not_judged_s": {k: round(v, 2) for k, v in reasons.items()}}


def blocker(record: FlightRecord, cfg) -> Optional[str]:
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
    from_log = LAYOUTS.get(record.layout or "", 0) or (len(json.loads(record.meta.get("rotors", "[]")))
                                                       if record.layout == "custom" else 0)
    if record.layout is None and record.motor_count != 4:
        return (f"the log has {record.motor_count} motors but does not say its frame (ArduPilot FRAME_CLASS and "
                "FRAME_TYPE, PX4 CA_ROTORn_* or MAV_TYPE), so the motor geometry is unknown")
    if record.layout is not None and from_log != record.motor_count:
        return (f"the log's frame ({record.layout}, {from_log} motors) does not match its {record.motor_count} "
                "motor outputs")
    if record.imu.rate_hz < cfg.min_imu_hz:
        return (f"the IMU is logged at {record.imu.rate_hz:.1f} Hz, under the {cfg.min_imu_hz:g} Hz the "
                "model's rate prediction needs")
    return None


def labelled(record: FlightRecord, cfg, blocker: Optional[str],
              calibration: Optional[Tuple[float, float]],
              limits: Optional[Tuple[float, float]] = None) -> Tuple[np.ndarray, np.ndarray, dict]:
    """The timeline with the blocker, the calibration part and, with ``limits`` (tilt rad,
    command spread), the moments flown harder than the calibration was (:func:`envelope`)."""
    t, labels, facts = timeline(record, cfg, STEP)
    lab = np.asarray(labels, dtype=object)
    if blocker is not None:
        lab[lab == JUDGED] = blocker
        return t, lab, facts
    if calibration is not None:
        lab[(lab == JUDGED) & (t >= calibration[0]) & (t < calibration[1])] = CALIBRATION
    if limits is not None:
        env = envelope(record, t)
        with np.errstate(invalid="ignore"):
            out = (env[:, 0] > limits[0]) | (env[:, 1] > limits[1])
        lab[(lab == JUDGED) & out] = OUTSIDE
        facts["envelope"] = [round(x, 4) if math.isfinite(x) else None for x in limits]
    return t, lab, facts


__all__ = ["STEP", "OUTSIDE", "envelope", "envelope_limits", "blocker", "labelled", "REASONS", "JUDGED", "CALIBRATION", "WARMUP", "TOO_SHORT", "Stretch", "timeline", "stretches",
           "summary", "why_not", "airborne_mask", "tilt_onset"]
