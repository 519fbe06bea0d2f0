"""The simulators a flight runs on, by name (``--engine``):

- ``builtin``: :func:`imuguard.sim.simulate`, our truth, sensors and cascade PD, batched over
  N vehicles;
- ``rotorpy``: :func:`imuguard.rotorpy.engine.simulate_rotorpy`, RotorPy's dynamics, sensors and
  SE(3) controller, one vehicle per call, flown as RotorPy ships it (no mass or inertia spread).

Both take a :class:`imuguard.sim.SimConfig` and ``monitor=`` and return a
:class:`imuguard.sim.SimResult` with the same summary keys.
"""

from __future__ import annotations

from typing import Callable, Optional

#: The engine names, the default first.
ENGINES = ("builtin", "rotorpy")


def load_vehicle(name):
    """:func:`imuguard.vehicles.load_preset` that also takes a RotorPy vehicle's name
    (``crazyflie``, ``hummingbird``: its shipped, calibrated vehicle file), so that a campaign
    can record a vehicle by name rather than by where the package is installed."""
    from ..rotorpy.vehicle import VEHICLES, shipped_file
    from ..vehicles import load_preset

    return load_preset(shipped_file(name) if isinstance(name, str) and name in VEHICLES else name)


def flight_function(name: str, preset) -> Optional[Callable]:
    """The flight function of engine ``name`` for vehicle ``preset`` (a
    :class:`imuguard.vehicles.Preset`): None for the built-in simulator (batched; call
    :func:`imuguard.sim.simulate`), or a function flying one vehicle per call. ``ValueError``
    for an unknown engine or a vehicle the engine cannot fly."""
    if name == "builtin":
        return None
    if name != "rotorpy":
        raise ValueError(f"unknown engine {name!r} (known: {', '.join(ENGINES)})")
    if "rotorpy_vehicle" not in preset.vehicle:
        raise ValueError(f"engine rotorpy needs a RotorPy vehicle file (imuguard vehicle from-rotorpy), "
                         f"not {preset.name!r}")
    from ..rotorpy.engine import simulate_rotorpy

    return simulate_rotorpy


__all__ = ["ENGINES", "flight_function", "load_vehicle"]
