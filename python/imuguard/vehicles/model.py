"""Vehicle parameters and the discrete 12-state model.

Conventions (docs/conventions.md): SI units, world NED, body FRD, ZYX Euler angles,
state ``x = [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]``, motor commands ``u`` in
[0, 1] with motor thrust ``thrust_coeff * u**2``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import _core
from ..constants import GRAVITY
from .._validate import finite_number, float_array

_UNITS = "unit"


def _f(unit: str, doc: str, **kw):
    return field(metadata={_UNITS: unit, "doc": doc}, **kw)


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of a quadrotor (every field carries its unit in ``metadata``)."""

    mass: float = _f("kg", "total mass m")
    jx: float = _f("kg m^2", "moment of inertia about body x (forward)")
    jy: float = _f("kg m^2", "moment of inertia about body y (right)")
    jz: float = _f("kg m^2", "moment of inertia about body z (down)")
    arm_length: float = _f("m", "motor to centre of mass distance d")
    thrust_coeff: float = _f("N", "C_L: one motor's thrust at command u = 1")
    drag_torque_coeff: float = _f("N m", "C_D: one motor's reaction torque at u = 1")
    motor_time_constant: float = _f("s", "first-order motor lag (0 = none)", default=0.02)
    linear_drag: float = _f("N s/m", "translational drag coefficient", default=0.0)
    rotational_drag: float = _f("N m s/rad", "rotational drag coefficient", default=0.0)
    gravity: float = _f("m/s^2", "gravitational acceleration (acts along +z NED)", default=GRAVITY)
    layout: str = _f("-", "motor layout: 'x' or '+' (PX4 motor order)", default="x")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "layout":
                continue
            nonneg = f.name in ("motor_time_constant", "linear_drag", "rotational_drag")
            finite_number(f.name, getattr(self, f.name), positive=not nonneg, nonneg=nonneg)
        if self.layout not in ("x", "+"):
            raise ValueError(f"layout must be 'x' or '+', got {self.layout!r}")
        # The core checks the rest (inertia triangle inequality) and names the field.
        _core.validate_params(self)

    @classmethod
    def example_125g(cls) -> "VehicleParams":
        """A 125 g, 100 mm-wheelbase quad X of the paper's class (representative values, not
        the paper's unpublished identification)."""
        return cls(
            mass=0.125,
            jx=7.7e-5,
            jy=7.7e-5,
            jz=1.3e-4,
            arm_length=0.05,
            thrust_coeff=0.6,
            drag_torque_coeff=0.006,
            motor_time_constant=0.02,
        )

    def replace(self, **changes) -> "VehicleParams":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def hover_command(self) -> float:
        """Motor command (all four equal) that balances gravity."""
        return float(_core.hover_command(self))

    def units(self) -> dict:
        """Field name -> unit."""
        return {f.name: f.metadata[_UNITS] for f in dataclasses.fields(self)}


def propagate(params: VehicleParams, x0, u, dt: float = 1e-3) -> np.ndarray:
    """Roll out the discrete model (forward Euler, motor lag) from ``x0`` (12,) under motor
    commands ``u`` (T, 4). Returns the state after each tick, shape (T, 12)."""
    if not isinstance(params, VehicleParams):
        raise TypeError(f"params must be a VehicleParams, got {type(params).__name__}")
    x0 = float_array("x0", x0, (12,))
    u = float_array("u", u, (None, 4))
    dt = finite_number("dt", dt, positive=True)
    return _core.propagate(params, dt, x0, u)
