"""The attitude recovery over a real flight log, against the log's own attitude (step 1 of
:mod:`imuguard.logs.replay`): roll and pitch from the thrust direction ``a - g + k v_h`` of
the position fit and the heading, the fit window and the drag coefficient ``k`` calibrated
on the nominal stretch's calibration part. Units: SI, s from the record's start, rad
(degrees in the report)."""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from ..attitude import RecoveryConfig, accel_from_positions, attitude_from_thrust, euler_to_thrust
from ..constants import GRAVITY
from .record import FlightRecord



def _angdiff(a, b):
    return (np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi


def _rms_deg(e: np.ndarray) -> Optional[float]:
    return float(np.degrees(np.sqrt(np.mean(e**2)))) if e.size else None


def attitude_recovery(record: FlightRecord, cfg, stretch: Tuple[float, float]) -> dict:
    """Roll and pitch from position + heading against the log's own attitude (module
    docstring), with the settings of ``cfg`` (:class:`imuguard.logs.replay.ReplayConfig`); calibrated on the first part of ``stretch``. Returns the report's
    ``attitude_recovery`` block plus the time series under ``"series"``."""

    P, H, A = record.position, record.heading, record.attitude
    if P is None or H is None or len(P) < 3 or len(H) < 2:
        missing = [n for n, s in (("position", P), ("heading", H)) if s is None or len(s) < 3]
        whys = sorted({w for k, _, _, w in record.invalid if k == "position"})
        why = f" (the log marks its position invalid: {'; '.join(whys)})" if "position" in missing and whys else ""
        return {"skipped": f"not applicable: needs position and heading samples; the log has no valid "
                           f"{' or '.join(missing)}{why}"}
    if float(np.ptp(P["p"][:, 0])) < 1e-6 and float(np.ptp(P["p"][:, 1])) < 1e-6:
        return {"skipped": "the log's horizontal position never changes (not aided in this log): "
                           "there is no acceleration to rebuild the attitude from"}
    t0, t1 = stretch
    split = t0 + cfg.calibration_fraction * (t1 - t0)  # (the guard may need a longer part: ReplayConfig.calibration_end)
    yaw_unwrapped = np.unwrap(H["yaw"][:, 0])
    has_ref = A is not None and len(A) >= 2
    wind_ok = (split - t0) >= cfg.wind_min_s

    def fit(w):
        f = accel_from_positions(P.t, P["p"], RecoveryConfig(window=w, max_span_s=cfg.max_span_s))
        tr = np.where(f["valid"], f["t_ref"], P.t)
        yaw = np.interp(tr, H.t, yaw_unwrapped)
        return f, tr, yaw

    def recover(f, yaw, k, c):
        vh = f["vel"].copy()
        vh[:, 2] = 0.0
        thrust = f["accel"] - np.array([0.0, 0.0, GRAVITY]) + k * vh - np.array([c[0], c[1], 0.0])
        r, p, ok = attitude_from_thrust(np.where(np.isfinite(thrust), thrust, 0.0), yaw)
        return np.stack([r, p], 1), ok & f["valid"]

    def reference(tr, yaw):
        return np.stack([np.interp(tr, A.t, A["euler"][:, j]) for j in (0, 1)], 1)

    def solve(f, tr, yaw, ref, sel):
        """Least squares for the drag k and the wind term c (horizontal specific force) from
        the log's thrust direction: a_h + k v_h - c = T b_h, T from the vertical balance."""
        b = euler_to_thrust(ref[:, 0], ref[:, 1], yaw)
        a, v = f["accel"], f["vel"]
        thrust = (GRAVITY - a[:, 2]) / np.maximum(-b[:, 2], 0.3)
        y = (thrust[:, None] * b[:, :2] - a[:, :2])[sel].reshape(-1)
        cols = [np.stack([v[sel, 0], v[sel, 1]], 1).reshape(-1)]
        if wind_ok:
            m = int(sel.sum())
            cols += [np.tile([-1.0, 0.0], m), np.tile([0.0, -1.0], m)]
        X = np.stack(cols, 1)
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        lo, hi = cfg.drag_range
        k = float(np.clip(coef[0], lo, hi))
        c = (float(coef[1]), float(coef[2])) if wind_ok else (0.0, 0.0)
        return k, c

    if not has_ref:
        w, k, c = 7, 0.0, (0.0, 0.0)
        note = "no reference attitude in the log: window 7, no drag or wind term, errors not computed"
    else:
        best = None
        for w in cfg.windows:
            f, tr, yaw = fit(w)
            ref = reference(tr, yaw)
            cal = f["valid"] & (tr >= t0) & (tr < split)
            if cal.sum() < 10:
                continue
            k, c = solve(f, tr, yaw, ref, cal)
            x, ok = recover(f, yaw, k, c)
            s = ok & cal
            if s.sum() < 10:
                continue
            m = float(np.mean(_angdiff(x[s], ref[s]) ** 2))
            if best is None or m < best[0]:
                best = (m, w, k, c)
        if best is None:
            return {"skipped": "too few valid samples in the calibration part of the nominal stretch"}
        _, w, k, c = best
        note = (f"window, drag{' and wind' if wind_ok else ''} fitted on {t0:.1f}-{split:.1f} s to the log's "
                f"attitude{'' if wind_ok else f' (no wind term: the calibration part is under {cfg.wind_min_s:g} s)'}; "
                f"errors over {t0:.1f}-{t1:.1f} s, held out {split:.1f}-{t1:.1f} s")
    f, tr, yaw = fit(w)
    x, ok = recover(f, yaw, k, c)
    span = (tr >= t0) & (tr <= t1)
    inside = ok & span
    out = {
        "valid_fraction": float(ok[span].mean()) if span.any() else 0.0,
        "calibration": {"from": t0, "to": split, "window": int(w), "drag_per_s": round(k, 4),
                        "wind_specific_force": [round(c[0], 4), round(c[1], 4)] if wind_ok else None},
        "stretch": [t0, t1],
        "note": note,
        "roll_rms_deg": None,
        "pitch_rms_deg": None,
        "held_out": None,
    }
    series = {"t": tr[ok], "roll": x[ok, 0], "pitch": x[ok, 1]}
    if has_ref:
        ref = reference(tr, yaw)
        e = _angdiff(x, ref)
        out["roll_rms_deg"] = _rms_deg(e[inside, 0])
        out["pitch_rms_deg"] = _rms_deg(e[inside, 1])
        held = ok & (tr >= split) & (tr <= t1)
        if held.sum() >= 10:
            out["held_out"] = {"from": split, "to": t1, "roll_rms_deg": _rms_deg(e[held, 0]),
                               "pitch_rms_deg": _rms_deg(e[held, 1]), "samples": int(held.sum())}
        series.update(ref_roll=ref[ok, 0], ref_pitch=ref[ok, 1])
    out["series"] = series
    return out


# ---------------------------------------------------------------------------------------
# the guard over the log



__all__ = ["attitude_recovery"]
