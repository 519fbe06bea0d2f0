"""The guard's settings: detector, recovery, and which presets are which (Rust core,
``imuguard_core::guard``).

Data flow per 1 kHz tick: sensors -> guard (estimator -> detector -> recovery) -> controller.
The guard is transparent (the controller gets the fused attitude and the gyro) until the IMU
is isolated; it then hands the controller the recovered attitude and rates instead.

Statistics (docs/fdi.md): per sensor group (``position`` x, y, z; ``roll_pitch``; ``heading``;
``rates`` p, q, r) the SVSF's windowed squared innovations (eq. 5) per measured tick, and the
``cross_check`` (fused roll/pitch against the attitude recovered from position + heading,
smoothed over ~5 fixes), each over its nominal value: the *ratio*, 1 on average in nominal
flight. Detectors:

- ``innovation`` (default, ours): rates anomaly -> IMU, else position -> position sensor,
  else heading -> compass; a roll/pitch anomaly confirmed by the cross-check for ``confirm``
  ticks -> IMU.
- ``paper``: any residual anomaly; chattering of p, q or r beyond its band -> IMU, else a
  heading anomaly -> compass, else the position sensor.
- ``residual-only``: the anomalous group with the largest ratio over threshold names its own
  sensor (the conventional baseline the paper argues against).

Thresholds come from :func:`imuguard.sim.calibrate_detector` (nominal flights, a target
false-alarm rate) and are stored in the vehicle preset's ``[detector]`` table.
Units: SI, NED/FRD, rad; times in s.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional, Sequence, Tuple, Union

from . import _core
from ._validate import finite_number, instance, integer
from .attitude import RecoveryConfig
from .constants import SENSORS
from .estimator import SvsfConfig
from .ins_filter import ins_filter
from .layout import DIAG
from .vehicles.position import PositionSensor, of_preset

DETECTORS = ("innovation", "paper", "residual-only")
#: The guard presets every comparison uses (:func:`guard_for`), in the order results are
#: shown: no guard, the paper's rule with its plain recovery, the conventional baseline
#: detector with our recovery, and the default (innovation detector + observer recovery).
GUARD_PRESETS = ("none", "paper", "residual-only", "default")
RECOVERY_MODES = ("observer", "paper")
GROUPS = ("position", "roll_pitch", "heading", "rates", "cross_check")
STATES = ("warmup", "nominal", "anomaly", "isolated")
#: The long-window heading test learns the gyro's heading bias this long (s) from the first
#: compass sample, and is silent until then (docs/fdi.md, "Slow attacks").
HEADING_DRIFT_LEARN_S: float = _core.HEADING_DRIFT_LEARN_S
#: The INS step test is silent this long (s) after the first position fix (its attitude and
#: filter settle; start the guard before take-off), and watches this long (s) after its first
#: crossing before it names a sensor (docs/fdi.md, "Slow attacks").
INS_SETTLE_S: float = _core.INS_SETTLE_S
INS_HOLD_S: float = _core.INS_HOLD_S
#: The INS step test's two GLRs (the ``ins`` diagnostic and ``ins_threshold``): a velocity
#: step in the position, an acceleration step in the INS.
INS_TESTS = ("velocity_step", "accel_step")
#: Columns of the per-tick diagnostics (``_core.Guard.step``'s ``diag``; the layout
#: :data:`imuguard.layout.DIAG`), one name per column.
DIAG_COLUMNS = tuple(
    name if n == 1 else f"{name}_{part}"
    for name, _at, n in DIAG.fields
    for part in ({"ratio": GROUPS, "ch": ("p", "q", "r"), "ins": INS_TESTS}[name] if n > 1 else (None,))
)
#: Values of the ``source`` column: where the controller's feedback came from.
SOURCES = ("imu", "recovery", "held")
#: The detector's rules, by their codes (``_core.Guard.diagnostics``' ``rule``; the C ABI's
#: ``IMUGUARD_RULE_*``): which one made the isolation (docs/fdi.md); from Rust.
RULES = tuple(_core.RULES)
#: Why the recovery is not usable (feeding back) or not ready (idle), by code
#: (``IMUGUARD_HEALTH_*``); from Rust.
HEALTH_REASONS = tuple(_core.HEALTH_REASONS)
#: The paper's chattering band on CH_q for its vehicle (section III); its units and scaling
#: are not given, so it is reported beside the calibrated band, not used as is.
PAPER_CH_Q_BAND = 0.06
_OFF = 1e30
#: The detector's counts, as the presets, the calibration and :class:`DetectorConfig`'s
#: defaults give them: ticks of the 1 kHz loop, i.e. milliseconds. At another loop rate
#: :meth:`DetectorConfig.at_rate` turns each into the same time in that loop's ticks.
COUNT_FIELDS = ("persist", "release", "confirm", "imu_confirm", "actuator_window", "warmup", "cross_persist",
                "cross_impulse")
#: The paper's residual window, s (20 ticks at 1 kHz).
RESIDUAL_WINDOW_S = 0.02


def rate_table(loop_rate: float) -> Optional[str]:
    """The name of the ``[detector]`` sub-table calibrated at ``loop_rate`` Hz (None: 1 kHz,
    the table itself), e.g. ``loop_400hz``."""
    return None if float(loop_rate) == 1000.0 else f"loop_{float(loop_rate):g}hz"


def _positive_tuple(name: str, v, n: int, positive: bool = True) -> Tuple[float, ...]:
    try:
        t = tuple(float(x) for x in v)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of {n} numbers, got {type(v).__name__}") from None
    if len(t) != n:
        raise ValueError(f"{name} must have {n} values, got {len(t)}")
    for x in t:
        finite_number(name, x, positive=positive)
    return t


@dataclass(frozen=True)
class DetectorConfig:
    """Detector settings. ``nominal`` per group (:data:`GROUPS`) in the group's squared unit
    (m^2, rad^2, rad^2, (rad/s)^2, rad^2); ``threshold`` per group as a ratio to nominal; ``chatter_band`` on
    CH_p, CH_q, CH_r in rad/s per tick; the counts in ticks (1 kHz)."""

    kind: str = "innovation"
    nominal: Tuple[float, ...] = field(default=(1.0,) * 5, metadata={"unit": "group unit^2"})
    threshold: Tuple[float, ...] = field(default=(_OFF,) * 5, metadata={"unit": "-"})
    chatter_band: Tuple[float, ...] = field(default=(_OFF,) * 3, metadata={"unit": "rad/s per tick"})
    persist: int = field(default=3, metadata={"unit": "ticks"})
    release: int = field(default=200, metadata={"unit": "ticks"})
    confirm: int = field(default=50, metadata={"unit": "ticks"})
    #: innovation rule: ticks a rates anomaly without roll/pitch or cross-check agreement
    #: (and a heading anomaly) must last before it isolates the IMU (the compass); 0: at once.
    #: The log replay sets it (real data's torque model is crude; docs/logs.md)
    imu_confirm: int = field(default=0, metadata={"unit": "ticks"})
    #: innovation rule: ticks of evidence the actuator test gathers before it calls a rates
    #: anomaly a failing motor (isolated "actuator") rather than the IMU; 0: no actuator test
    #: (docs/fdi.md)
    actuator_window: int = field(default=20, metadata={"unit": "ticks"})
    warmup: int = field(default=1000, metadata={"unit": "ticks"})
    #: the long-window heading test (the compass against the gyro-integrated heading;
    #: docs/fdi.md "Slow attacks"): nominal of its statistic and its threshold as a ratio
    #: (1e30: off); under the innovation rule its anomaly names the compass
    heading_drift_nominal: float = field(default=1.0, metadata={"unit": "rad^2"})
    heading_drift_threshold: float = field(default=_OFF, metadata={"unit": "-"})
    #: innovation rule: ticks a cross-check anomaly must last with no other anomaly before it
    #: isolates the IMU (a slow accelerometer or gyro drift); 0: off
    cross_persist: int = field(default=0, metadata={"unit": "ticks"})
    #: innovation rule, with ``cross_persist``: a cross-check anomaly that rose before the
    #: roll/pitch one and cleared within this many ticks isolates the position sensor (a
    #: spoofed jump's acceleration impulse); 0: off
    cross_impulse: int = field(default=0, metadata={"unit": "ticks"})
    #: the INS step test (docs/fdi.md "Slow attacks"; ``ins.rs``): its steady-state Kalman
    #: gain per position fix for the states position, velocity, acceleration error and that
    #: error's rate (finite), its innovation variance, the fix interval the gain is for (in
    #: (0, 1]), and the thresholds of its two GLRs (:data:`INS_TESTS`; 1e30: off, and off it
    #: does not run); under the innovation rule, after its hold the larger names the position
    #: sensor or the IMU
    ins_gain: Tuple[float, ...] = field(default=(0.0,) * 4, metadata={"unit": "1, 1/s, 1/s^2, 1/s^3"})
    ins_innovation_var: float = field(default=1.0, metadata={"unit": "m^2"})
    ins_fix_dt: float = field(default=0.02, metadata={"unit": "s"})
    ins_threshold: Tuple[float, ...] = field(default=(_OFF,) * 2, metadata={"unit": "-"})

    def __post_init__(self) -> None:
        if self.kind not in DETECTORS:
            raise ValueError(f"kind must be one of {', '.join(DETECTORS)}, got {self.kind!r}")
        object.__setattr__(self, "nominal", _positive_tuple("nominal", self.nominal, 5))
        object.__setattr__(self, "threshold", _positive_tuple("threshold", self.threshold, 5))
        object.__setattr__(self, "chatter_band", _positive_tuple("chatter_band", self.chatter_band, 3))
        integer("persist", self.persist, 1, 65535)
        integer("release", self.release, 1, 65535)
        integer("confirm", self.confirm, 1, 65535)
        integer("imu_confirm", self.imu_confirm, 0, 65535)
        integer("actuator_window", self.actuator_window, 0, 65535)
        integer("warmup", self.warmup, 0, 2**31)
        finite_number("heading_drift_nominal", self.heading_drift_nominal, positive=True)
        finite_number("heading_drift_threshold", self.heading_drift_threshold, positive=True)
        integer("cross_persist", self.cross_persist, 0, 65535)
        integer("cross_impulse", self.cross_impulse, 0, 65535)
        object.__setattr__(self, "ins_gain", _positive_tuple("ins_gain", self.ins_gain, 4, positive=False))
        finite_number("ins_innovation_var", self.ins_innovation_var, positive=True)
        if not finite_number("ins_fix_dt", self.ins_fix_dt, positive=True) <= 1.0:
            raise ValueError(f"ins_fix_dt must be in (0, 1], got {self.ins_fix_dt}")
        object.__setattr__(self, "ins_threshold", _positive_tuple("ins_threshold", self.ins_threshold, 2))

    def at_rate(self, loop_rate: float) -> "DetectorConfig":
        """This detector, its counts given in ticks of 1 kHz (:data:`COUNT_FIELDS`), for a loop
        of ``loop_rate`` Hz: each count the same time in that loop's ticks, rounded (at least 1
        tick; 0, off, stays 0). The thresholds are not changed: calibrate at the rate
        (``imuguard calibrate VEHICLE --loop-rate HZ``)."""
        rate = finite_number("loop_rate", loop_rate, positive=True)
        if rate == 1000.0:
            return self
        scaled = {f: (0 if getattr(self, f) == 0 else max(1, int(round(getattr(self, f) * rate / 1000.0))))
                  for f in COUNT_FIELDS}
        return replace(self, **scaled)

    @classmethod
    def from_preset(cls, preset, kind: str = "innovation", loop_rate: float = 1000.0) -> "DetectorConfig":
        """The calibrated detector stored in a vehicle preset's ``[detector]`` table: for its
        own position sensor (motion capture), or the ``[detector.KIND]`` table for a preset
        whose position sensor is another kind (:meth:`imuguard.vehicles.PositionSensor.apply`).
        Those are calibrated at the kind's defaults; with other rates, noises or delays the
        INS step test's filter (``ins_gain``, ``ins_innovation_var``, ``ins_fix_dt``) is
        derived for the sensor as it is, the thresholds are the kind's (recalibrate with
        ``imuguard calibrate VEHICLE --position-sensor SPEC`` for exact ones).

        At a ``loop_rate`` (Hz) other than 1 kHz the thresholds are those of the table
        calibrated at that rate (:func:`rate_table`, inside the sensor kind's), the counts still
        in ticks of 1 kHz (:meth:`at_rate` converts them)."""
        d = dict(getattr(preset, "detector", {}) or {})
        if not d:
            raise ValueError(
                f"vehicle {preset.name!r} has no calibrated [detector] table; "
                "run imuguard.sim.calibrate_detector for it"
            )
        sensor = of_preset(preset)
        if sensor.kind != "mocap":
            sub = d.get(sensor.kind)
            if not isinstance(sub, dict) or not sub:
                raise ValueError(
                    f"vehicle {preset.name!r} has no [detector.{sensor.kind}] table (its detector calibrated "
                    f"on {sensor.kind} position); run imuguard calibrate {preset.name} --position-sensor "
                    f"{sensor.kind} --write"
                )
            d = dict(sub)
        table = rate_table(loop_rate)
        if table is not None:
            sub = d.get(table)
            where = "detector" if sensor.kind == "mocap" else f"detector.{sensor.kind}"
            if not isinstance(sub, dict) or not sub:
                raise ValueError(
                    f"vehicle {preset.name!r} has no [{where}.{table}] table (its detector calibrated at a "
                    f"{float(loop_rate):g} Hz loop); run imuguard calibrate {preset.name} --loop-rate "
                    f"{float(loop_rate):g}" + ("" if sensor.kind == "mocap" else f" --position-sensor {sensor.kind}")
                    + " --write"
                )
            d = dict(sub)
        if sensor.kind != "mocap" and sensor != PositionSensor.default(sensor.kind):
            fix_dt = 1.0 / sensor.rate
            gain, var = ins_filter(sensor.noise, fix_dt)
            d.update(ins_gain=tuple(gain), ins_innovation_var=var, ins_fix_dt=fix_dt)
        keys = ("nominal", "threshold", "chatter_band", "persist", "release", "confirm", "imu_confirm",
                "actuator_window", "warmup", "heading_drift_nominal", "heading_drift_threshold",
                "cross_persist", "cross_impulse", "ins_gain", "ins_innovation_var", "ins_fix_dt",
                "ins_threshold")
        return cls(kind=kind, **{k: d[k] for k in keys if k in d})


@dataclass(frozen=True)
class GuardConfig:
    """The whole guard: estimator, detector, recovery and switches.

    Nested as Rust's ``imuguard_core::GuardConfig``: ``detector``, ``svsf`` (the estimator),
    ``recovery`` (:class:`imuguard.attitude.RecoveryConfig`) and ``recovery_mode``. ``fdi``
    False: monitor only (statistics computed, nothing isolated). ``recover`` False: an IMU
    isolation is reported but the controller keeps the IMU's feedback."""

    detector: DetectorConfig = field(default_factory=DetectorConfig)
    svsf: SvsfConfig = field(default_factory=SvsfConfig.paper)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    recovery_mode: str = "observer"
    fdi: bool = True
    recover: bool = True
    #: run the chattering estimator (eq. 6, the CH columns); None: when the detector reads it
    #: (the paper's rule). It costs about a fifth of a tick on the Cortex-M4.
    chattering: Optional[bool] = None

    def __post_init__(self) -> None:
        instance("detector", self.detector, DetectorConfig)
        instance("recovery", self.recovery, RecoveryConfig)
        if self.recovery_mode not in RECOVERY_MODES:
            raise ValueError(f"recovery_mode must be one of {', '.join(RECOVERY_MODES)}, got {self.recovery_mode!r}")

    @classmethod
    def preset(cls, name: str, vehicle, loop_rate: float = 1000.0, **overrides) -> "GuardConfig":
        """``"paper"``: the paper's detector rule and plain recovery; ``"default"``: the
        innovation detector and the observer recovery; ``"residual-only"``: the baseline
        detector with the observer recovery. All use the paper's SVSF and the thresholds
        calibrated for ``vehicle`` (a :class:`imuguard.vehicles.Preset`), for a loop of
        ``loop_rate`` Hz (:meth:`at_rate`)."""
        # (The recovery's fit, history and gains follow the vehicle's position sensor; for the
        # presets' motion capture they are the defaults.)
        recovery = RecoveryConfig.for_position_sensor(of_preset(vehicle))
        if name == "paper":
            c = cls(detector=DetectorConfig.from_preset(vehicle, "paper", loop_rate), recovery=recovery,
                    recovery_mode="paper")
        elif name in ("default", "residual-only"):
            kind = "innovation" if name == "default" else "residual-only"
            c = cls(detector=DetectorConfig.from_preset(vehicle, kind, loop_rate), recovery=recovery)
        else:
            raise ValueError(f"guard preset must be 'paper', 'default' or 'residual-only', got {name!r}")
        c = c.at_rate(loop_rate)
        return replace(c, **overrides) if overrides else c

    def at_rate(self, loop_rate: float) -> "GuardConfig":
        """This guard (its settings those of a 1 kHz loop: counts in ticks of 1 kHz, the
        paper's 20-tick window) for a loop of ``loop_rate`` Hz: the estimator's tick, the
        residual window (:data:`RESIDUAL_WINDOW_S`) and the detector's counts
        (:meth:`DetectorConfig.at_rate`) in that loop's ticks; the recovery ticks with the
        estimator. The thresholds are kept (calibrate at the rate)."""
        rate = finite_number("loop_rate", loop_rate, positive=True)
        if rate == 1000.0:
            return self
        window = max(1, int(round(RESIDUAL_WINDOW_S * rate)))
        return replace(self, svsf=replace(self.svsf, dt=1.0 / rate, residual_window=window),
                       detector=self.detector.at_rate(rate))


def guard_for(name: str, vehicle, loop_rate: float = 1000.0) -> Optional[GuardConfig]:
    """The guard of preset ``name`` (:data:`GUARD_PRESETS`; ``"none"``: no guard, None) for
    ``vehicle`` (a :class:`imuguard.vehicles.Preset`) at a loop of ``loop_rate`` Hz."""
    return None if name == "none" else GuardConfig.preset(name, vehicle, loop_rate)


def make_guard(params: Sequence, config: GuardConfig, attitude_rate_hz: float):
    """The batched Rust guard (``_core.Guard``): one per vehicle parameter set in ``params``
    (:class:`imuguard.VehicleParams`), all with ``config``; the flight software's fused
    attitude arrives at ``attitude_rate_hz`` (Hz)."""
    instance("config", config, GuardConfig)
    return _core.Guard(list(params), config, float(attitude_rate_hz))


def detector_for(vehicle, kind: Optional[str] = None) -> DetectorConfig:
    """The calibrated detector of ``vehicle`` with rule ``kind`` (default ``innovation``)."""
    return DetectorConfig.from_preset(vehicle, kind or "innovation")


Sensor = Union[str, None]

__all__ = [
    "DetectorConfig", "GuardConfig", "DETECTORS", "RECOVERY_MODES", "GROUPS", "SENSORS",
    "STATES", "HEADING_DRIFT_LEARN_S", "INS_SETTLE_S", "INS_HOLD_S", "INS_TESTS", "DIAG_COLUMNS", "PAPER_CH_Q_BAND", "detector_for", "make_guard",
    "GUARD_PRESETS", "guard_for", "COUNT_FIELDS", "RESIDUAL_WINDOW_S", "rate_table",
]
