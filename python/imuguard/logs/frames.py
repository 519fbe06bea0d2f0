"""A flight record turned into what the guard reads, and attacks applied to it.

- :func:`frames_from_record`: guard frames (:data:`imuguard.layout.FRAME`) on the IMU's
  sample times, each stream held between its samples and flagged fresh on the next tick;
- :func:`inject`: attacks (:mod:`imuguard.attacks`) on the recorded gyro, accelerometer,
  position and heading samples, by the simulator's own code.

Units: SI, s from the record's start, NED/FRD, rad.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Dict, Sequence

import numpy as np

from ..attacks import AttackSet, parse
from ..layout import FRAME, FRESH, first
from .record import FlightRecord, Stream, check_record


def inject(record: FlightRecord, attacks: Sequence[str], seed: int = 0) -> FlightRecord:
    """The record with ``attacks`` (spec strings, :mod:`imuguard.attacks`; times in s from
    the record's start) applied to its gyro, accelerometer, position and heading samples, in
    time order, by the same code as the simulator's. Raises ``ValueError`` for a bad spec or
    an attack on a channel the record does not have."""
    check_record(record)
    if isinstance(attacks, (str, bytes)):
        raise TypeError("attacks must be a list of attack specs, not one string")
    specs = [parse(a) if isinstance(a, str) else a for a in attacks]
    for s in specs:
        if not hasattr(s, "channels"):
            raise TypeError(f"attacks must be spec strings or AttackSpec, got {type(s).__name__}")
    if not specs:
        return record
    aset = AttackSet.single(specs, seed)
    need = {ch for s in specs for ch in s.channels}
    have = {"gyro": record.imu, "accel": record.imu, "position": record.position, "heading": record.heading,
            "motors": record.motors}
    for s in specs:
        # An attack needs its first channel (gyro-resonance with accel=0 needs no accelerometer).
        if have[s.channels[0]] is None:
            raise ValueError(f"attack {s}: the log has no {s.channels[0]} stream")
    changes: Dict[str, Stream] = {}
    if record.imu is not None and need & {"gyro", "accel"}:
        g = record.imu["gyro"].copy()
        a = record.imu["accel"].copy()
        for i, t in enumerate(record.imu.t):
            g[i] = aset.apply("gyro", t, g[i : i + 1])[0]
            a[i] = aset.apply("accel", t, a[i : i + 1])[0]
        changes["imu"] = Stream(record.imu.t, {"gyro": g, "accel": a}, record.imu.source + " (attacked)")
    if record.position is not None and "position" in need:
        p = record.position["p"].copy()
        for i, t in enumerate(record.position.t):
            p[i] = aset.apply("position", t, p[i : i + 1])[0]
        changes["position"] = Stream(record.position.t, {"p": p}, record.position.source + " (attacked)")
    if record.heading is not None and "heading" in need:
        y = record.heading["yaw"][:, 0].copy()
        for i, t in enumerate(record.heading.t):
            y[i] = aset.apply("heading", t, y[i : i + 1])[0]
        y = (y + np.pi) % (2 * np.pi) - np.pi
        changes["heading"] = Stream(record.heading.t, {"yaw": y[:, None]}, record.heading.source + " (attacked)")
    if record.motors is not None and "motors" in need:
        changes["motors"] = _weak_motor_commands(record.motors, specs)
    return replace(record, notes=record.notes + (f"attacks injected: {', '.join(str(s) for s in specs)}",),
                   **changes)


def _weak_motor_commands(motors: Stream, specs) -> Stream:
    """The recorded commands as a guard would see them with the motor faults of ``specs``: a
    motor delivering a fraction E of its thrust needs the command u / sqrt(E) for the thrust
    the log recorded (clipped at 1). Open loop: the vehicle's reaction is not in the log, so
    a lost motor (E = 0) cannot be injected."""
    u = motors["u"].copy()
    for s in specs:
        if s.motor is None:
            continue
        if s.motor > u.shape[1]:
            raise ValueError(f"attack {s}: the log has {u.shape[1]} motors (motor counts from 1)")
        if s.efficiency <= 0.0:
            raise ValueError(f"attack {s}: a lost motor cannot be injected into a log (the recorded "
                             "motion would need the vehicle's reaction); use motor-efficiency with value > 0")
        on = (motors.t >= s.start) & (motors.t < s.end)
        u[on, s.motor - 1] = np.minimum(u[on, s.motor - 1] / np.sqrt(s.efficiency), 1.0)
    return Stream(motors.t, {"u": u}, motors.source + " (motor fault injected)")


# ---------------------------------------------------------------------------------------
# the nominal stretch


def frames_from_record(record: FlightRecord, t_start: float, t_end: float) -> np.ndarray:
    """Guard frames (T, the columns of :data:`imuguard.layout.FRAME`) on the IMU's sample times in [t_start,
    t_end]: each stream's latest sample held, fresh on the first tick at or after a new one;
    the motor command of the previous tick. Needs imu, attitude, position, heading, motors."""
    imu = record.imu.between(t_start, t_end + 1e-9)
    t = imu.t
    n = t.size
    fr = np.zeros((n, FRAME.width))
    fr[:, FRAME.t] = t
    fr[:, FRAME.gyro] = imu["gyro"]
    fr[:, FRAME.accel] = imu["accel"]
    bits = np.full(n, FRESH.gyro | FRESH.accel, dtype=np.int64)

    def held(s: Stream, key: str):
        idx = np.searchsorted(s.t, t, side="right") - 1
        ok = idx >= 0
        idx = np.maximum(idx, 0)
        vals = s[key][idx]
        new = ok & np.concatenate(([True], idx[1:] != idx[:-1]))
        new[~ok] = False
        return vals, s.t[idx], new, ok

    att, _, new, ok = held(record.attitude, "euler")
    fr[:, FRAME.attitude] = att
    bits[new] |= FRESH.attitude
    hd, _, new, _ = held(record.heading, "yaw")
    fr[:, FRAME.heading] = hd[:, 0]
    bits[new] |= FRESH.heading
    pos, pt, new, _ = held(record.position, "p")
    fr[:, FRAME.position] = pos
    fr[:, FRAME.position_time] = pt
    bits[new] |= FRESH.position
    u, _, _, _ = held(record.motors, "u")
    cols = first(FRAME.u_prev, min(u.shape[1], FRAME.u_prev.stop - FRAME.u_prev.start))
    fr[1:, cols] = u[:-1, : cols.stop - cols.start]
    fr[0, cols] = u[0, : cols.stop - cols.start]
    fr[:, FRAME.fresh] = bits
    return fr



__all__ = ["frames_from_record", "inject"]
