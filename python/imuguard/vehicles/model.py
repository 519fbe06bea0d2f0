"""Vehicle parameters and the discrete 12-state model.

Conventions (docs/conventions.md): SI units, world NED, body FRD, ZYX Euler angles,
state ``x = [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]``, motor commands ``u`` in
[0, 1] with motor thrust ``thrust_coeff * u**2``, PX4 motor order; every motor row has
:data:`MAX_ROTORS` columns, those past the vehicle's rotor count ignored (0 in outputs).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import _core
from ..constants import GRAVITY
from .._validate import finite_number, float_array

_UNITS = "unit"

#: Columns of every motor row (the core's compile-time maximum).
MAX_ROTORS = 8

#: Layout name -> rotor count (PX4 motor order; ``custom``: the ``rotors`` table's length).
LAYOUTS = {"x": 4, "+": 4, "hexa-x": 6, "hexa+": 6, "octo-x": 8, "octo+": 8, "custom": 0}


def _f(unit: str, doc: str, **kw):
    return field(metadata={_UNITS: unit, "doc": doc}, **kw)


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of a multirotor (every field carries its unit in ``metadata``).

    ``layout`` names a PX4 geometry (``x`` and ``+`` are the quadrotors; ``hexa-x``,
    ``hexa+``, ``octo-x``, ``octo+``) or ``custom``: then ``rotors`` lists each rotor as
    ``(x m, y m, spin, thrust_scale, torque_scale)`` in motor order (body FRD position; spin
    +1 counter-clockwise seen from above, -1 clockwise; coefficients relative to
    ``thrust_coeff`` and ``drag_torque_coeff``), as PX4's ``CA_ROTORn_*`` parameters do."""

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
    layout: str = _f("-", "motor layout (PX4 motor order): " + ", ".join(LAYOUTS), default="x")
    rotors: tuple = _f("m, m, -, -, -", "custom layout: (x, y, spin, thrust_scale, torque_scale) per rotor",
                       default=())

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name in ("layout", "rotors"):
                continue
            nonneg = f.name in ("motor_time_constant", "linear_drag", "rotational_drag")
            finite_number(f.name, getattr(self, f.name), positive=not nonneg, nonneg=nonneg)
        if self.layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}, got {self.layout!r}")
        rotors = tuple(tuple(float(v) for v in r) for r in self.rotors)
        if any(len(r) != 5 for r in rotors):
            raise ValueError("rotors: each rotor is (x, y, spin, thrust_scale, torque_scale)")
        if self.layout != "custom" and rotors:
            raise ValueError(f"rotors: only the 'custom' layout takes a table (layout is {self.layout!r})")
        object.__setattr__(self, "rotors", rotors)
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

    @property
    def rotor_count(self) -> int:
        """Number of rotors."""
        return len(self.rotors) if self.layout == "custom" else LAYOUTS[self.layout]

    def hover_command(self) -> float:
        """Motor command (all motors equal) that balances gravity."""
        return float(_core.hover_command(self))

    def units(self) -> dict:
        """Field name -> unit."""
        return {f.name: f.metadata[_UNITS] for f in dataclasses.fields(self)}


def motor_rows(name: str, u, count: int) -> np.ndarray:
    """``u`` (T, k) motor rows, k from ``count`` to :data:`MAX_ROTORS`, as (T, MAX_ROTORS)
    float64 (zeros appended)."""
    a = float_array(name, u, (None, None))
    if not count <= a.shape[1] <= MAX_ROTORS:
        raise ValueError(f"{name} must have {count} to {MAX_ROTORS} columns (one per motor), got {a.shape[1]}")
    if a.shape[1] < MAX_ROTORS:
        a = np.hstack([a, np.zeros((a.shape[0], MAX_ROTORS - a.shape[1]))])
    return a


def propagate(params: VehicleParams, x0, u, dt: float = 1e-3) -> np.ndarray:
    """Roll out the discrete model (forward Euler, motor lag) from ``x0`` (12,) under motor
    commands ``u`` (T, k), k from the rotor count to :data:`MAX_ROTORS` columns (PX4 order).
    Returns the state after each tick, shape (T, 12)."""
    if not isinstance(params, VehicleParams):
        raise TypeError(f"params must be a VehicleParams, got {type(params).__name__}")
    x0 = float_array("x0", x0, (12,))
    u = motor_rows("u", u, params.rotor_count)
    dt = finite_number("dt", dt, positive=True)
    return _core.propagate(params, dt, x0, u)
