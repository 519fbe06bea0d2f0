"""Attack specifications: the ``KIND:key=value,...`` strings of the CLI and the Python API.

Every kind has the common keys ``start`` (s, default 0), ``duration`` (s, default: to the end)
and ``axis`` (``x``, ``y``, ``z`` or ``all``, default ``all``; body FRD axes for the IMU,
world NED axes for position), plus its own keys below. Units are SI; angles in rad.
An unknown kind or key, a missing required key or a malformed value raises ``ValueError``
naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Mapping, Optional, Tuple

#: Channels an attack can act on: the sensors, and ``motors`` (a physical fault of the
#: vehicle: the motor efficiencies of the truth, in [0, 1] per motor, PX4 order).
CHANNELS = ("gyro", "accel", "position", "heading", "motors")


@dataclass(frozen=True)
class KindInfo:
    """What a kind acts on and which keys it takes: key -> (unit, default or None if required)."""

    channels: Tuple[str, ...]
    keys: Mapping[str, Tuple[str, Optional[float]]]
    doc: str


KINDS: Dict[str, KindInfo] = {
    "gyro-bias": KindInfo(("gyro",), {"value": ("rad/s", None)}, "constant offset on the gyro"),
    "accel-bias": KindInfo(("accel",), {"value": ("m/s^2", None)}, "constant offset on the accelerometer"),
    "position-bias": KindInfo(("position",), {"value": ("m", None)}, "constant offset on the position fix"),
    "heading-bias": KindInfo(("heading",), {"value": ("rad", None)}, "constant offset on the heading"),
    "gyro-ramp": KindInfo(
        ("gyro",), {"rate": ("rad/s^2", None), "rise": ("s", 0.0)},
        "offset growing at `rate` from the onset (with `rise` > 0 the rate itself grows from zero to "
        "`rate` over the first `rise` s: the ramped form: no step in the rate at the onset)",
    ),
    "position-drift": KindInfo(
        ("position",), {"rate": ("m/s", None), "rise": ("s", 0.0)},
        "position offset growing at `rate` (`rise`: as for gyro-ramp)",
    ),
    "heading-drift": KindInfo(
        ("heading",), {"rate": ("rad/s", None), "rise": ("s", 0.0)},
        "heading offset growing at `rate` (`rise`: as for gyro-ramp)",
    ),
    "accel-ramp": KindInfo(
        ("accel",), {"rate": ("m/s^3", None), "rise": ("s", 0.0)},
        "accelerometer offset growing at `rate` (`rise`: as for gyro-ramp)",
    ),
    "gyro-resonance": KindInfo(
        ("gyro", "accel"),
        {"amplitude": ("rad/s", None), "freq": ("Hz", None), "accel": ("m/s^2", 0.0), "phase": ("rad", 0.0)},
        "sinusoid as seen in the sampled output after aliasing (Son et al. 2015); "
        "`accel` > 0 injects the same waveform on the accelerometer with that amplitude",
    ),
    "imu-rocking": KindInfo(
        ("gyro", "accel"),
        {
            "amplitude": ("rad/s", 30.0),
            "low": ("Hz", 3.0),
            "high": ("Hz", 60.0),
            "accel": ("m/s^2", 10.0),
        },
        "the paper's experiment: a high-low-frequency aliased signal on gyro and accelerometer "
        "together, (sin(2 pi low t) + sin(2 pi high t)) / 2 times the amplitudes. The paper gives "
        "no amplitudes; the defaults (30 rad/s, near the +-34.9 rad/s full scale, and 10 m/s^2) "
        "were chosen so that the unprotected `paper` vehicle is lost about 0.2 s after onset, as "
        "the paper's experiment was (measured here: 0.19 s)",
    ),
    "gyro-stuck": KindInfo(("gyro",), {}, "output frozen at its value at the onset"),
    "gyro-zero": KindInfo(("gyro",), {}, "output forced to zero"),
    "gyro-noise": KindInfo(("gyro",), {"sigma": ("rad/s", None)}, "extra white Gaussian noise"),
    "gyro-replay": KindInfo(("gyro",), {"delay": ("s", None)}, "output replaced by the reading of `delay` s ago"),
    "position-jump": KindInfo(
        ("position",), {"value": ("m", None)},
        "a GPS glitch as a step: the fix jumps by `value` m on each chosen axis at the onset and stays "
        "there for `duration` (the arithmetic of position-bias, named for the real fault: the position "
        "jump of ArduPilot's GPS-glitch check and of the RAIM/integrity literature's step failure)",
    ),
    "gps-glitch": KindInfo(
        ("position",),
        {"value": ("m", 5.0), "wander": ("m", 1.0), "tau": ("s", 20.0), "noise": ("m", 1.0)},
        "a degraded GNSS fix, three published error shapes added: a step of `value` m at the onset "
        "(the glitch), multipath wander as a first-order Gauss-Markov process of standard deviation "
        "`wander` m and correlation time `tau` s (the model of slowly varying GNSS errors in Brown and "
        "Hwang, Introduction to Random Signals and Applied Kalman Filtering, 4th ed., sec. 9; multipath "
        "correlation times of seconds to minutes, Kaplan and Hegarty, Understanding GPS/GNSS, 3rd ed., "
        "ch. 11), and a burst of white noise of `noise` m (a fix of high dilution of precision); on each "
        "chosen axis, independently; seeded",
    ),
    "motor-efficiency": KindInfo(
        ("motors",), {"motor": ("-", None), "value": ("-", None)},
        "a failing motor or propeller (worn bearing, chipped or damaged propeller, weak ESC): motor "
        "`motor`'s thrust and reaction torque scaled by `value` in [0, 1]; `motor` counts from 1 in the "
        "layout's PX4 motor order. In a replayed log (no physics to change) motor `motor`'s recorded "
        "command is raised to u / sqrt(value): what the guard would see of a motor delivering `value` "
        "of its thrust, without the vehicle's reaction",
    ),
    "motor-loss": KindInfo(
        ("motors",), {"motor": ("-", None)},
        "motor `motor` lost (motor-efficiency with value 0): no thrust and no torque from it",
    ),
}

AXES = {"x": (0,), "y": (1,), "z": (2,), "all": (0, 1, 2)}
#: The kinds without axes (a heading is one number; a motor fault names its motor).
AXISLESS = ("heading-bias", "heading-drift", "motor-efficiency", "motor-loss")
COMMON = {"start": ("s", 0.0), "duration": ("s", math.inf), "axis": ("-", "all")}


@dataclass(frozen=True)
class AttackSpec:
    """One attack: its kind, timing, axis and parameters (SI units)."""

    kind: str
    start: float = 0.0
    duration: float = math.inf
    axis: str = "all"
    params: Mapping[str, float] = field(default_factory=dict)

    @property
    def end(self) -> float:
        return _window_end(self.start, self.duration)

    @property
    def channels(self) -> Tuple[str, ...]:
        return KINDS[self.kind].channels

    @property
    def axes(self) -> Tuple[int, ...]:
        return AXES[self.axis]

    @property
    def motor(self) -> Optional[int]:
        """The motor (from 1, PX4 order) of a motor fault, else None."""
        m = self.params.get("motor")
        return None if m is None else int(m)

    @property
    def efficiency(self) -> float:
        """The efficiency a motor fault leaves its motor (0 for a loss; 1 for other kinds)."""
        if self.kind == "motor-loss":
            return 0.0
        return float(self.params["value"]) if self.kind == "motor-efficiency" else 1.0

    def active(self, t: float) -> bool:
        return self.start <= t < self.end

    def __str__(self) -> str:
        parts = [f"{k}={_fmt(v)}" for k, v in self.params.items()]
        if self.start:
            parts.append(f"start={_fmt(self.start)}")
        if math.isfinite(self.duration):
            parts.append(f"duration={_fmt(self.duration)}")
        if self.axis != "all":
            parts.append(f"axis={self.axis}")
        return self.kind + (":" + ",".join(parts) if parts else "")

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "start": self.start,
            "duration": self.duration if math.isfinite(self.duration) else None,
            "axis": self.axis,
            **dict(self.params),
        }


def _window_end(start: float, duration: float) -> float:
    """The end of an attack's window (s): start + duration (a function, so that mutation
    testing reaches it; mutmut skips properties)."""
    return start + duration


def _fmt(v: float) -> str:
    """Shortest text that parses back to the same float (``2`` rather than ``2.0``)."""
    r = repr(float(v))
    return r[:-2] if r.endswith(".0") else r


def _number(kind: str, key: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"attack {kind}: {key}={text!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"attack {kind}: {key} must be finite, got {text!r}")
    return v


def parse(text: str) -> AttackSpec:
    """Parse ``KIND:key=value,...`` (e.g. ``gyro-bias:axis=y,value=0.5,start=5``)."""
    if not isinstance(text, str):
        raise TypeError(f"attack spec must be a string, got {type(text).__name__}")
    kind, _, rest = text.strip().partition(":")
    kind = kind.strip()
    if kind not in KINDS:
        known = ", ".join(sorted(KINDS))
        raise ValueError(f"unknown attack kind {kind!r} (known: {known})")
    info = KINDS[kind]
    values: Dict[str, str] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, val = item.partition("=")
        key = key.strip()
        if not eq:
            raise ValueError(f"attack {kind}: expected key=value, got {item!r}")
        if key not in info.keys and key not in COMMON:
            allowed = ", ".join(list(info.keys) + list(COMMON))
            raise ValueError(f"attack {kind}: unknown key {key!r} (allowed: {allowed})")
        if key in values:
            raise ValueError(f"attack {kind}: key {key!r} given twice")
        values[key] = val.strip()
    return make(kind, **values)


def make(kind: str, **values) -> AttackSpec:
    """Build a spec from keyword values (numbers or strings), with the same checks as
    :func:`parse`."""
    if kind not in KINDS:
        raise ValueError(f"unknown attack kind {kind!r} (known: {', '.join(sorted(KINDS))})")
    info = KINDS[kind]
    for key in values:
        if key not in info.keys and key not in COMMON:
            raise ValueError(f"attack {kind}: unknown key {key!r}")
    axis = str(values.get("axis", "all"))
    if axis not in AXES:
        raise ValueError(f"attack {kind}: axis must be x, y, z or all, got {axis!r}")
    if kind in AXISLESS and axis != "all":
        raise ValueError(f"attack {kind}: it has no axes (omit axis)")
    start = _number(kind, "start", str(values.get("start", 0.0)))
    if start < 0:
        raise ValueError(f"attack {kind}: start must be >= 0, got {start}")
    duration = math.inf
    if "duration" in values:
        duration = _number(kind, "duration", str(values["duration"]))
        if duration <= 0:
            raise ValueError(f"attack {kind}: duration must be > 0, got {duration}")
    params: Dict[str, float] = {}
    for key, (_unit, default) in info.keys.items():
        if key in values:
            params[key] = _number(kind, key, str(values[key]))
        elif default is None:
            raise ValueError(f"attack {kind}: missing key {key!r}")
        else:
            params[key] = float(default)
    for key in ("sigma", "delay", "freq", "low", "high", "tau"):
        if key in params and params[key] <= 0:
            raise ValueError(f"attack {kind}: {key} must be > 0, got {params[key]}")
    for key in ("amplitude", "accel", "wander", "noise", "rise"):
        if key in params and params[key] < 0:
            raise ValueError(f"attack {kind}: {key} must be >= 0, got {params[key]}")
    if "motor" in params:
        m = params["motor"]
        if not (m == int(m) and 1 <= m <= 8):
            raise ValueError(f"attack {kind}: motor must be a whole number from 1 to 8, got {_fmt(m)}")
    if kind == "motor-efficiency" and not 0.0 <= params["value"] <= 1.0:
        raise ValueError(f"attack {kind}: value must be in [0, 1], got {_fmt(params['value'])}")
    return AttackSpec(kind, start, duration, axis, params)
