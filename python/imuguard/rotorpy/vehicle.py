"""A RotorPy vehicle as an imuguard vehicle file (the preset layout of
``imuguard/vehicles/presets``), every field with its unit and where it comes from.

``imuguard vehicle from-rotorpy NAME --out FILE.toml``. The mapping (RotorPy parameter ->
ours, docs/conventions.md for our model):

- mass, ``Ixx``/``Iyy``/``Izz`` -> ``mass``, ``jx``/``jy``/``jz`` (a rotation by pi about x keeps
  a diagonal inertia; the products of inertia must be zero);
- rotor positions -> ``arm_length`` (hub distance from the centre) and ``layout = "x"``, the
  rotor order and spins checked against PX4's quad X (:func:`.frames.motor_order`);
- our command is ``u = w / w_max`` (``rotor_speed_max``), so ``thrust_coeff = k_eta w_max^2``
  and ``drag_torque_coeff = k_m w_max^2``; ``tau_m`` -> ``motor_time_constant`` (RotorPy's
  rotor speed and our normalised rotor state follow the same first-order lag);
- rotor drag ``k_d`` (the H force, ``-w k_d v`` per rotor) is linear in the airspeed at a
  given rotor speed: at hover it is ``linear_drag = 4 k_d w_hover``; the induced inflow
  ``k_z``, translational lift ``k_h``, blade flapping ``k_flap`` and parasitic drag ``c_D``
  have no counterpart in our model and are written as comments with their values;
- the sensor tables are RotorPy's ``Imu`` and ``MotionCapture`` defaults where RotorPy has a
  sensor, and the flight software's parts RotorPy lacks (the attitude fusion rate, the
  motion capture's transport delay, the heading taken from the motion capture's yaw) as
  ours, marked so.

Units: SI; RotorPy's own units are converted where stated.
"""

from __future__ import annotations

import importlib
import math
from typing import Dict, List, Tuple

import numpy as np

from ..constants import GRAVITY
from .frames import motor_order

#: RotorPy's quad-X vehicles (``rotorpy.vehicles.<name>_params``).
VEHICLES = ("crazyflie", "hummingbird")

#: RotorPy's gravity (``Multirotor.weight = [0, 0, -m g]``), m/s^2.
ROTORPY_GRAVITY = 9.81

#: The Imu and MotionCapture defaults of RotorPy 3.0.0 (rotorpy.sensors.imu.Imu,
#: rotorpy.sensors.external_mocap.MotionCapture): RotorPy draws its white noise with the
#: "density" as the normal's scale, times sqrt(sampling_rate / 2); the Imu's default
#: sampling_rate is 500 Hz, whatever rate it is called at.
_ROTORPY_IMU = {"gyro_noise_density": 0.01**2, "accel_noise_density": 0.038**2, "sampling_rate": 500.0}
#: The engine samples the Imu every tick (1 kHz).
_TICK_HZ = 1000.0
_ROTORPY_MOCAP = {"pos_noise_density": 0.0005, "att_noise_density": 0.0005}


def quad_params(name: str) -> dict:
    """The parameters of RotorPy vehicle ``name`` (``rotorpy.vehicles.<name>_params``)."""
    if name not in VEHICLES:
        raise ValueError(f"unknown RotorPy vehicle {name!r} (known: {', '.join(VEHICLES)})")
    try:
        mod = importlib.import_module(f"rotorpy.vehicles.{name}_params")
    except ImportError:
        raise RuntimeError('RotorPy is not installed: pip install "imuguard[rotorpy]"') from None
    return dict(mod.quad_params)


def vehicle_fields(p: dict) -> Tuple[Dict[str, object], List[str]]:
    """Our ``[vehicle]`` fields from RotorPy parameters ``p``, and the comment lines for what
    has no counterpart. Raises ``ValueError`` for a vehicle our model cannot describe."""
    for k in ("Ixy", "Ixz", "Iyz"):
        if float(p.get(k, 0.0)) != 0.0:
            raise ValueError(f"RotorPy parameter {k} = {p[k]}: our model has a diagonal inertia")
    order = motor_order(p["rotor_pos"], p["rotor_directions"])
    arms = [float(np.hypot(r[0], r[1])) for r in p["rotor_pos"].values()]
    if max(arms) - min(arms) > 1e-6 * max(arms):
        raise ValueError(f"the rotors are not at one distance from the centre: {arms}")
    if any(abs(float(r[2])) > 1e-9 for r in p["rotor_pos"].values()):
        raise ValueError("the rotors are not in the centre of mass's plane")
    w_max = float(p["rotor_speed_max"])
    c_l = float(p["k_eta"]) * w_max**2
    mass = float(p["mass"])
    w_hover = math.sqrt(mass * ROTORPY_GRAVITY / (4 * float(p["k_eta"])))
    jx, jy, jz = float(p["Ixx"]), float(p["Iyy"]), float(p["Izz"])
    notes = []
    if jz > jx + jy:
        # No rigid body has Izz > Ixx + Iyy; our model rejects it. The guard's model takes the
        # bound (the truth keeps RotorPy's value: a model mismatch of (jz - bound) / jz).
        notes.append(f"Izz = {jz!r} exceeds Ixx + Iyy = {jx + jy!r} (not a rigid body): jz is set to Ixx + Iyy "
                     f"for the guard's model, {100 * (jz - jx - jy) / jz:.1f} % below RotorPy's")
        jz = jx + jy
    fields: Dict[str, object] = {
        "mass": mass,
        "jx": jx,
        "jy": jy,
        "jz": jz,
        "arm_length": arms[0],
        "layout": "x",
        "max_rotor_speed": w_max,
        "thrust_coeff": c_l,
        "drag_torque_coeff": float(p["k_m"]) * w_max**2,
        "motor_time_constant": float(p["tau_m"]),
        "linear_drag": 4.0 * float(p.get("k_d", 0.0)) * w_hover,
        "rotational_drag": 0.0,
        "hover_command": w_hover / w_max,
        "rotorpy_rotor_order": [i + 1 for i in order],
    }
    dropped = [f"{k} = {p[k]!r}" for k in ("k_z", "k_h", "k_flap", "c_Dx", "c_Dy", "c_Dz", "rotor_speed_min",
                                           "motor_noise_std") if k in p and float(p[k]) != 0.0]
    return fields, notes + dropped


def _num(v: float) -> str:
    """Nine significant digits (a float's binary noise dropped), always with a point or an exponent."""
    t = f"{float(v):.9g}"
    return t if any(c in t for c in ".en") else t + ".0"


def vehicle_toml(name: str) -> str:
    """The vehicle file of RotorPy vehicle ``name``, as text."""
    p = quad_params(name)
    f, dropped = vehicle_fields(p)
    src = f"rotorpy.vehicles.{name}_params (RotorPy 3.0.0)"
    w_max = f["max_rotor_speed"]
    pos_rate, att_rate = 50.0, 400.0
    # Our density convention: per-sample sigma = density * sqrt(rate). RotorPy's per-sample
    # sigma is its scale * sqrt(500 / 2), sampled here at 1 kHz.
    imu_scale = math.sqrt(_ROTORPY_IMU["sampling_rate"] / 2) / math.sqrt(_TICK_HZ)
    gyro_nd = _ROTORPY_IMU["gyro_noise_density"] * imu_scale
    accel_nd = _ROTORPY_IMU["accel_noise_density"] * imu_scale
    # RotorPy's white noise per sample: density * sqrt(rate / 2).
    pos_sigma = _ROTORPY_MOCAP["pos_noise_density"] * math.sqrt(pos_rate / 2)
    yaw_sigma = _ROTORPY_MOCAP["att_noise_density"] * math.sqrt(pos_rate / 2)
    lines = [
        f"# Vehicle file: RotorPy's `{name}`, written by `imuguard vehicle from-rotorpy {name}` from",
        f"# {src}. Units SI, body FRD, world NED (docs/conventions.md). Motor command u = w / w_max",
        "# in [0, 1], PX4 quad-X order; thrust = thrust_coeff u^2, reaction torque = drag_torque_coeff u^2.",
        "#",
        "# Where our model differs from RotorPy's (the differences act on the truth, not on the guard's",
        "# model):",
        *[f"#   {d}" for d in (dropped or ["(none)"])],
        "",
        "[vehicle]",
        f'name = "rotorpy-{name}"',
        f'rotorpy_vehicle = "{name}"  # -; the RotorPy vehicle the truth is (imuguard simulate --engine rotorpy)',
        f'description = "RotorPy {name} (quad X) with RotorPy\'s Imu and MotionCapture; imported by imuguard vehicle from-rotorpy."',
        f"mass = {_num(f['mass'])}  # kg; {src} mass",
        f"jx = {_num(f['jx'])}  # kg m^2; Ixx",
        f"jy = {_num(f['jy'])}  # kg m^2; Iyy (a rotation by pi about x keeps the diagonal)",
        f"jz = {_num(f['jz'])}  # kg m^2; Izz" + ("" if f["jz"] == p["Izz"] else f" {p['Izz']!r} bounded by Ixx + Iyy (see above)"),
        f"arm_length = {_num(f['arm_length'])}  # m; |rotor_pos| in the x-y plane",
        f'layout = "x"  # -; rotors r{f["rotorpy_rotor_order"]} are PX4 motors 1-4 (positions and spins checked)',
        f"max_rotor_speed = {_num(w_max)}  # rad/s; rotor_speed_max (u = w / w_max)",
        f"thrust_coeff = {_num(f['thrust_coeff'])}  # N; k_eta {p['k_eta']!r} N/(rad/s)^2 * w_max^2",
        f"drag_torque_coeff = {_num(f['drag_torque_coeff'])}  # N m; k_m {p['k_m']!r} N m/(rad/s)^2 * w_max^2",
        f"motor_time_constant = {_num(f['motor_time_constant'])}  # s; tau_m",
        f"linear_drag = {_num(f['linear_drag'])}  # N s/m; rotor drag k_d {p.get('k_d', 0.0)!r} N/(m/s)/(rad/s) "
        f"linearised at hover: 4 k_d w_hover",
        "rotational_drag = 0.0  # N m s/rad; none in RotorPy's model",
        f"hover_command = {f['hover_command']:.4f}  # 1; derived, sqrt(m g / (4 k_eta)) / w_max with RotorPy's g = 9.81",
        "",
        "[sensors.gyro]",
        "rate_hz = 1000.0  # Hz; the guard's tick (RotorPy's Imu is sampled once per tick)",
        f"noise_density = {_num(gyro_nd)}  # rad/s/sqrt(Hz); RotorPy Imu default: scale 1e-4 * sqrt(500 / 2) per "
        "sample at 1 kHz, / sqrt(1000 Hz)",
        "bias_initial_sigma = 0.0  # rad/s; RotorPy Imu default initial_bias 0",
        "bias_random_walk = 0.0  # rad/s^2/sqrt(Hz); RotorPy Imu default random_walk 0",
        "full_scale = 34.9066  # rad/s; RotorPy's Imu does not saturate: a typical MEMS +-2000 deg/s",
        "",
        "[sensors.accel]",
        "rate_hz = 1000.0  # Hz; the guard's tick",
        f"noise_density = {_num(accel_nd)}  # m/s^2/sqrt(Hz); RotorPy Imu default: scale 1.444e-3 * sqrt(500 / 2) "
        "per sample at 1 kHz, / sqrt(1000 Hz)",
        "bias_initial_sigma = 0.0  # m/s^2; RotorPy Imu default initial_bias 0",
        "bias_random_walk = 0.0  # m/s^3/sqrt(Hz); RotorPy Imu default random_walk 0",
        f"full_scale = {16 * GRAVITY:.3f}  # m/s^2; RotorPy's Imu does not saturate: a typical MEMS +-16 g",
        "calibrated_bias_sigma = 0.0  # m/s^2; RotorPy Imu default initial_bias 0",
        "",
        "[sensors.attitude]",
        f"rate_hz = {att_rate}  # Hz; ours: the flight software's attitude fusion (RotorPy has none), as the paper's Table I",
        "",
        "[sensors.heading]",
        f"rate_hz = {pos_rate}  # Hz; ours: the heading is the motion capture's yaw (RotorPy has no compass)",
        f"noise_sigma = {yaw_sigma:.6g}  # rad; RotorPy MotionCapture att_noise_density 0.0005 * sqrt(rate / 2)",
        "",
        "[sensors.position]",
        f"rate_hz = {pos_rate}  # Hz; ours, as the paper's VICON (RotorPy's MotionCapture takes any rate)",
        "delay_s = 0.025  # s; ours: the transport delay RotorPy lacks, the paper's (sec. V)",
        f"noise_sigma = {pos_sigma:.6g}  # m; RotorPy MotionCapture pos_noise_density 0.0005 * sqrt(rate / 2)",
        "",
    ]
    return "\n".join(lines)


def shipped_file(name: str) -> str:
    """The path of the vehicle file shipped for RotorPy vehicle ``name`` (in
    ``imuguard/rotorpy/vehicles/``, with its ``[detector]`` table calibrated on RotorPy)."""
    if name not in VEHICLES:
        raise ValueError(f"unknown RotorPy vehicle {name!r} (shipped: {', '.join(VEHICLES)})")
    from importlib import resources

    return str(resources.files("imuguard.rotorpy").joinpath("vehicles", f"{name}.toml"))


__all__ = ["VEHICLES", "ROTORPY_GRAVITY", "quad_params", "vehicle_fields", "vehicle_toml", "shipped_file"]
