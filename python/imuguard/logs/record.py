"""The normalised flight record every reader produces.

Conventions (docs/conventions.md): SI units, seconds from the record's first sample, world
NED (m), body FRD, ZYX Euler angles (rad). Each stream has its own sample times (strictly
increasing after :meth:`FlightRecord.validated`) and may be absent: a reader fills what the
log has and says what it could not in ``notes``.

Streams:

- ``imu``: ``gyro`` (N, 3) rad/s FRD and ``accel`` (N, 3) m/s^2 specific force FRD (at rest
  ``[0, 0, -9.81]``);
- ``attitude``: the log's own attitude estimate ``roll, pitch, yaw`` (N, 3) rad, the
  reference the recovered attitude is compared with, and the "fused attitude" the guard
  watches;
- ``position``: ``p`` (N, 3) m NED from the log's origin;
- ``heading``: ``yaw`` (N,) rad, the compass heading (clockwise from north);
- ``motors``: ``u`` (N, k) motor commands in [0, 1] of the vehicle's k rotors, in the
  autopilot's motor order (for a quad X, PX4 and ArduPilot: front right, back left, front
  left, back right).

A sample a log marks invalid (a PX4 ``xy_valid`` / ``z_valid`` false, an ArduPilot EKF
position with no GPS fix behind it) is no sample: the reader drops it, and ``invalid`` keeps
the stretches and why, so the replay can say what it could not judge.
"""

from __future__ import annotations

import json

from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..vehicles import load_preset

#: Stream name -> its value columns and their shapes per sample.
STREAMS: Dict[str, Tuple[Tuple[str, int], ...]] = {
    "imu": (("gyro", 3), ("accel", 3)),
    "attitude": (("euler", 3),),
    "position": (("p", 3),),
    "heading": (("yaw", 1),),
    "motors": (("u", None),),  # one column per rotor (4, 6, 8, ...)
}
#: the most rotors a record's motor stream may have
MAX_MOTORS = 12


@dataclass(frozen=True)
class Stream:
    """One sensor stream: sample times ``t`` (N,) in s and named value arrays (N, k)."""

    t: np.ndarray
    values: Dict[str, np.ndarray]
    #: where it came from in the log (topic or message and fields), for the report
    source: str = ""

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def __getitem__(self, key: str) -> np.ndarray:
        return self.values[key]

    @property
    def rate_hz(self) -> float:
        """Median sample rate (Hz); 0 for fewer than two samples."""
        if len(self) < 2:
            return 0.0
        return float(1.0 / np.median(np.diff(self.t)))

    def between(self, t0: float, t1: float) -> "Stream":
        """The samples with ``t0 <= t < t1``."""
        sel = (self.t >= t0) & (self.t < t1)
        return Stream(self.t[sel], {k: v[sel] for k, v in self.values.items()}, self.source)


@dataclass(frozen=True)
class FlightRecord:
    """A flight log in one shape: see the module docstring for streams, units and frames."""

    path: str
    format: str  # "ulog", "dataflash", "csv", "ansfl"
    imu: Optional[Stream] = None
    attitude: Optional[Stream] = None
    position: Optional[Stream] = None
    heading: Optional[Stream] = None
    motors: Optional[Stream] = None
    #: what the reader did or could not do (missing topics, substitutions), one line each
    notes: Tuple[str, ...] = ()
    #: events from the log worth reporting (mode changes, errors): (t, text)
    events: Tuple[Tuple[float, str], ...] = ()
    #: the time (s from the start of the log) the streams' zero corresponds to
    t0_log: float = 0.0
    #: stretches where the log marks a stream invalid, dropped by the reader:
    #: (stream, from s, to s, why), e.g. ("position", 0.0, 92.5, "xy_valid false")
    invalid: Tuple[Tuple[str, float, float, str], ...] = ()
    meta: Dict[str, str] = field(default_factory=dict)

    @property
    def motor_count(self) -> int:
        """Rotors in the motor stream (0 without one)."""
        return 0 if self.motors is None else int(self.motors["u"].shape[1])

    @property
    def layout(self) -> Optional[str]:
        """The frame's motor layout as the log states it (``meta["layout"]``: a name of
        imuguard.vehicles.LAYOUTS), None when it does not."""
        return self.meta.get("layout")

    def model(self, base):
        """The vehicle model ``base`` (a VehicleParams) on this log's frame: its layout (and
        custom rotor table) replaced by the log's, the per-motor thrust and torque
        coefficients scaled so that all motors together give the base's (the hover command
        is kept; the calibration on the log refines the groups). ``base`` itself when the log
        does not state its layout or states the base's."""
        layout = self.layout
        if layout is None or (layout == base.layout and layout != "custom"):
            return base
        rotors = tuple(tuple(r) for r in json.loads(self.meta.get("rotors", "[]"))) if layout == "custom" else ()
        new = base.replace(layout=layout, rotors=rotors)
        scale = sum(r[3] for r in rotors) if rotors else float(new.rotor_count)
        k = base.rotor_count / scale
        return new.replace(thrust_coeff=base.thrust_coeff * k, drag_torque_coeff=base.drag_torque_coeff * k)

    def streams(self) -> Dict[str, Stream]:
        return {k: getattr(self, k) for k in STREAMS if getattr(self, k) is not None}

    @property
    def duration(self) -> float:
        """From the first to the last sample of any stream (s)."""
        ts = [s.t for s in self.streams().values() if len(s)]
        if not ts:
            return 0.0
        return float(max(t[-1] for t in ts) - min(t[0] for t in ts))

    @property
    def samples(self) -> int:
        """Samples over all streams."""
        return sum(len(s) for s in self.streams().values())

    def between(self, t0: float, t1: float) -> "FlightRecord":
        """The record cut to ``t0 <= t < t1`` (s)."""
        return replace(self, **{k: s.between(t0, t1) for k, s in self.streams().items()})

    def validated(self) -> "FlightRecord":
        """The record with every stream checked: value shapes as in :data:`STREAMS`, samples
        with a non-finite time or value dropped, times sorted and strictly increasing
        (repeated times keep their first sample). Raises ``ValueError`` naming the stream
        when a value array has the wrong shape. Notes say how many samples were dropped."""
        notes: List[str] = list(self.notes)
        out = {}
        for name, s in self.streams().items():
            t = np.asarray(s.t, dtype=np.float64).reshape(-1)
            vals = {}
            for key, k in STREAMS[name]:
                if key not in s.values:
                    raise ValueError(f"{self.path}: stream {name} has no {key!r} values")
                v = np.asarray(s.values[key], dtype=np.float64)
                if k is None:  # any width, at least one column
                    v = v.reshape(-1, 1) if v.ndim == 1 else v
                    width = v.shape[1] if v.ndim == 2 else -1
                    if not 1 <= width <= MAX_MOTORS:
                        raise ValueError(f"{self.path}: stream {name} {key} has shape {v.shape}, "
                                         f"expected ({t.size}, 1..{MAX_MOTORS})")
                    k = width
                v = v.reshape(-1, k) if v.size == t.size * k else v
                if v.shape != (t.size, k):
                    raise ValueError(f"{self.path}: stream {name} {key} has shape {v.shape}, "
                                     f"expected ({t.size}, {k})")
                vals[key] = v
            ok = np.isfinite(t)
            for v in vals.values():
                ok &= np.isfinite(v).all(axis=1)
            order = np.argsort(t[ok], kind="stable")
            tt = t[ok][order]
            keep = np.concatenate(([True], np.diff(tt) > 0)) if tt.size else np.zeros(0, bool)
            dropped = t.size - int(keep.sum())
            if dropped:
                notes.append(f"{name}: dropped {dropped} of {t.size} samples (non-finite or repeated times)")
            out[name] = Stream(tt[keep], {k: v[ok][order][keep] for k, v in vals.items()}, s.source)
        for name in STREAMS:
            if name not in out:
                out[name] = None
        return replace(self, notes=tuple(notes), **out)

    def summary(self) -> dict:
        """Streams, their sample counts and median rates, the duration, and the notes."""
        return {
            "path": self.path,
            "format": self.format,
            "duration": self.duration,
            "samples": self.samples,
            "streams": {k: {"samples": len(s), "rate_hz": round(s.rate_hz, 2), "source": s.source}
                        for k, s in self.streams().items()},
            "notes": list(self.notes),
            "invalid": [{"stream": a, "from": b, "to": c, "why": d} for a, b, c, d in self.invalid],
        }


def from_simulation(result, i: int = 0) -> FlightRecord:
    """The flight record of vehicle ``i`` of an :func:`imuguard.sim.simulate` result run with
    ``record_every=1``: the sensor readings as the flight software saw them (attacked, if
    attacked), each stream at its own sample times, the onboard fused attitude as the
    log's own attitude, and the motor commands. For tests and for comparing a simulated
    flight with a real log through the same replay."""
    log, t = result.log, result.t
    if result.config.record_every != 1:
        raise ValueError("from_simulation needs a simulation recorded every tick (record_every=1)")
    hf, pf = log["heading_fresh"][:, i], log["position_fresh"][:, i]
    # A position fix reaches the flight software `delay_s` after it was measured: its time is
    # the measurement's, as a flight log's estimate time would be.
    vehicle = result.config.vehicle
    if isinstance(vehicle, str):
        vehicle = load_preset(vehicle)
    delay = float(vehicle.sensors["position"]["delay_s"])
    fused = log["fused"][:, i]
    att_rate = 400.0
    fresh_att = np.concatenate(([True], np.floor(t[1:] * att_rate + 1e-9) != np.floor(t[:-1] * att_rate + 1e-9)))
    return FlightRecord(
        path=f"simulation:{result.config.scenario}:{i}", format="simulation",
        imu=stream(t, "simulated IMU", gyro=log["gyro"][:, i], accel=log["accel"][:, i]),
        attitude=stream(t[fresh_att], "onboard fusion", euler=fused[fresh_att]),
        position=stream(t[pf] - delay, "simulated motion capture (measurement times)", p=log["position"][pf, i]),
        heading=stream(t[hf], "simulated compass", yaw=log["heading"][hf, i]),
        motors=stream(t, "motor commands", u=log["u"][:, i, : vehicle.rotor_count]),
        notes=("a simulated flight",),
    ).validated()


def stream(t, source: str = "", **values) -> Stream:
    """A :class:`Stream` from arrays (converted to float64)."""
    return Stream(np.asarray(t, dtype=np.float64).reshape(-1),
                  {k: np.asarray(v, dtype=np.float64) for k, v in values.items()}, source)


def check_record(record) -> None:
    """``TypeError`` unless ``record`` is a :class:`FlightRecord`."""
    if not isinstance(record, FlightRecord):
        raise TypeError(f"record must be a FlightRecord (imuguard.logs.read_log), got {type(record).__name__}")


def invalid_runs(t: np.ndarray, valid: np.ndarray, name: str, why: str) -> List[Tuple[str, float, float, str]]:
    """The runs of samples with ``valid`` false as ``(name, from, to, why)`` (times of the
    run's first sample and of the next valid sample, or the last sample)."""
    t = np.asarray(t, dtype=np.float64)
    bad = ~np.asarray(valid, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], bad.astype(np.int8), [0]))))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        out.append((name, float(t[a]), float(t[b] if b < t.size else t[b - 1]), why))
    return out


__all__ = ["FlightRecord", "Stream", "STREAMS", "MAX_MOTORS", "stream", "from_simulation", "invalid_runs"]
