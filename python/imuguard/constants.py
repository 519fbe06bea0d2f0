"""Physical constants and names shared by every layer. SI units; world NED (z down)."""

from . import _core

#: Standard gravity (m/s^2); it acts along +z in NED.
GRAVITY = 9.80665
#: The sensors the guard can isolate, in the order of the Rust core's ``Sensor`` codes 1, 2, 3
#: (0: none); from Rust.
SENSORS = tuple(_core.SENSORS)

__all__ = ["GRAVITY", "SENSORS"]
