"""Calibration across the flights of one vehicle, as a user with a fleet does it.

:func:`calibrate_from_logs` fits the model's parameter groups (the online calibration, paper
III-B, on each flight, averaged weighted by the flight's judged seconds) and the detector's
nominal values and thresholds (one pooled tail fit over the per-second maxima of every
flight's judged stretches, 0.01 false alarms per hour) on the nominal airborne parts of
several logs, and :func:`write_vehicle` writes them as a vehicle file: the base preset's
``[vehicle]`` with the refined fields, its ``[sensors]``, and a ``[log_detector]`` table.
``imuguard replay LOG --vehicle FILE`` then judges every judged stretch of a new flight with
those thresholds and no per-log calibration.

Thresholds are ratios to a mean squared innovation at the logs' IMU rate: a file is used on
logs within :data:`RATE_TOLERANCE` of that rate only.

Units: SI; counts in seconds (ticks at the replayed log's rate).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace
from pathlib import Path
from typing import Optional, Sequence, Tuple

import numpy as np

from ..layout import FRAME
from ..vehicles import VehicleParams, load_preset
from .attitude_replay import attitude_recovery
from .calibration import RATE_TOLERANCE, LogDetector, detector_calibration, online_calibration
from .config import ReplayConfig
from .frames import frames_from_record
from .judged import JUDGED, STEP, blocker, envelope, envelope_limits, labelled, stretches
from .record import FlightRecord, check_record

def judged_frames(record: FlightRecord, cfg):
    """The IMU tick ``dt``, the guard frames of each stretch of ``record`` the guard can
    judge (imuguard.logs.judged, without a calibration part) or the reason it can judge none,
    and the envelope limits (margin included) of those stretches."""
    why = blocker(record, cfg)
    if why is not None:
        return None, [], why, None
    t, lab, _ = labelled(record, cfg, None, None)
    dt = float(np.median(np.diff(record.imu.t)))
    t_start = max(s.t[0] for s in (record.imu, record.attitude, record.position, record.heading, record.motors))
    frames = frames_from_record(record, t_start, record.imu.t[-1])
    tf = frames[:, FRAME.t]
    limits = envelope_limits(envelope(record, t), lab == JUDGED, cfg.envelope_margin)
    out = []
    for x in stretches(t, list(lab), STEP):
        if x.label != JUDGED:
            continue
        sel = (tf >= x.t0) & (tf < x.t1)
        if sel.sum() * dt > cfg.warmup_s + 1.0:
            out.append(frames[sel])
    return dt, out, (None if out else "no stretch long enough to judge"), limits


def calibrate_from_logs(records: Sequence[FlightRecord], cfg=None) -> Tuple[VehicleParams, LogDetector, dict]:
    """The model and the detector of one vehicle from several of its flights (module
    docstring), starting from the preset ``cfg.vehicle``. Returns the refined parameters,
    the detector and a report (per log: judged seconds, refined groups, or why it was not
    used). ``ValueError`` when no log can be used or the logs' IMU rates differ by more than
    :data:`RATE_TOLERANCE`."""
    cfg = ReplayConfig() if cfg is None else cfg
    if isinstance(records, FlightRecord) or not records:
        raise ValueError("records must be a non-empty list of FlightRecord")
    for r in records:
        check_record(r)
    base = load_preset(cfg.vehicle).model_params()  # on each log's frame: record.model(base)
    used, report, limits = [], [], []
    for r in records:
        dt, parts, why, lim = judged_frames(r, cfg)
        if why is not None:
            report.append({"log": r.path, "used": False, "why": why})
            continue
        used.append((r, dt, parts))
        limits.append(lim)
    if not used:
        raise ValueError("no log has a stretch the guard can judge: " + "; ".join(f"{x['log']}: {x['why']}" for x in report))
    layouts = {r.layout for r, _, _ in used}
    if len(layouts) > 1:
        raise ValueError(f"the logs' frames differ ({', '.join(sorted(str(x) for x in layouts))}): one vehicle per file")
    base = used[0][0].model(base)  # the logs' frame
    rates = [1.0 / dt for _, dt, _ in used]
    if max(rates) > (1 + RATE_TOLERANCE) * min(rates):
        raise ValueError(f"the logs' IMU rates differ ({min(rates):.1f} to {max(rates):.1f} Hz): calibrate each rate "
                         "on its own")
    # The model: each log's online calibration on its longest stretch, averaged by seconds.
    fields = [f.name for f in dataclasses.fields(VehicleParams) if f.name not in ("layout", "rotors", "gravity", "mass")]
    acc, weight = {k: 0.0 for k in fields}, 0.0
    windows = []
    for r, dt, parts in used:
        longest = max(parts, key=len)
        secs = sum(len(p) for p in parts) * dt
        entry = {"log": r.path, "used": True, "judged_s": round(secs, 1), "rate_hz": round(1 / dt, 2)}
        try:
            cal = online_calibration(base, longest, dt)
            p = cal.params
            entry["refined"] = list(cal.refined)
        except ValueError as e:
            p = base
            entry["refined"], entry["note"] = [], f"online calibration rejected ({e}); the base model counts"
        for k in fields:
            acc[k] += secs * getattr(p, k)
        weight += secs
        t0, t1 = float(longest[0, FRAME.t]), float(longest[-1, FRAME.t])
        att = attitude_recovery(r, replace(cfg, calibration_fraction=1.0), (t0, t1))
        if "calibration" in att:
            windows.append(int(att["calibration"]["window"]))
        report.append(entry)
    params = replace(base, **{k: acc[k] / weight for k in fields})
    window = int(np.median(windows)) if windows else 7
    if window % 2 == 0:
        window += 1
    dt = float(np.median([d for _, d, _ in used]))
    ticks = lambda s: max(1, int(round(s / dt)))  # noqa: E731
    parts, spans = [], []
    for r, d, ps in used:
        span = 1.5 * (window - 1) / max(r.position.rate_hz, 1e-6)
        parts += ps
        spans.append(span)
    fit = (window, float(np.median(spans)))
    det, ev = detector_calibration(params, dt, parts, cfg.persist, cfg.false_alarms_per_hour,
                                    ticks(cfg.warmup_s), ticks(cfg.release_s), ticks(cfg.confirm_s), fit)
    ld = LogDetector(rate_hz=round(1.0 / dt, 3), nominal=det.nominal, threshold=det.threshold, window=window,
                     persist=cfg.persist, warmup_s=cfg.warmup_s, release_s=cfg.release_s, confirm_s=cfg.confirm_s,
                     imu_confirm_s=cfg.imu_confirm_s,
                     seconds=ev["seconds"], false_alarms_per_hour=cfg.false_alarms_per_hour,
                     envelope=(max(x[0] for x in limits), max(x[1] for x in limits)),
                     logs=tuple(Path(r.path).name for r, _, _ in used))
    return params, ld, {"logs": report, "seconds": ev["seconds"], "window": window}


def write_vehicle(path, base: str, params: VehicleParams, detector: LogDetector, name: Optional[str] = None) -> str:
    """Write a vehicle file: ``[vehicle]`` (the base preset's, with ``params``' values),
    the base's ``[sensors]`` and ``detector`` as ``[log_detector]``. Returns the path."""
    preset = load_preset(base)
    path = Path(path)
    if path.suffix != ".toml":
        raise ValueError(f"--out must be a .toml file, got {str(path)!r}")
    v = dict(preset.vehicle)
    for f in dataclasses.fields(VehicleParams):
        if f.name in v and f.name not in ("layout", "rotors"):
            v[f.name] = getattr(params, f.name)
    v["name"] = name or path.stem
    v["description"] = (f"calibrated on {len(detector.logs)} real flight(s) by imuguard calibrate --from-logs, "
                        f"from the {preset.name} preset")

    def val(x):
        if isinstance(x, str):
            return '"' + x.replace('"', "'") + '"'
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, (int, float)):
            return f"{x:.6g}" if isinstance(x, float) and math.isfinite(x) else str(x)
        return "[" + ", ".join(val(y) for y in x) + "]"

    lines = [f"# Written by imuguard calibrate --from-logs from the {preset.name} preset ({preset.source}).",
             "# Units as in that preset (SI); [vehicle] fields refined by the online calibration on the logs.",
             "", "[vehicle]"] + [f"{k} = {val(x)}" for k, x in v.items()]
    for sensor, table in preset.sensors.items():
        lines += ["", f"[sensors.{sensor}]"] + [f"{k} = {val(x)}" for k, x in table.items()]
    if preset.detector:
        lines += ["", "# the simulator's detector, from the base preset (imuguard calibrate)", "[detector]"]
        lines += [f"{k} = {val(x)}" for k, x in preset.detector.items()]
    lines += ["", detector.to_toml()]
    path.write_text("\n".join(lines))
    load_preset(str(path))  # it must load back
    return str(path)


__all__ = ["LogDetector", "calibrate_from_logs", "write_vehicle", "judged_frames", "RATE_TOLERANCE"]
