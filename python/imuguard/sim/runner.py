"""Batch runner of the simulator (see the package docstring for the data flow).

Crash rules (per vehicle; the first one that trips sets ``crash_time``):
- tilt past 90 deg (the body z axis points above the horizon);
- ground contact faster than 1 m/s;
- leaving a 10 m geofence around the reference position.
A crashed vehicle keeps being simulated (its numbers after the crash are not used).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .. import _core
from ..attacks import AttackSet, AttackSpec, parse
from ..guard import GuardConfig, make_guard
from ..layout import BUS, CONTROL, DIAG, FEEDBACK, REFERENCE, TRUTH
from ..attitude import attitude_from_thrust
from ..constants import GRAVITY
from ..vehicles import Preset, load_preset
from . import blocks
from .landing import Landing
from .scenarios import SCENARIOS, reference
from .wind import Wind, parse_wind

DT = 1e-3  # s, the default tick (1 kHz)
#: The loop rates the simulator and the guard support, Hz.
LOOP_RATES = (250.0, 1000.0)


def loop_dt(rate: float) -> float:
    """The tick (s) of a loop at ``rate`` Hz, which must be in :data:`LOOP_RATES`."""
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate):
        raise TypeError(f"loop_rate must be a number of Hz, got {rate!r}")
    if not LOOP_RATES[0] <= rate <= LOOP_RATES[1]:
        raise ValueError(f"loop_rate must be {LOOP_RATES[0]:g} to {LOOP_RATES[1]:g} Hz, got {rate:g}")
    return 1.0 / float(rate)
CRASH_TILT = math.pi / 2
CRASH_IMPACT = 1.0  # m/s
GEOFENCE = 10.0  # m
SETTLE = 2.0  # s: errors are measured after this


@dataclass(frozen=True)
class Gains:
    """Cascade PD gains in acceleration units (so one set suits vehicles of any size)."""

    pos_kp: Tuple[float, float] = (6.0, 8.0)  # 1/s^2 (horizontal, vertical)
    pos_kd: Tuple[float, float] = (4.0, 5.0)  # 1/s
    att_kp: Tuple[float, float] = (300.0, 40.0)  # 1/s^2 (roll/pitch, yaw)
    att_kd: Tuple[float, float] = (30.0, 8.0)  # 1/s
    max_tilt: float = math.radians(35.0)  # rad


@dataclass(frozen=True)
class SimConfig:
    """One batch: vehicle preset, scenario, duration, seeds, attacks and perturbations."""

    vehicle: Union[str, Preset] = "paper"
    scenario: str = "hover"
    duration: float = 10.0  # s
    n: int = 1  # vehicles
    seed: int = 0  # vehicle i uses seed + i
    seeds: Optional[Sequence[int]] = None  # or these, one per vehicle
    attacks: Sequence[Sequence[Union[str, AttackSpec]]] = ()  # per vehicle, or one list for all
    mass_scale: Optional[np.ndarray] = None  # (n,) truth mass / nominal
    inertia_scale: Optional[np.ndarray] = None  # (n, 3) truth inertia / nominal
    noise_scale: float = 1.0  # all sensor noise densities and sigmas
    gust_sigma: float = 0.0  # m/s, Gauss-Markov wind gusts (time constant 1 s)
    wind: Tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s NED, steady
    #: a wind spec (:mod:`imuguard.sim.wind`: none, steady, gust, dryden), instead of
    #: ``wind`` and ``gust_sigma``; its draws are its own (seed + 104729)
    wind_model: Optional[str] = None
    gains: Gains = field(default_factory=Gains)
    record_every: int = 10  # ticks between log rows (100 Hz)
    #: the guard in the loop (FDI + recovery), one batched Rust call per tick; None: no guard
    guard: Optional[GuardConfig] = None
    #: with a guard: once it names a failing motor (isolated "actuator"), the controller's
    #: allocation uses its estimated efficiency (re-allocation, docs/fdi.md "Actuators")
    reallocate: bool = False
    #: m above the ground (NED z = -altitude) where the vehicle starts and its scenario flies
    altitude: float = 1.0
    #: once the guard isolates the IMU: "hold" (fly on, the scenario) or "land" (descend where
    #: it is, :mod:`imuguard.sim.landing`); "land" needs a guard
    on_imu_loss: str = "hold"
    #: Hz: the whole closed loop (physics, sensors, controller, guard) ticks at this rate,
    #: 250 to 1000 (PX4's and ArduPilot's rate loops run at 400 Hz by default); a guard must
    #: be built for it (``GuardConfig.preset(..., loop_rate=...)``)
    loop_rate: float = 1000.0


@dataclass
class SimResult:
    """Logs (rows every ``record_every`` ticks, vehicle axis second) and per-vehicle metrics."""

    config: SimConfig
    t: np.ndarray  # (R,)
    log: Dict[str, np.ndarray]  # each (R, N, ...)
    crashed: np.ndarray  # (N,)
    crash_time: np.ndarray  # (N,), nan when not crashed
    crash_reason: List[Optional[str]]
    position_error_rms: np.ndarray
    position_error_max: np.ndarray
    attitude_error_rms_deg: np.ndarray
    attacks: List[List[AttackSpec]]
    #: per vehicle, from the guard (None without a guard in the loop)
    first_detection_time: List[Optional[float]] = field(default_factory=list)
    isolated: List[Optional[str]] = field(default_factory=list)
    isolation_time: List[Optional[float]] = field(default_factory=list)
    #: per vehicle: (motor from 1, estimated efficiency) of an actuator isolation, or None
    isolated_motor: List[Optional[Tuple[int, float]]] = field(default_factory=list)
    recovery_active_from: List[Optional[float]] = field(default_factory=list)
    #: per vehicle, with on_imu_loss="land": landed, touchdown_speed, touchdown_offset
    landing: List[dict] = field(default_factory=list)

    def attack_start(self, i: int = 0) -> Optional[float]:
        """Start time (s) of vehicle ``i``'s first attack, None without attacks."""
        starts = [a.start for a in self.attacks[i]]
        return min(starts) if starts else None

    def false_alarm(self, i: int = 0) -> bool:
        """An isolation before any attack starts, or with no attack at all."""
        ti = self.isolation_time[i] if self.isolation_time else None
        if ti is None:
            return False
        start = self.attack_start(i)
        return start is None or ti < start

    def recovery_metrics(self, i: int = 0) -> dict:
        """Errors over the time the guard's recovery fed the controller (until a crash):
        position against the reference, and the recovered roll/pitch against the truth.
        The errors are None when the recovery was never active."""
        t0 = self.recovery_active_from[i] if self.recovery_active_from else None
        out = {"active_from": t0, "position_error_rms": None, "position_error_max": None,
               "attitude_error_max_deg": None}
        if t0 is None or "feedback" not in self.log:
            return out
        end = self.crash_time[i] if self.crashed[i] else np.inf
        sel = (self.t >= t0) & (self.t < end)
        if not sel.any():
            return out
        perr = np.linalg.norm(self.log["p"][sel, i] - self.log["ref"][sel, i, REFERENCE.p], axis=-1)
        e = euler_of(self.log["q"][sel, i])
        fb = self.log["feedback"][sel, i]
        att = np.abs(np.angle(np.exp(1j * (fb[:, FEEDBACK.attitude][:, 0:2] - e[:, 0:2]))))
        out.update(position_error_rms=float(np.sqrt(np.mean(perr**2))), position_error_max=float(perr.max()),
                   attitude_error_max_deg=float(np.degrees(att.max())))
        return out

    def displacement(self, i: int = 0, within: float = math.inf) -> Optional[float]:
        """The largest distance (m) of vehicle ``i`` from its reference after its first
        attack's onset and before its guard's isolation (or the end of the flight, or its
        crash, or ``within`` s after the onset): how far the attack pushed it while it went
        unnamed. None without attack, or when the flight ends before ``within``."""
        t0 = self.attack_start(i)
        if t0 is None:
            return None
        if math.isfinite(within) and t0 + within > self.t[-1] + 1e-9:
            return None
        end = min(self.crash_time[i] if self.crashed[i] else np.inf, t0 + within)
        ti = self.isolation_time[i] if self.isolation_time else None
        if ti is not None and ti >= t0:
            end = min(end, ti)
        sel = (self.t >= t0) & (self.t <= end)
        if not sel.any():
            return 0.0
        perr = np.linalg.norm(self.log["p"][sel, i] - self.log["ref"][sel, i, REFERENCE.p], axis=-1)
        return float(perr.max())

    def summary(self, i: int = 0) -> dict:
        """The JSON summary of vehicle ``i``."""
        ct = self.crash_time[i]
        return {
            "crashed": bool(self.crashed[i]),
            "crash_time": None if not np.isfinite(ct) else float(ct),
            "crash_reason": self.crash_reason[i],
            "duration": float(self.config.duration),
            "vehicle": self.config.vehicle if isinstance(self.config.vehicle, str) else self.config.vehicle.name,
            "scenario": self.config.scenario,
            "seed": int(self.config.seeds[i]) if self.config.seeds is not None else int(self.config.seed + i),
            "position_error_rms": float(self.position_error_rms[i]),
            "position_error_max": float(self.position_error_max[i]),
            "displacement": self.displacement(i),
            "attitude_error_rms_deg": float(self.attitude_error_rms_deg[i]),
            "attacks": [a.to_dict() for a in self.attacks[i]],
            "guard": self.config.guard is not None,
            "first_detection_time": self.first_detection_time[i] if self.first_detection_time else None,
            "isolated": self.isolated[i] if self.isolated else None,
            "isolation_time": self.isolation_time[i] if self.isolation_time else None,
            "isolated_motor": self.isolated_motor[i][0] if self.isolated_motor and self.isolated_motor[i] else None,
            "motor_efficiency": (round(float(self.isolated_motor[i][1]), 4)
                                 if self.isolated_motor and self.isolated_motor[i] else None),
            "false_alarm": self.false_alarm(i),
            "recovery": self.recovery_metrics(i),
            "altitude": float(self.config.altitude),
            "on_imu_loss": self.config.on_imu_loss,
            **(self.landing[i] if self.landing else
               {"landed": None, "touchdown_speed": None, "touchdown_offset": None}),
        }


def _sensor_suite(p: Preset, scale: float) -> SimpleNamespace:
    s = p.sensors
    return SimpleNamespace(
        gyro_noise_density=s["gyro"]["noise_density"] * scale,
        gyro_bias_sigma=s["gyro"]["bias_initial_sigma"] * scale,
        gyro_bias_random_walk=s["gyro"]["bias_random_walk"] * scale,
        gyro_full_scale=s["gyro"]["full_scale"],
        accel_noise_density=s["accel"]["noise_density"] * scale,
        # The flight software levels the accelerometer before flight (as every autopilot
        # does): what remains is the calibration residual, not the turn-on bias.
        accel_bias_sigma=s["accel"].get("calibrated_bias_sigma", s["accel"]["bias_initial_sigma"]) * scale,
        accel_bias_random_walk=s["accel"]["bias_random_walk"] * scale,
        accel_full_scale=s["accel"]["full_scale"],
        attitude_rate_hz=s["attitude"]["rate_hz"],
        heading_rate_hz=s["heading"]["rate_hz"],
        heading_sigma=s["heading"]["noise_sigma"] * scale,
        position_rate_hz=s["position"]["rate_hz"],
        position_delay_s=s["position"]["delay_s"],
        position_sigma=s["position"]["noise_sigma"] * scale,
        position_vel_sigma=(None if s["position"].get("vel_noise_sigma") is None
                            else s["position"]["vel_noise_sigma"] * scale),
        position_dropout=float(s["position"].get("dropout", 0.0)),
        nav=str(s["position"].get("nav", "fixes")),
    )


def per_vehicle_attacks(attacks, n: int) -> List[List[AttackSpec]]:
    if not attacks:
        return [[] for _ in range(n)]
    first = attacks[0]
    if isinstance(first, (str, AttackSpec)):  # one list for all vehicles
        specs = [parse(a) if isinstance(a, str) else a for a in attacks]
        return [list(specs) for _ in range(n)]
    if len(attacks) != n:
        raise ValueError(f"attacks must be one list for all vehicles or {n} lists, got {len(attacks)}")
    return [[parse(a) if isinstance(a, str) else a for a in lst] for lst in attacks]


def simulate(config: SimConfig = SimConfig(), override=None, monitor=None, *, per_tick: bool = False) -> SimResult:
    """Run one batch. With ``config.guard`` set, the guard (FDI + recovery) runs in the loop
    for all vehicles in one Rust call per tick and supplies the controller's feedback.
    ``override(t, bus, out) -> feedback (N, 7) or None`` may supply the controller's attitude
    and rate feedback per vehicle instead, rows ``[use, roll, pitch, yaw, p, q, r]`` (the
    controller does not know where its feedback comes from). It sees the sensor bus after the
    attacks and ``out`` (N, 7): the motor commands sent last tick and the onboard fused
    attitude. ``monitor(t, diag)`` is called every tick with the guard's diagnostics (N, 15)
    (columns: :data:`imuguard.guard.DIAG_COLUMNS`), e.g. for threshold calibration.

    The flight runs in blocks of ticks, one Rust call each (:mod:`imuguard.sim.blocks`;
    ``monitor`` is then called after each block, for each of its ticks); with ``override``,
    ``on_imu_loss="land"`` or ``per_tick=True`` it runs tick by tick in Python (the reference
    the block loop is tested against, bit for bit but for the noise of the ``gyro-noise``
    and ``gps-glitch`` attacks)."""
    cfg = config
    if cfg.scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {cfg.scenario!r} (known: {', '.join(SCENARIOS)})")
    if not (isinstance(cfg.n, int) and cfg.n >= 1):
        raise ValueError(f"n must be a positive integer, got {cfg.n!r}")
    if not (math.isfinite(cfg.duration) and cfg.duration > 0):
        raise ValueError(f"duration must be a positive number, got {cfg.duration!r}")
    if not (isinstance(cfg.altitude, (int, float)) and math.isfinite(cfg.altitude) and 0.2 <= cfg.altitude <= 500):
        raise ValueError(f"altitude must be 0.2 to 500 m, got {cfg.altitude!r}")
    dt = loop_dt(cfg.loop_rate)
    if cfg.guard is not None and abs(cfg.guard.svsf.dt - dt) > 1e-9 * dt:
        raise ValueError(
            f"guard.svsf.dt is {cfg.guard.svsf.dt:g} s but the loop ticks every {dt:g} s (loop_rate "
            f"{cfg.loop_rate:g} Hz): build the guard for the rate, GuardConfig.preset(name, vehicle, "
            f"loop_rate={cfg.loop_rate:g})"
        )
    landing = Landing(cfg.n, cfg.on_imu_loss)
    if cfg.on_imu_loss == "land" and cfg.guard is None:
        raise ValueError("on_imu_loss='land' needs a guard (it lands when the guard isolates the IMU)")
    preset = cfg.vehicle if isinstance(cfg.vehicle, Preset) else load_preset(cfg.vehicle)
    n = cfg.n
    ms = np.ones(n) if cfg.mass_scale is None else np.asarray(cfg.mass_scale, float).reshape(n)
    js = np.ones((n, 3)) if cfg.inertia_scale is None else np.asarray(cfg.inertia_scale, float).reshape(n, 3)
    v = preset.vehicle
    truth = [
        preset.truth_spec(mass=v["mass"] * ms[i], jx=v["jx"] * js[i, 0], jy=v["jy"] * js[i, 1], jz=v["jz"] * js[i, 2])
        for i in range(n)
    ]
    model = [preset.truth_spec()] * n
    suite = [_sensor_suite(preset, cfg.noise_scale)] * n
    attacks = per_vehicle_attacks(cfg.attacks, n)
    aset = AttackSet(attacks, seed=cfg.seed)
    p0 = np.tile([0.0, 0.0, -float(cfg.altitude)], (n, 1))
    # (The scenarios fly 1 m above NED z = 0; shifted to the altitude.)
    ref_origin = (0.0, 0.0, 1.0 - float(cfg.altitude))
    if cfg.seeds is not None and len(cfg.seeds) != n:
        raise ValueError(f"seeds must have one entry per vehicle ({n}), got {len(cfg.seeds)}")
    seeds = [int(x) for x in cfg.seeds] if cfg.seeds is not None else [cfg.seed + i for i in range(n)]
    sim = _core.Sim(truth, model, suite, cfg.gains, dt, p0, np.zeros(n), seeds)

    ticks = int(round(cfg.duration / dt))
    # The reference trajectory, computed a block of ticks at a time (memory does not grow
    # with the flight's length).
    block = 10_000
    ref = None
    # The sensor bus (N, BUS.width), written in place by the core (columns: imuguard.layout.BUS).
    bus = np.zeros((n, BUS.width))
    truth_x = np.zeros((n, TRUTH.width))
    out = np.zeros((n, CONTROL.width))  # motor commands, fused attitude
    no_feedback = np.zeros((n, FEEDBACK.width))
    ref_n = np.zeros((n, REFERENCE.width))
    wind = np.tile(np.asarray(cfg.wind, float), (n, 1))
    gust = np.zeros((n, 3))
    windgen = None
    if cfg.wind_model is not None:
        if cfg.gust_sigma > 0 or any(cfg.wind):
            raise ValueError("wind_model replaces wind and gust_sigma: give one or the other")
        windgen = Wind(parse_wind(cfg.wind_model), n, dt, np.random.default_rng(cfg.seed + 104729))
    rng = np.random.default_rng(cfg.seed + 7919)
    a_g = math.exp(-dt / 1.0)
    has = {ch: bool(aset.groups[ch]) for ch in aset.groups}
    check_motor_faults(attacks, preset.rotor_count)
    healthy = np.ones((n, CONTROL.u.stop - CONTROL.u.start))
    eff = known_eff = healthy
    guard = None
    if cfg.guard is not None:
        guard = make_guard([preset.model_params()] * n, cfg.guard, preset.sensors["attitude"]["rate_hz"])
        guard_fb = np.zeros((n, FEEDBACK.width))
        guard_diag = np.zeros((n, DIAG.width))

    if override is None and cfg.on_imu_loss == "hold" and not per_tick:  # the block loop
        sim.set_attacks(aset.compiled(), seeds)

        def wind_at(count: int) -> np.ndarray:
            nonlocal gust
            if windgen is not None:
                return windgen.block(count)
            out = np.empty((count, n, 3))
            for j in range(count):
                gust = a_g * gust + cfg.gust_sigma * math.sqrt(1 - a_g * a_g) * rng.standard_normal((n, 3))
                out[j] = wind + gust
            return out

        steady = wind if windgen is None and not cfg.gust_sigma > 0 else None
        t_log, rec = blocks.run(sim, guard, ticks, dt, n, cfg, ref_origin, wind_at, steady, monitor)
        log = blocks.log_of(rec, guard is not None)
        return finish(cfg, t_log, log, t_log.size, np.asarray(sim.impact_time()), attacks, guard)
    rows = (ticks + cfg.record_every - 1) // cfg.record_every
    log = new_log(rows, n, guard is not None)
    t_log = np.zeros(rows)
    impact_max = np.zeros(n)
    impact_time = np.full(n, np.nan)
    r = 0
    for k in range(ticks):
        t = (k + 1) * dt
        if windgen is not None:
            w = windgen.step()
        elif cfg.gust_sigma > 0:
            gust = a_g * gust + cfg.gust_sigma * math.sqrt(1 - a_g * a_g) * rng.standard_normal((n, 3))
            w = wind + gust
        else:
            w = wind
        if has["motors"]:
            e = aset.apply("motors", t, healthy)
            if not np.array_equal(e, eff):
                eff = e
                sim.set_efficiency(eff)
        sim.physics(w, bus, truth_x)
        if has["gyro"]:
            bus[:, BUS.gyro] = aset.apply("gyro", t, bus[:, BUS.gyro])
        if has["accel"]:
            bus[:, BUS.accel] = aset.apply("accel", t, bus[:, BUS.accel])
        if has["heading"] and bus[:, BUS.heading_fresh].any():
            bus[:, BUS.heading] = aset.apply("heading", t, bus[:, BUS.heading])
        if has["position"] and bus[:, BUS.position_fresh].any():
            bus[:, BUS.position] = aset.apply("position", t, bus[:, BUS.position])
        if bus[:, BUS.on_ground].any():
            imp = bus[:, BUS.impact_speed]
            impact_time[(imp > CRASH_IMPACT) & ~np.isfinite(impact_time)] = t
            np.maximum(impact_max, imp, out=impact_max)
        feedback = no_feedback
        if guard is not None:
            guard.step(t, bus, out, guard_fb, guard_diag)
            feedback = guard_fb
            if cfg.reallocate:
                known = _known_efficiency(guard_diag, healthy.shape[1])
                if not np.array_equal(known, known_eff):
                    known_eff = known
                    sim.set_model_efficiency(known_eff)
            if monitor is not None:
                monitor(t, guard_diag)
        if override is not None:
            o = override(t, bus, out)
            if o is not None:
                feedback = o
        if k % block == 0:
            ref = reference(cfg.scenario, (np.arange(k, min(k + block, ticks)) + 1) * dt, ref_origin)
        j = k % block
        if n == 1:
            rk = ref[j : j + 1]
        else:
            ref_n[:] = ref[j]
            rk = ref_n
        if guard is not None and cfg.on_imu_loss == "land":  # (nothing to watch with hold)
            landing.observe(t, guard_diag, bus, truth_x, rk)
            rk = landing.reference(t, rk)
        sim.control(bus, rk, feedback, out)
        if (k + 1) % cfg.record_every == 0 or k == ticks - 1:
            if r < rows:
                t_log[r] = t
                log["p"][r] = truth_x[:, TRUTH.p]
                log["q"][r] = truth_x[:, TRUTH.q]
                log["omega"][r] = truth_x[:, TRUTH.omega]
                record_readings(log, r, bus, out, rk, guard_diag if guard is not None else None,
                                guard_fb if guard is not None else None)
                r += 1
    res = finish(cfg, t_log, log, r, impact_time, attacks, guard)
    if guard is not None and cfg.on_imu_loss == "land":
        res.landing = [landing.metrics(i, bool(res.crashed[i]), float(res.crash_time[i])) for i in range(n)]
    return res


def _known_efficiency(diag: np.ndarray, width: int) -> np.ndarray:
    """(N, width) motor efficiencies the guard has named: 1, except the failing motor's."""
    e = np.ones((diag.shape[0], width))
    m = diag[:, DIAG.motor].astype(np.int64)
    rows = np.nonzero(m > 0)[0]
    e[rows, m[rows] - 1] = diag[rows, DIAG.motor_efficiency]
    return e


def check_motor_faults(attacks, rotors: int) -> None:
    """Every motor fault names a motor of the vehicle (1 to ``rotors``)."""
    for lst in attacks:
        for s in lst:
            if s.motor is not None and s.motor > rotors:
                raise ValueError(f"attack {s}: the vehicle has {rotors} motors (motor counts from 1)")


def new_log(rows: int, n: int, with_guard: bool) -> Dict[str, np.ndarray]:
    """The log arrays of ``rows`` rows of ``n`` vehicles (the layout every engine records):
    truth (``p`` NED, ``q`` Hamilton body to NED, ``omega`` FRD), the readings as the flight
    software saw them (attacked; with ``record_every = 1`` the complete sensor streams,
    fresh flags marking the ticks with a new sample), its commands and fused attitude, the
    reference, and with a guard its diagnostics and feedback."""
    log = {
        "p": np.zeros((rows, n, 3)), "q": np.zeros((rows, n, 4)), "omega": np.zeros((rows, n, 3)),
        "gyro": np.zeros((rows, n, 3)), "accel": np.zeros((rows, n, 3)), "fused": np.zeros((rows, n, 3)),
        "u": np.zeros((rows, n, CONTROL.u.stop - CONTROL.u.start)), "ref": np.zeros((rows, n, REFERENCE.width)),
        "heading": np.zeros((rows, n)), "heading_fresh": np.zeros((rows, n), bool),
        "position": np.zeros((rows, n, 3)), "position_fresh": np.zeros((rows, n), bool),
        "position_time": np.zeros((rows, n)),
        "velocity": np.zeros((rows, n, 3)), "velocity_fresh": np.zeros((rows, n), bool),
    }
    if with_guard:
        log["guard"] = np.zeros((rows, n, DIAG.width))  # columns: imuguard.guard.DIAG_COLUMNS
        log["feedback"] = np.zeros((rows, n, FEEDBACK.width))
    return log


def record_readings(log, r: int, bus, out, ref, diag=None, feedback=None) -> None:
    """Row ``r`` of the log from the sensor bus, the flight software's output (layouts BUS,
    CONTROL), the reference row(s) and the guard's diagnostics and feedback (or None)."""
    log["gyro"][r] = bus[:, BUS.gyro]
    log["accel"][r] = bus[:, BUS.accel]
    log["fused"][r] = out[:, CONTROL.fused]
    log["u"][r] = out[:, CONTROL.u]
    log["ref"][r] = ref
    log["heading"][r] = bus[:, BUS.heading]
    log["heading_fresh"][r] = bus[:, BUS.heading_fresh] != 0
    log["position"][r] = bus[:, BUS.position]
    log["position_fresh"][r] = bus[:, BUS.position_fresh] != 0
    log["position_time"][r] = bus[:, BUS.position_time]
    log["velocity"][r] = bus[:, BUS.velocity]
    log["velocity_fresh"][r] = bus[:, BUS.velocity_fresh] != 0
    if diag is not None:
        log["guard"][r] = diag
        log["feedback"][r] = feedback


def finish(cfg, t_log, log, rows: int, impact_time, attacks, guard) -> SimResult:
    """The result of a flight: the metrics of its first ``rows`` log rows, and the guard's
    events (when there was one)."""
    res = evaluate(cfg, t_log[:rows], {k: v[:rows] for k, v in log.items()}, impact_time, attacks)
    if guard is not None:
        res.first_detection_time = guard.first_detection_time()
        res.isolated = guard.isolated()
        res.isolation_time = guard.isolation_time()
        res.isolated_motor = guard.isolated_motor()
        res.recovery_active_from = guard.recovery_active_from()
    return res


def euler_of(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (..., 3) of Hamilton quaternions (..., 4)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def evaluate(cfg, t, log, impact_time, attacks) -> SimResult:
    n = log["p"].shape[1]
    q = log["q"]
    cos_tilt = 1 - 2 * (q[..., 1] ** 2 + q[..., 2] ** 2)
    perr = np.linalg.norm(log["p"] - log["ref"][..., REFERENCE.p], axis=-1)
    crash_time = np.full(n, np.nan)
    reason: List[Optional[str]] = [None] * n
    for i in range(n):
        cands = []
        tilt = np.flatnonzero(cos_tilt[:, i] < math.cos(CRASH_TILT))
        if tilt.size:
            cands.append((t[tilt[0]], "tilt past 90 deg"))
        fence = np.flatnonzero(perr[:, i] > GEOFENCE)
        if fence.size:
            cands.append((t[fence[0]], "left the 10 m geofence"))
        if np.isfinite(impact_time[i]):
            cands.append((impact_time[i], "ground contact faster than 1 m/s"))
        if cands:
            crash_time[i], reason[i] = min(cands)
    crashed = np.isfinite(crash_time)
    # Reference attitude: the thrust direction of the reference acceleration at the reference yaw.
    ref = log["ref"]
    thrust = ref[..., REFERENCE.a] - np.array([0.0, 0.0, GRAVITY])
    rr, rp, _ = attitude_from_thrust(thrust.reshape(-1, 3), ref[..., REFERENCE.yaw].reshape(-1))
    e = euler_of(q)
    att_err = np.sqrt((e[..., 0] - rr.reshape(e.shape[:2])) ** 2 + (e[..., 1] - rp.reshape(e.shape[:2])) ** 2)
    pe_rms = np.zeros(n)
    pe_max = np.zeros(n)
    ae_rms = np.zeros(n)
    for i in range(n):
        end = crash_time[i] if crashed[i] else np.inf
        sel = (t > SETTLE) & (t < end)
        if sel.any():
            pe_rms[i] = np.sqrt(np.mean(perr[sel, i] ** 2))
            pe_max[i] = perr[sel, i].max()
            ae_rms[i] = np.degrees(np.sqrt(np.mean(att_err[sel, i] ** 2)))
        else:
            pe_rms[i] = pe_max[i] = ae_rms[i] = np.nan
    return SimResult(cfg, t, log, crashed, crash_time, reason, pe_rms, pe_max, ae_rms, attacks)


__all__ = ["simulate", "SimConfig", "SimResult", "Gains", "euler_of"]
