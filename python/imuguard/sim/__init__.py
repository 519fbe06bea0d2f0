"""The quadrotor flight simulator: truth physics, the paper's sensor suite, the cascade PD
controller and the attack library, batched over N vehicles.

Data flow per tick: ``physics`` (truth RK4 + sensor sampling) -> attacks on the readings ->
the guard, if any -> ``control`` (attitude fusion + position filter + cascade PD). A block of
ticks of all of it runs in one Rust call (:mod:`imuguard.sim.blocks`, GIL released); with an
``override`` hook or a landing, tick by tick from Python (:mod:`imuguard.sim.runner`).
Units: SI, NED/FRD, rad; quaternions Hamilton scalar-first.
"""

from .calibration import CalibrationResult, calibrate_detector, write_preset
from .runner import Gains, SimConfig, SimResult, simulate
from .scenarios import SCENARIOS, reference

__all__ = ["simulate", "SimConfig", "SimResult", "Gains", "SCENARIOS", "reference", "calibrate_detector",
           "CalibrationResult", "write_preset"]
