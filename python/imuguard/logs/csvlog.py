"""CSV flight logs: imuguard's own documented layout, and two DJI layouts found in public data.

**The imuguard layout** (what to convert any other source to): one header row, then one row
per time. Columns (names exact, any order, extra columns ignored):

| column | unit | required |
|---|---|---|
| ``t`` | s, increasing | yes |
| ``px``, ``py``, ``pz`` | m, NED | yes |
| ``yaw`` | rad, compass heading (clockwise from north) | yes |
| ``roll``, ``pitch`` | rad, the log's own attitude (the reference) | no |
| ``gx``, ``gy``, ``gz`` | rad/s, FRD | no |
| ``ax``, ``ay``, ``az`` | m/s^2, specific force FRD (``[0, 0, -9.81]`` at rest) | no |
| ``m1`` .. ``m4`` | motor commands 0..1 (front right, back left, front left, back right) | no |

Missing optional columns are simply absent; an empty cell means that sensor has no sample at
that row's time, so streams of different rates can share one file.

**DJI layouts** (recognised by their headers): the ``GT.csv`` files of the ANSFL Phantom 4
dataset (``time`` s, ``North``/``East``/``Down`` m, ``compass_heading``/``pitch``/``roll`` in
degrees) and Airdata flight exports (``time(millisecond)``, latitude/longitude in degrees,
``height_above_takeoff`` m, heading/pitch/roll in degrees), whose positions are put in a local
NED frame at the first fix (flat earth).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Dict, List

import numpy as np

from .record import FlightRecord, stream

REQUIRED = ("t", "px", "py", "pz", "yaw")
OPTIONAL = (("roll", "pitch"), ("gx", "gy", "gz", "ax", "ay", "az"), ("m1", "m2", "m3", "m4"))
#: WGS-84 equatorial radius (m), for the local flat-earth frame
EARTH_RADIUS = 6378137.0


def _table(path: Path) -> Dict[str, np.ndarray]:
    """Columns of a CSV file as float arrays (empty or unparsable cells: NaN), header names
    stripped. Raises ValueError for an empty file or one without data rows."""
    try:
        with path.open(newline="", encoding="utf-8-sig", errors="replace") as f:
            rows = list(csv.reader(f))
    except IsADirectoryError:
        raise ValueError(f"{path}: is a directory, not a CSV file") from None
    if not rows:
        raise ValueError(f"{path}: empty file")
    header = [h.strip() for h in rows[0]]
    data = [r for r in rows[1:] if any(c.strip() for c in r)]
    if not data:
        raise ValueError(f"{path}: a header and no data rows")
    cols: Dict[str, List[float]] = {h: [] for h in header}
    for r in data:
        for j, h in enumerate(header):
            c = r[j].strip() if j < len(r) else ""
            try:
                cols[h].append(float(c) if c else math.nan)
            except ValueError:
                cols[h].append(math.nan)
    return {h: np.asarray(v, dtype=np.float64) for h, v in cols.items()}


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def read_csv(path) -> FlightRecord:
    """Read a CSV flight log in the imuguard layout or a recognised DJI layout (module
    docstring). Raises ``FileNotFoundError`` for a missing file and ``ValueError`` naming the
    file and the problem (empty, wrong or missing columns)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    cols = _table(path)
    if "compass_heading(degrees)" in cols and "North" in cols:
        return _ansfl(path, cols)
    if "time(millisecond)" in cols and "latitude" in cols and "compass_heading(degrees)" in cols:
        return _airdata(path, cols)
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise ValueError(f"{path}: missing required columns {', '.join(missing)} "
                         f"(the imuguard CSV layout needs {', '.join(REQUIRED)}; see docs/logs.md)")
    notes = []
    for group in OPTIONAL:
        have = [c for c in group if c in cols]
        if have and len(have) != len(group):
            raise ValueError(f"{path}: columns {', '.join(group)} go together; "
                             f"missing {', '.join(c for c in group if c not in cols)}")
    t = cols["t"]
    t0 = float(np.nanmin(t)) if np.isfinite(t).any() else 0.0
    t = t - t0
    rec = {"position": stream(t, "columns px, py, pz", p=np.stack([cols["px"], cols["py"], cols["pz"]], 1)),
           "heading": stream(t, "column yaw", yaw=cols["yaw"])}
    if "roll" in cols:
        # The attitude's yaw is the heading (the yaw column), held to the attitude's rows.
        hy = np.isfinite(t) & np.isfinite(cols["yaw"])
        yaw = (np.interp(t, t[hy], np.unwrap(cols["yaw"][hy])) if hy.any() else np.full(t.size, np.nan))
        rec["attitude"] = stream(t, "columns roll, pitch (yaw from the heading)",
                                 euler=np.stack([cols["roll"], cols["pitch"], _wrap(yaw)], 1))
    else:
        notes.append("no roll, pitch columns: no reference attitude to compare the recovery with")
    if "gx" in cols:
        rec["imu"] = stream(t, "columns gx..gz, ax..az", gyro=np.stack([cols["gx"], cols["gy"], cols["gz"]], 1),
                            accel=np.stack([cols["ax"], cols["ay"], cols["az"]], 1))
    if "m1" in cols:
        u = np.stack([cols[f"m{k}"] for k in range(1, 5)], 1)
        if np.nanmax(np.abs(u)) > 1.0 + 1e-9 or np.nanmin(u) < -1e-9:
            raise ValueError(f"{path}: motor commands m1..m4 must be within 0..1")
        rec["motors"] = stream(t, "columns m1..m4", u=u)
    return FlightRecord(str(path), "csv", notes=tuple(notes), t0_log=t0, **rec).validated()


def _need(path: Path, cols, names, layout: str) -> None:
    missing = [c for c in names if c not in cols]
    if missing:
        raise ValueError(f"{path}: looks like {layout} but has no {', '.join(missing)} column")


def _ansfl(path: Path, cols) -> FlightRecord:
    # GT.csv has `time` in s; GTExtended.csv `time(millisecond)`.
    if "time" in cols:
        t = cols["time"]
    elif "time(millisecond)" in cols:
        t = cols["time(millisecond)"] / 1000.0
    else:
        raise ValueError(f"{path}: looks like an ANSFL Phantom 4 file but has no time column")
    _need(path, cols, ("North", "East", "Down", "roll(degrees)", "pitch(degrees)"), "an ANSFL Phantom 4 file")
    p = np.stack([cols["North"], cols["East"], cols["Down"]], 1)
    notes = ("ANSFL Phantom 4 GT file: position North/East/Down (from the flight log's GNSS), the DJI flight "
             "controller's roll, pitch and compass heading, 10 Hz",
             "no IMU or motor channels in this file (the Xsens IMUs beside it have an undocumented mounting)")
    return _dji(path, "ansfl", cols, t, p, "North, East, Down", notes)


def _dji(path: Path, fmt: str, cols, t, p, position_source: str, notes, meta=None) -> FlightRecord:
    """A DJI flight controller's record: positions ``p`` (N, 3, NED m) at ``t`` (s), and its
    roll, pitch and compass heading in degrees from ``cols``."""
    t = t - np.nanmin(t)
    yaw = _wrap(np.radians(cols["compass_heading(degrees)"]))
    att = np.stack([np.radians(cols["roll(degrees)"]), np.radians(cols["pitch(degrees)"]), yaw], 1)
    notes = tuple(notes) + ("heading: the flight controller's compass heading (its fused yaw)",)
    return FlightRecord(str(path), fmt, position=stream(t, position_source, p=p),
                        heading=stream(t, "compass_heading(degrees)", yaw=yaw),
                        attitude=stream(t, "roll(degrees), pitch(degrees), compass_heading(degrees)", euler=att),
                        notes=notes, meta=dict(meta or {})).validated()


def _airdata(path: Path, cols) -> FlightRecord:
    _need(path, cols, ("longitude", "height_above_takeoff(meters)", "roll(degrees)", "pitch(degrees)"),
          "an Airdata export")
    t = cols["time(millisecond)"] / 1000.0
    lat, lon = np.radians(cols["latitude"]), np.radians(cols["longitude"])
    ok = np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) > 1e-9)
    if not ok.any():
        raise ValueError(f"{path}: no valid latitude/longitude in this Airdata export")
    lat0, lon0 = lat[ok][0], lon[ok][0]
    north = (lat - lat0) * EARTH_RADIUS
    east = (lon - lon0) * EARTH_RADIUS * math.cos(lat0)
    down = -(cols["height_above_takeoff(meters)"])
    p = np.stack([north, east, down], 1)
    p[~ok] = np.nan
    notes = ("Airdata export: latitude/longitude to local north/east (flat earth at the first fix), down from "
             "height_above_takeoff (0.1 m steps), the flight controller's roll, pitch and compass heading, 10 Hz",
             "no IMU or motor channels in this file")
    return _dji(path, "airdata", cols, t, p, "latitude, longitude, height_above_takeoff", notes,
                {"height_reference": "takeoff"})


def write_csv(record: FlightRecord, path) -> str:
    """Write ``record`` in the imuguard CSV layout (one row per distinct sample time; empty
    cells where a stream has no sample). Returns the path."""
    streams = record.streams()
    if "position" not in streams or "heading" not in streams:
        raise ValueError("write_csv needs the position and heading streams")
    ts = np.unique(np.concatenate([s.t for s in streams.values()]))
    cols: Dict[str, np.ndarray] = {"t": ts}

    def put(name, s, key, j=None):
        col = np.full(ts.size, np.nan)
        v = s[key] if j is None else s[key][:, j]
        col[np.searchsorted(ts, s.t)] = v.reshape(-1)
        cols[name] = col

    for j, c in enumerate(("px", "py", "pz")):
        put(c, streams["position"], "p", j)
    put("yaw", streams["heading"], "yaw", 0)
    if "attitude" in streams:
        put("roll", streams["attitude"], "euler", 0)
        put("pitch", streams["attitude"], "euler", 1)
    if "imu" in streams:
        for j, c in enumerate(("gx", "gy", "gz")):
            put(c, streams["imu"], "gyro", j)
        for j, c in enumerate(("ax", "ay", "az")):
            put(c, streams["imu"], "accel", j)
    if "motors" in streams:
        for j in range(4):
            put(f"m{j + 1}", streams["motors"], "u", j)
    names = list(cols)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for i in range(ts.size):
            w.writerow(["" if not np.isfinite(cols[n][i]) else repr(float(cols[n][i])) for n in names])
    return str(path)


__all__ = ["read_csv", "write_csv", "REQUIRED"]
