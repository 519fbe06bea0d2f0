"""The guard in closed loop on RotorPy (``imuguard simulate --engine rotorpy``), one vehicle.

Per 1 kHz tick:

1. RotorPy's own dynamics (``Multirotor._s_dot_fn``: rigid body, rotor aerodynamics, motor lag),
   integrated with a fixed-step RK4. RotorPy's ``step`` calls scipy's ``solve_ivp`` on every
   tick, 0.8x real time; this is the same derivative, integrated faster.
2. RotorPy's ``Imu`` every tick, and its ``MotionCapture`` at the vehicle file's position rate.
   They are converted to NED/FRD (:mod:`.frames`) and put on the sensor bus
   (:data:`imuguard.layout.BUS`).
3. The attacks on those readings (:mod:`imuguard.attacks`, the built-in engine's code).
4. The flight software's parts RotorPy lacks:
   - the motion capture's transport delay (the file's ``delay_s``);
   - the heading, taken from the motion capture's yaw;
   - the onboard attitude fusion from the (attacked) IMU: a complementary filter whose tilt
     is corrected towards the accelerometer's gravity direction and whose yaw towards the
     heading, output at the file's attitude rate.
5. The guard (``imuguard.guard.make_guard``), which knows only the vehicle file.
6. RotorPy's ``SE3Control`` with its own gains, unchanged. Position and velocity come from the
   delayed motion capture; attitude and rates come from the fusion and the gyro, or, once the
   guard has isolated the IMU, from its recovery.

The logs have the built-in engine's layout, and the metrics come from the same code
(:func:`imuguard.sim.runner.evaluate`), so the JSON keys are the same.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Optional

import numpy as np

from .. import _core
from ..attacks import AttackSet
from ..guard import make_guard
from ..layout import BUS, CONTROL, DIAG, FEEDBACK, FRAME, FRESH, RECORD, REFERENCE, first
from ..sim import blocks
from ..sim.runner import (CRASH_TILT, DT, GEOFENCE, SimConfig, SimResult, check_motor_faults, euler_of, finish,
                          new_log, per_vehicle_attacks, record_readings)
from ..sim.scenarios import reference
from ..sim.wind import Wind, parse_wind
from ..vehicles import Preset, load_preset
from . import frames
from .vehicle import quad_params

#: Complementary filter time constants of the attitude fusion: tilt towards the
#: accelerometer, yaw towards the heading, s.
FUSION_TAU_TILT = 0.5
FUSION_TAU_YAW = 1.0


def _rk4(mr, s: np.ndarray, cmd: np.ndarray, dt: float) -> np.ndarray:
    f = mr._s_dot_fn
    k1 = f(0.0, s, cmd)
    k2 = f(0.0, s + 0.5 * dt * k1, cmd)
    k3 = f(0.0, s + 0.5 * dt * k2, cmd)
    k4 = f(0.0, s + dt * k3, cmd)
    s = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    q = s[6:10]
    s[6:10] = q / np.linalg.norm(q)
    return s


def _quat_ned_of_euler(e) -> np.ndarray:
    """Hamilton scalar-first quaternion of ZYX Euler angles (roll, pitch, yaw)."""
    cr, sr = math.cos(e[0] / 2), math.sin(e[0] / 2)
    cp, sp = math.cos(e[1] / 2), math.sin(e[1] / 2)
    cy, sy = math.cos(e[2] / 2), math.sin(e[2] / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class _Fusion:
    """The onboard attitude estimate (ZYX Euler, NED/FRD) from gyro, accelerometer, heading."""

    def __init__(self) -> None:
        self.e = np.zeros(3)

    def step(self, gyro, accel, heading: Optional[float], dt: float) -> np.ndarray:
        r, p, _ = self.e
        # Euler rates of body rates (ZYX).
        cr, sr, cp, tp = math.cos(r), math.sin(r), max(math.cos(p), 1e-3), math.tan(p)
        de = np.array([gyro[0] + (gyro[1] * sr + gyro[2] * cr) * tp, gyro[1] * cr - gyro[2] * sr,
                       (gyro[1] * sr + gyro[2] * cr) / cp])
        self.e = self.e + dt * de
        a = -np.asarray(accel)  # FRD specific force at rest is -g along z: gravity direction is -a
        if np.isfinite(a).all() and 0.5 * 9.81 < np.linalg.norm(a) < 1.5 * 9.81:
            roll_a, pitch_a = math.atan2(a[1], a[2]), math.atan2(-a[0], math.hypot(a[1], a[2]))
            k = dt / FUSION_TAU_TILT
            self.e[0] += k * _wrap(roll_a - self.e[0])
            self.e[1] += k * _wrap(pitch_a - self.e[1])
        if heading is not None and math.isfinite(heading):
            self.e[2] += (dt / FUSION_TAU_YAW) * _wrap(heading - self.e[2])
        self.e[2] = _wrap(self.e[2])
        return self.e


def attitude_due(t: float, dt: float, rate: float) -> bool:
    """Whether the fused attitude is published at the tick of ``t`` (s): its ``rate`` (Hz)
    steps between ``t - dt`` and ``t``. The guard's ``AttitudeClock`` marks the same ticks
    fresh (the same expression; ``imuguard_py::guard::attitude_due``)."""
    return math.floor(t * rate + 1e-9) != math.floor((t - dt) * rate + 1e-9)


def _numbers(x) -> list:
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


def _compiled_settings(mr, ctrl, imu, mocap, order, pos_every: int, att_rate: float, delay: float) -> tuple:
    """The numbers of RotorPy's own objects (``Multirotor``, ``SE3Control``, ``Imu``,
    ``MotionCapture``) and the engine's, as ``_core.RotorpySim`` takes them. The state starts
    at ``mr.initial_state``."""
    vehicle = {"mass": mr.mass, "inertia": _numbers(mr.inertia), "inv_inertia": _numbers(mr.inv_inertia),
               "drag": _numbers(np.diag(mr.drag_matrix)), "rotor_geometry": _numbers(mr.rotor_geometry),
               "rotor_dir": _numbers(mr.rotor_dir), "k_eta": mr.k_eta, "k_m": mr.k_m, "k_d": mr.k_d,
               "k_z": mr.k_z, "k_h": mr.k_h, "k_flap": mr.k_flap, "tau_m": mr.tau_m,
               "rotor_speed_min": mr.rotor_speed_min, "rotor_speed_max": mr.rotor_speed_max, "g": mr.g}
    # (The engine integrates `_s_dot_fn` itself, as the compiled loop does: RotorPy's motor
    # noise, which only its `step` adds, is in neither.)
    if not mr.aero or mr._enable_ground:
        raise ValueError("the compiled RotorPy loop ports Multirotor with aero on and ground contact off")
    controller = {"mass": ctrl.mass, "inertia": _numbers(ctrl.inertia), "g": ctrl.g,
                  "kp_pos": _numbers(ctrl.kp_pos), "kd_pos": _numbers(ctrl.kd_pos), "kp_att": ctrl.kp_att,
                  "kd_att": ctrl.kd_att, "TM_to_f": _numbers(ctrl.TM_to_f), "k_eta": ctrl.k_eta}
    sensors = {k: _numbers(getattr(imu, k)) for k in ("R_BS", "p_BS", "gravity_vector", "accel_variance",
                                                       "gyro_variance", "accel_random_walk", "gyro_random_walk",
                                                       "accel_bias", "gyro_bias")}
    sensors["rate_scale"] = float(imu.rate_scale)
    fixes = {k: _numbers(np.broadcast_to(getattr(mocap, k), 3))
             for k in ("pos_density", "vel_density", "att_density", "rate_density")}
    fixes["rate_scale"] = float(mocap.rate_scale)
    engine = {"s0": _numbers(mr._pack_state(mr.initial_state)), "order": [int(i) for i in order],
              "pos_every": int(pos_every), "att_rate_hz": float(att_rate), "delay_s": float(delay), "dt": DT,
              "cos_crash_tilt": math.cos(CRASH_TILT), "geofence": GEOFENCE}
    return vehicle, controller, sensors, fixes, engine


def _fly_compiled(cfg: SimConfig, sim, guard, wind: Wind, ticks: int, rows: int, monitor, stop_at_crash: bool,
                  attacks) -> SimResult:
    """The flight on ``_core.RotorpySim``, a block of ticks per call: the reference, the
    wind and the sensors' normals (numpy's legacy global generator, RotorPy's) drawn per
    block in Python."""
    rec = np.zeros((rows, 1, RECORD.width))
    kb = blocks.block_ticks(1)
    steady = wind.step()[:1] if wind.steady else None
    written, diag = 0, None
    for k0 in range(0, ticks, kb):
        k = min(kb, ticks - k0)
        t = (np.arange(k0, k0 + k) + 1) * DT
        ref = np.ascontiguousarray(reference(cfg.scenario, t), dtype=float)
        w = steady if steady is not None else wind.block(k)[:, 0]
        z = np.random.standard_normal(sim.normals_needed(k0, k))
        if monitor is not None and guard is not None and (diag is None or diag.shape[0] != k):
            diag = np.zeros((k, 1, DIAG.width))
        ran, written, crashed = sim.run_block(k0, w, ref, z, rec, ticks, cfg.record_every, guard=guard,
                                              diag=diag if monitor is not None and guard is not None else None,
                                              stop_at_crash=stop_at_crash)
        if monitor is not None and guard is not None:
            blocks.feed(monitor, t[:ran], diag[:ran])
        if crashed:
            break
    log = blocks.log_of(rec, guard is not None)
    return finish(cfg, blocks.log_times(ticks, cfg.record_every, DT), log, written, np.array([sim.impact_time()]),
                  attacks, guard)


def _crashed(log, r: int, impact_time: float) -> bool:
    """Whether log row ``r`` trips a crash rule of :mod:`imuguard.sim.runner`."""
    q = log["q"][r, 0]
    off = np.linalg.norm(log["p"][r, 0] - log["ref"][r, 0, REFERENCE.p])
    return bool(1 - 2 * (q[1] ** 2 + q[2] ** 2) < math.cos(CRASH_TILT) or off > GEOFENCE or np.isfinite(impact_time))


def simulate_rotorpy(cfg: SimConfig, monitor=None, record_frames: Optional[list] = None,
                     stop_at_crash: bool = True, compiled: Optional[bool] = None) -> SimResult:
    """Fly one vehicle on RotorPy under ``cfg``. ``cfg.vehicle`` is its vehicle file (written
    by ``imuguard vehicle from-rotorpy``; its ``rotorpy_vehicle`` names RotorPy's vehicle, and
    it gives the sensor rates and the guard's model). ``monitor(t, diag)``, if given, sees the
    guard's diagnostics every tick (as :func:`imuguard.sim.simulate`'s). ``record_frames``, if a
    list, gets each tick's guard frame (a row of :data:`imuguard.layout.FRAME`): the flight
    recorded as firmware would see it, for ``Guard.run`` or the C library.

    ``stop_at_crash``: end the flight at the first log row where a crash rule trips. No
    metric reads the time after a crash (the built-in engine, batched, flies on), so the
    result is the same, except that the guard's events after the crash are not seen.

    ``compiled`` (default: unless ``record_frames`` is given): fly the ticks in blocks in
    Rust (``_core.RotorpySim``: RotorPy's dynamics, sensors and controller ported operation
    for operation, :mod:`quadsim::rotorpy`), hundreds of times faster than RotorPy's Python.
    Its numbers are read from RotorPy's own objects, and its sensor noise is drawn from the
    same generator in the same order, so the two paths fly the same flight (to rounding:
    ``tests/test_rotorpy_compiled.py``); the compiled attacks' seeded noise (``gyro-noise``,
    ``gps-glitch``) is the built-in block loop's. ``monitor`` then sees each block's ticks
    after the block (or its ``block(t, diag)`` gets them at once), as in
    :func:`imuguard.sim.simulate`. ``compiled=False``: RotorPy's own Python objects every
    tick (the reference)."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.sensors.external_mocap import MotionCapture
    from rotorpy.sensors.imu import Imu
    from rotorpy.vehicles.multirotor import Multirotor

    if cfg.n != 1:
        raise ValueError("the RotorPy engine flies one vehicle (n = 1)")
    if cfg.loop_rate != 1000.0:
        raise ValueError(f"loop_rate {cfg.loop_rate:g} Hz: the RotorPy engine ticks at 1 kHz (its sensors are "
                         "decimated by whole ticks); other loop rates need the built-in engine")
    preset = cfg.vehicle if isinstance(cfg.vehicle, Preset) else load_preset(cfg.vehicle)
    name = preset.vehicle.get("rotorpy_vehicle")
    if name is None:
        raise ValueError(f"vehicle {preset.name!r} is not a RotorPy vehicle (its file has no rotorpy_vehicle; "
                         "imuguard vehicle from-rotorpy writes one)")
    p = quad_params(str(name))
    order = frames.motor_order(p["rotor_pos"], p["rotor_directions"])
    w_max = float(p["rotor_speed_max"])
    np.random.seed(cfg.seed)  # RotorPy's sensors draw from numpy's global generator
    s0 = {"x": np.array([0.0, 0.0, 1.0]), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
          "w": np.zeros(3), "wind": np.zeros(3),
          "rotor_speeds": np.full(4, math.sqrt(p["mass"] * 9.81 / (4 * p["k_eta"])))}
    mr = Multirotor(p, initial_state=s0)
    ctrl = SE3Control(p)
    imu = Imu()
    sens = preset.sensors
    pos_rate, delay = float(sens["position"]["rate_hz"]), float(sens["position"]["delay_s"])
    mocap = MotionCapture(sampling_rate=pos_rate)
    att_rate = float(sens["attitude"]["rate_hz"])
    pos_every = max(1, int(round(1.0 / (pos_rate * DT))))
    attacks = per_vehicle_attacks(cfg.attacks, 1)
    aset = AttackSet(attacks, seed=cfg.seed)
    check_motor_faults(attacks, 4)
    if cfg.reallocate:
        raise ValueError("reallocate: the RotorPy engine flies RotorPy's own SE(3) controller, which does not take "
                         "the guard's motor estimate")
    healthy = np.ones((1, CONTROL.u.stop - CONTROL.u.start))
    rotor_of = np.argsort(order)  # RotorPy rotor r is PX4 motor rotor_of[r]
    wind = Wind(parse_wind(cfg.wind_model or "none"), 1, DT, np.random.default_rng(cfg.seed + 104729))
    guard = make_guard([preset.model_params()], cfg.guard, sens["attitude"]["rate_hz"]) if cfg.guard else None

    ticks = int(round(cfg.duration / DT))
    rows = (ticks + cfg.record_every - 1) // cfg.record_every
    if compiled is None:
        compiled = record_frames is None
    if compiled:
        if record_frames is not None:
            raise ValueError("record_frames: the compiled RotorPy loop does not record frames (compiled=False does)")
        settings = _compiled_settings(mr, ctrl, imu, mocap, order, pos_every, att_rate, delay)
        sim = _core.RotorpySim(*settings, aset.compiled()[0], cfg.seed)
        return _fly_compiled(cfg, sim, guard, wind, ticks, rows, monitor, stop_at_crash, attacks)
    log = new_log(rows, 1, guard is not None)
    bus = np.zeros((1, BUS.width))
    out = np.zeros((1, CONTROL.width))
    fb = np.zeros((1, FEEDBACK.width))
    dg = np.zeros((1, DIAG.width))
    fusion = _Fusion()
    s = Multirotor._pack_state(s0)
    cmd = s0["rotor_speeds"].copy()
    out[0, first(CONTROL.u, 4)] = frames.commands_from_speeds(cmd, order, w_max)
    pipe: deque = deque()  # (delivery time, measurement time, x_ned, v_ned, yaw)
    held = None  # the last delivered fix
    block = 10_000  # reference rows computed at a time (memory does not grow with the flight)
    t_log = np.zeros(rows)
    impact_time = np.full(1, np.nan)
    r = 0
    for k in range(ticks):
        t = (k + 1) * DT
        # 1. The truth, one tick (RotorPy's world, its wind in its frame).
        s[13:16] = frames.to_ned(wind.step()[0])
        # A motor fault acts in the world: the rotor's commanded speed scaled by sqrt(E), so its
        # thrust and torque (RotorPy: k w^2) settle at E of what the controller asked for.
        cmd_w = cmd * aset.apply("motors", t, healthy)[0, rotor_of] ** 0.5 if aset.groups["motors"] else cmd
        s = _rk4(mr, s, cmd_w, DT)
        st = Multirotor._unpack_state(s)
        acc = mr.statedot(st, {"cmd_motor_speeds": cmd_w}, DT)
        # 2. RotorPy's sensors, converted.
        m = imu.measurement(st, acc, with_noise=True)
        bus[0, BUS.gyro] = frames.to_frd(m["gyro"])
        bus[0, BUS.accel] = frames.to_frd(m["accel"])
        bus[0, BUS.heading_fresh] = 0.0
        bus[0, BUS.position_fresh] = 0.0
        if k % pos_every == 0:
            mc = mocap.measurement(st, with_noise=True)
            yaw = float(euler_of(frames.quat_to_ned(mc["q"]))[2])
            pipe.append((t + delay, t, frames.to_ned(mc["x"]), frames.to_ned(mc["v"]), yaw))
        while pipe and pipe[0][0] <= t + 1e-9:
            held = pipe.popleft()
            bus[0, BUS.position] = held[2]
            bus[0, BUS.position_time] = held[1]
            bus[0, BUS.heading] = held[4]
            bus[0, BUS.position_fresh] = 1.0
            bus[0, BUS.heading_fresh] = 1.0
        bus[0, BUS.time] = t
        # 3. The attacks.
        for ch, col in (("gyro", BUS.gyro), ("accel", BUS.accel)):
            if aset.groups[ch]:
                bus[:, col] = aset.apply(ch, t, bus[:, col])
        if aset.groups["heading"] and bus[0, BUS.heading_fresh]:
            bus[:, BUS.heading] = aset.apply("heading", t, bus[:, BUS.heading])
        if aset.groups["position"] and bus[0, BUS.position_fresh]:
            bus[:, BUS.position] = aset.apply("position", t, bus[:, BUS.position])
        # 4. The onboard fusion, published at its rate.
        e = fusion.step(bus[0, BUS.gyro], bus[0, BUS.accel],
                        bus[0, BUS.heading] if bus[0, BUS.heading_fresh] else None, DT)
        published = attitude_due(t, DT, att_rate)
        if published:
            out[0, CONTROL.fused] = e
        if record_frames is not None:
            fr = np.zeros(FRAME.width)
            fr[FRAME.t] = t
            fr[FRAME.gyro], fr[FRAME.accel] = bus[0, BUS.gyro], bus[0, BUS.accel]
            fr[FRAME.attitude] = out[0, CONTROL.fused]
            fr[FRAME.heading] = bus[0, BUS.heading]
            fr[FRAME.position], fr[FRAME.position_time] = bus[0, BUS.position], bus[0, BUS.position_time]
            fr[FRAME.u_prev] = out[0, CONTROL.u]
            fr[FRAME.fresh] = (FRESH.gyro | FRESH.accel | (FRESH.attitude if published else 0)
                               | (FRESH.heading if bus[0, BUS.heading_fresh] else 0)
                               | (FRESH.position if bus[0, BUS.position_fresh] else 0))
            record_frames.append(fr)
        # 5. The guard.
        att, rates = out[0, CONTROL.fused].copy(), bus[0, BUS.gyro].copy()
        if guard is not None:
            guard.step(t, bus, out, fb, dg)
            if monitor is not None:
                monitor(t, dg)
            if fb[0, FEEDBACK.use] > 0:
                att, rates = fb[0, FEEDBACK.attitude].copy(), fb[0, FEEDBACK.rates].copy()
        # 6. RotorPy's controller on what the flight software knows.
        if k % block == 0:
            ref_block = reference(cfg.scenario, (np.arange(k, min(k + block, ticks)) + 1) * DT)
        ref = ref_block[k % block]
        # The delivered fix as the flight software reads it: attacked, held between fixes.
        x_est = bus[0, BUS.position] if held is not None else np.array([0.0, 0.0, -1.0])
        v_est = held[3] if held is not None else np.zeros(3)
        state_est = {"x": frames.to_ned(x_est), "v": frames.to_ned(v_est),
                     "q": frames.quat_from_ned(_quat_ned_of_euler(att)), "w": frames.to_frd(rates)}
        flat = {"x": frames.to_ned(ref[REFERENCE.p]), "x_dot": frames.to_ned(ref[REFERENCE.v]),
                "x_ddot": frames.to_ned(ref[REFERENCE.a]), "x_dddot": np.zeros(3), "x_ddddot": np.zeros(3),
                "yaw": -float(ref[REFERENCE.yaw]), "yaw_dot": 0.0}
        cmd = np.clip(ctrl.update(t, state_est, flat)["cmd_motor_speeds"], p["rotor_speed_min"], w_max)
        out[0, first(CONTROL.u, 4)] = frames.commands_from_speeds(cmd, order, w_max)
        if st["x"][2] < 0 and not np.isfinite(impact_time[0]):
            impact_time[0] = t
        if (k + 1) % cfg.record_every == 0 or k == ticks - 1:
            if r < rows:
                t_log[r] = t
                log["p"][r, 0] = frames.to_ned(st["x"])
                log["q"][r, 0] = frames.quat_to_ned(st["q"])
                log["omega"][r, 0] = frames.to_frd(st["w"])
                record_readings(log, r, bus, out, ref, dg if guard is not None else None, fb)
                r += 1
                if stop_at_crash and _crashed(log, r - 1, impact_time[0]):
                    break
    return finish(cfg, t_log, log, r, impact_time, attacks, guard)


__all__ = ["simulate_rotorpy", "FUSION_TAU_TILT", "FUSION_TAU_YAW"]
