"""imuguard: sensor-attack detection and IMU-free flight recovery for small drones.

Implements Tu, Fei, Eagon, Xu and Deng, "Flight Recovery of MAVs with Compromised IMU": an
SVSF estimator whose residuals expose an anomaly and whose chattering signals tell a
compromised IMU from a spoofed position sensor, and roll/pitch recovered from the thrust
vector (position acceleration minus gravity) and the compass heading.

The numerics run in a ``no_std`` Rust core (``imuguard._core``). Conventions: SI units,
world NED, body FRD, ZYX Euler angles (roll phi, pitch theta, yaw psi) with
``R = Rz(psi) Ry(theta) Rx(phi)`` mapping body to world; state order
``[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]``.
"""

from ._core import __version__
from .estimator import (
    CH_NAMES,
    DEVIATION_NAMES,
    MASK,
    STATE_NAMES,
    Svsf,
    ModelRefinement,
    SvsfConfig,
    refine_model,
    table1_masks,
)
from .attitude import (
    RecoveryConfig,
    accel_from_positions,
    attitude_from_thrust,
    euler_to_thrust,
    recover_attitude,
)
from .vehicles import VehicleParams, propagate

__all__ = [
    "__version__",
    "VehicleParams",
    "propagate",
    "Svsf",
    "SvsfConfig",
    "ModelRefinement",
    "refine_model",
    "table1_masks",
    "MASK",
    "STATE_NAMES",
    "CH_NAMES",
    "DEVIATION_NAMES",
    "RecoveryConfig",
    "attitude_from_thrust",
    "accel_from_positions",
    "recover_attitude",
    "euler_to_thrust",
]
