"""The row layouts of the arrays Python and the compiled core exchange, named once.

They are defined in Rust (``crates/imuguard_py/src/layout.rs``) and read from
``imuguard._core.LAYOUTS``; nothing else spells out a column number. Each layout is a
namespace: a field one column wide is that column's index, a wider one a ``slice``;
``width`` is the number of columns and ``fields`` the ``(name, first column, width)`` table.

- :data:`BUS`: the simulator's sensor bus (gyro, accel, heading, position, ...), one row per
  vehicle per tick;
- :data:`CONTROL`: what the flight software sent (motor commands ``u``, 8 slots in PX4 order,
  those past the vehicle's rotor count 0; ``fused`` attitude);
- :data:`FEEDBACK`: attitude and rate feedback for the controller (``use``, ``attitude``,
  ``rates``);
- :data:`REFERENCE`: the reference trajectory (``p``, ``v``, ``a``, ``yaw``);
- :data:`FRAME`: one recorded guard frame (``Guard.run``);
- :data:`DIAG`: the guard's per-tick diagnostics;
- :data:`STATE`: the estimator's 12-state vector and its measurement ``z`` (``position``,
  ``velocity``, ``attitude`` ZYX Euler, ``rates``);
- :data:`TRUTH`: the simulator's truth state (``p``, ``v``, ``q`` Hamilton scalar-first body
  to world, ``omega``, ``rotors``);
- :data:`RECORD`: one logged tick of one vehicle in the simulator's block loop, the rows of
  the others side by side (``truth``, ``bus``, ``control``, ``reference``, ``diag``,
  ``feedback``);
- :data:`FRESH`: the bits of a frame's ``fresh`` column (``gyro``, ``accel``, ``attitude``,
  ``heading``, ``position``), which the ``faults`` and ``stale`` diagnostics share.

Units: SI, world NED, body FRD, times in s, flags 0/1.
"""

from __future__ import annotations

from types import SimpleNamespace

from . import _core


def _layout(fields) -> SimpleNamespace:
    ns = {name: at if n == 1 else slice(at, at + n) for name, at, n in fields}
    return SimpleNamespace(**ns, width=sum(n for _, _, n in fields), fields=tuple(fields))


BUS = _layout(_core.LAYOUTS["bus"])
CONTROL = _layout(_core.LAYOUTS["control"])
FEEDBACK = _layout(_core.LAYOUTS["feedback"])
REFERENCE = _layout(_core.LAYOUTS["reference"])
FRAME = _layout(_core.LAYOUTS["frame"])
DIAG = _layout(_core.LAYOUTS["diag"])
STATE = _layout(_core.LAYOUTS["state"])
TRUTH = _layout(_core.LAYOUTS["truth"])
RECORD = _layout(_core.LAYOUTS["record"])
FRESH = SimpleNamespace(**_core.FRESH)


def first(field: slice, n: int) -> slice:
    """The first ``n`` columns of a wide field (e.g. the motors of a vehicle with ``n``
    rotors: ``CONTROL.u``, ``FRAME.u_prev`` and ``TRUTH.rotors`` have 8 slots)."""
    if not 0 <= n <= field.stop - field.start:
        raise ValueError(f"n must be 0 to {field.stop - field.start}, got {n}")
    return slice(field.start, field.start + n)


__all__ = ["BUS", "CONTROL", "FEEDBACK", "REFERENCE", "FRAME", "DIAG", "STATE", "TRUTH", "RECORD", "FRESH", "first"]
