"""Applying attacks to the sensor streams of a batch of vehicles.

Contract: the simulator calls :meth:`AttackSet.apply` once per sample of a channel, with the
sample time ``t`` (s, common to the batch) and the genuine readings of all vehicles, shape
(N, 3) for ``gyro`` (rad/s, FRD), ``accel`` (m/s^2 specific force, FRD) and ``position``
(m, NED), shape (N,) for ``heading`` (rad). It returns the readings the flight software sees.
Only the rows of vehicles with an active attack on that channel are touched; the work per
call is a few numpy operations per distinct attack in the batch, not per vehicle. The
``motors`` channel is the truth's motor efficiencies, (N, 8) in [0, 1] (a physical fault,
which the simulator applies to its vehicles, not to a reading).
"""

from __future__ import annotations

from collections import deque
from typing import Deque, Dict, List, Sequence, Tuple, Union

import numpy as np

from .spec import CHANNELS, AttackSpec, parse

SpecLike = Union[str, AttackSpec]
#: The kinds whose offset grows with time: ``rate`` times :func:`ramp_time`.
RAMPS = ("gyro-ramp", "position-drift", "heading-drift", "accel-ramp")


def ramp_time(tau: float, rise: float) -> float:
    """The offset of a ramp of unit rate ``tau`` s after its onset (s): ``tau``, or with
    ``rise`` > 0 the rate growing linearly from zero over the first ``rise`` s,
    ``tau^2 / (2 rise)`` then ``tau - rise / 2`` (continuous, with a continuous slope)."""
    if rise <= 0.0 or tau >= rise:
        return tau - 0.5 * max(rise, 0.0)
    return 0.5 * tau * tau / rise


class _Group:
    """One distinct attack acting on one channel, for a set of vehicles (rows)."""

    def __init__(self, spec: AttackSpec, channel: str, rows: List[int]) -> None:
        self.spec = spec
        self.channel = channel
        self.rows = np.array(rows, dtype=np.intp)
        self.held = None  # gyro-stuck: readings at onset
        self.history: Deque[Tuple[float, np.ndarray]] = deque()  # gyro-replay
        self.wander = None  # gps-glitch: the Gauss-Markov state per row and axis, m
        self.last_t = None  # gps-glitch: time of the previous sample, s

    def amplitude(self) -> float:
        p = self.spec.params
        if self.spec.kind in ("gyro-resonance", "imu-rocking"):
            return p["amplitude"] if self.channel == "gyro" else p["accel"]
        return 0.0

    def compiled(self) -> tuple:
        """This attack as the simulator's block loop takes it (``quadsim::attacks``):
        ``(channel, kind, start, end, axes bits, params)``, the parameters resolved for the
        channel."""
        s, p = self.spec, self.spec.params
        kind = s.kind
        if kind.endswith("-bias") or kind == "position-jump":
            code, par = 0, (p["value"],)
        elif kind in RAMPS:
            code, par = 1, (p["rate"], p["rise"])
        elif kind == "gyro-resonance":
            code, par = 2, (self.amplitude(), p["freq"], p["phase"])
        elif kind == "imu-rocking":
            code, par = 3, (self.amplitude(), p["low"], p["high"])
        elif kind == "gyro-stuck":
            code, par = 4, ()
        elif kind == "gyro-zero":
            code, par = 5, ()
        elif kind == "gyro-noise":
            code, par = 6, (p["sigma"],)
        elif kind == "gyro-replay":
            code, par = 7, (p["delay"],)
        elif kind == "gps-glitch":
            code, par = 8, (p["value"], p["wander"], p["tau"], p["noise"])
        elif kind in ("motor-efficiency", "motor-loss"):
            code, par = 9, (float(s.motor - 1), s.efficiency)
        else:  # pragma: no cover - spec.parse admits only known kinds
            raise ValueError(f"unknown attack kind {kind!r}")  # pragma: no mutate
        axes = sum(1 << a for a in s.axes)
        params = [float(v) for v in par] + [0.0] * (4 - len(par))
        return (CHANNELS.index(self.channel), code, float(s.start), float(s.end), axes, params)

    def apply(self, t: float, x: np.ndarray, rng: np.random.Generator) -> None:
        s = self.spec
        kind = s.kind
        if kind == "gyro-replay":
            # Keep the genuine stream of these rows for `delay` seconds (and one sample more).
            self.history.append((t, x[self.rows].copy()))
            while len(self.history) > 1 and self.history[1][0] <= t - s.params["delay"]:
                self.history.popleft()
        if not s.active(t):
            return
        tau = t - s.start
        cols = list(s.axes) if x.ndim == 2 else None
        idx = np.ix_(self.rows, cols) if cols is not None else self.rows
        p = s.params
        if kind.endswith("-bias") or kind == "position-jump":
            x[idx] += p["value"]
        elif kind == "gps-glitch":
            shape = x[idx].shape
            if self.wander is None:
                self.wander = p["wander"] * rng.standard_normal(shape)  # stationary from the onset
            else:
                dt = max(t - self.last_t, 0.0)
                a = np.exp(-dt / p["tau"])
                self.wander = a * self.wander + p["wander"] * np.sqrt(1.0 - a * a) * rng.standard_normal(shape)
            self.last_t = t
            x[idx] += p["value"] + self.wander + p["noise"] * rng.standard_normal(shape)
        elif kind in RAMPS:
            x[idx] += p["rate"] * ramp_time(tau, p.get("rise", 0.0))
        elif kind == "gyro-resonance":
            a = self.amplitude()
            if a:
                x[idx] += a * np.sin(2 * np.pi * p["freq"] * tau + p["phase"])
        elif kind == "imu-rocking":
            a = self.amplitude()
            if a:
                w = 0.5 * (np.sin(2 * np.pi * p["low"] * tau) + np.sin(2 * np.pi * p["high"] * tau))
                x[idx] += a * w
        elif kind == "gyro-stuck":
            if self.held is None:
                self.held = x[idx].copy()
            x[idx] = self.held
        elif kind == "gyro-zero":
            x[idx] = 0.0
        elif kind == "gyro-noise":
            x[idx] += p["sigma"] * rng.standard_normal(x[idx].shape)
        elif kind == "gyro-replay":
            old = self.history[0][1]
            x[idx] = old[:, cols] if cols is not None else old
        elif kind in ("motor-efficiency", "motor-loss"):
            x[self.rows, s.motor - 1] *= s.efficiency
        else:  # pragma: no cover - spec.parse admits only known kinds
            raise ValueError(f"unknown attack kind {kind!r}")


class AttackSet:
    """The attacks of a batch: ``specs[i]`` is the list of attacks of vehicle ``i``.

    Attacks on the same channel are applied in the order in which they first appear in the
    batch. ``seed`` seeds the noise of ``gyro-noise`` and ``gps-glitch``.
    """

    def __init__(self, specs: Sequence[Sequence[SpecLike]], seed: int = 0) -> None:
        self.n = len(specs)
        self.specs: List[List[AttackSpec]] = [[parse(s) if isinstance(s, str) else s for s in lst] for lst in specs]
        for lst in self.specs:
            for s in lst:
                if not isinstance(s, AttackSpec):
                    raise TypeError(f"attacks must be spec strings or AttackSpec, got {type(s).__name__}")
        self.rng = np.random.default_rng(seed)
        rows: Dict[Tuple[str, str], List[int]] = {}
        first: Dict[Tuple[str, str], AttackSpec] = {}
        for i, lst in enumerate(self.specs):
            for s in lst:
                for ch in s.channels:
                    key = (ch, str(s))
                    rows.setdefault(key, []).append(i)
                    first.setdefault(key, s)
        self.groups: Dict[str, List[_Group]] = {ch: [] for ch in CHANNELS}
        for (ch, k), r in rows.items():
            g = _Group(first[(ch, k)], ch, r)
            if g.spec.kind in ("gyro-resonance", "imu-rocking") and g.amplitude() == 0.0:
                continue
            self.groups[ch].append(g)

    @classmethod
    def single(cls, specs: Sequence[SpecLike], seed: int = 0) -> "AttackSet":
        """One vehicle's attacks."""
        return cls([list(specs)], seed)

    def apply(self, channel: str, t: float, values: np.ndarray) -> np.ndarray:
        """The readings of ``channel`` at ``t`` after the attacks (a new array)."""
        if channel not in self.groups:
            raise ValueError(f"unknown channel {channel!r} (known: {', '.join(CHANNELS)})")
        out = np.array(values, dtype=np.float64, copy=True)
        if out.shape[0] != self.n:
            raise ValueError(f"{channel} readings must have {self.n} rows, got {out.shape[0]}")
        for g in self.groups[channel]:
            g.apply(t, out, self.rng)
        return out

    def compiled(self) -> List[List[tuple]]:
        """Per vehicle, its attacks in the simulator's block-loop form (``_Group.compiled``),
        in the order :meth:`apply` applies them (each once per vehicle). The block loop
        reproduces :meth:`apply` bit for bit, except that ``gyro-noise`` and ``gps-glitch``
        draw their noise from each vehicle's own stream (same distributions, other draws)."""
        out: List[List[tuple]] = [[] for _ in range(self.n)]
        for ch in CHANNELS:
            for g in self.groups[ch]:
                c = g.compiled()
                for i in dict.fromkeys(g.rows.tolist()):
                    out[i].append(c)
        return out

    def active(self, t: float) -> np.ndarray:
        """(N,) bool: vehicles with any attack active at ``t``."""
        a = np.zeros(self.n, dtype=bool)
        for i, lst in enumerate(self.specs):
            a[i] = any(s.active(t) for s in lst)
        return a

    def first_start(self) -> np.ndarray:
        """(N,) onset of each vehicle's first attack (inf without attacks)."""
        return np.array([min((s.start for s in lst), default=np.inf) for lst in self.specs])
