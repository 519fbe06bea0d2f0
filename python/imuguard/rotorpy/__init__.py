"""RotorPy (PyPI ``rotorpy``, MIT, University of Pennsylvania) as a foreign world for the guard.

RotorPy has its own rigid-body dynamics and rotor aerodynamics, its own IMU and motion-capture
models, its own SE(3) controller and its own vehicles. Its frames are not ours; everything
crosses through :mod:`.frames`:

- world z up, body x forward / y left / z up (FLU), quaternions ``[x, y, z, w]``, rotor speeds
  in rad/s in RotorPy;
- world NED, body FRD, Hamilton scalar-first quaternions, normalised commands in the PX4
  quad-X order here.

:mod:`.vehicle` turns a RotorPy vehicle's parameters into a vehicle file of the preset layout
(``imuguard vehicle from-rotorpy``). Only :mod:`.vehicle` needs RotorPy installed
(``pip install "imuguard[rotorpy]"``); it imports it when called.
"""

from .frames import (
    commands_from_speeds,
    motor_order,
    quat_from_ned,
    quat_to_ned,
    speeds_from_commands,
    to_frd,
    to_ned,
)

__all__ = ["to_ned", "to_frd", "quat_to_ned", "quat_from_ned", "motor_order", "commands_from_speeds",
           "speeds_from_commands"]
