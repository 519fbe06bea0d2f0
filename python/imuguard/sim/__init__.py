"""The quadrotor flight simulator: truth physics, the paper's sensor suite, the cascade PD
controller and the attack library, batched over N vehicles.

Data flow per 1 kHz tick (one Rust call each for the batch, GIL released):
``physics`` (truth RK4 + sensor sampling) -> attacks on the readings (numpy,
:mod:`imuguard.attacks`) -> ``control`` (attitude fusion + position filter + cascade PD).
Units: SI, NED/FRD, rad; quaternions Hamilton scalar-first.
"""

from .calibration import CalibrationResult, calibrate_detector, write_preset
from .runner import Gains, SimConfig, SimResult, simulate
from .scenarios import SCENARIOS, reference

__all__ = ["simulate", "SimConfig", "SimResult", "Gains", "SCENARIOS", "reference", "calibrate_detector",
           "CalibrationResult", "write_preset"]
