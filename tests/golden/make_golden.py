"""Regenerate the golden vectors shared by the Rust and the Python tests.

    python3 tests/golden/make_golden.py

Values come from the float64 numpy reference (tests/reference_flight.py, written independently of the
Rust core) and from closed-form geometry, never from the core itself. Seeded: rerunning gives
the same files.
"""

import sys
from pathlib import Path

import numpy as np

from imuguard import VehicleParams

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent))
from reference_flight import derivative  # noqa: E402  (tests/reference_flight.py)
rng = np.random.default_rng(20261213)


def euler_thrust(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return -np.stack([cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr], axis=-1)


def attitude():
    n = 300
    roll = rng.uniform(-1.3, 1.3, n)
    pitch = rng.uniform(-1.3, 1.3, n)
    yaw = rng.uniform(-np.pi, np.pi, n)
    t = euler_thrust(roll, pitch, yaw) * rng.uniform(0.01, 50.0, (n, 1))
    rows = [np.r_[t[i], yaw[i], roll[i], pitch[i], 1.0] for i in range(n)]
    # Degenerate rows: invalid, outputs zero.
    for thrust in ([0, 0, 0], [0, 0, 1.0], [1.0, 0, 0], [0, 0, 1e-9], [0.3, -0.2, 0.5]):
        rows.append(np.r_[thrust, 0.4, 0.0, 0.0, 0.0])
    np.savetxt(HERE / "attitude.csv", np.array(rows), delimiter=",", fmt="%.9g",
               header="t_n,t_e,t_d,yaw,roll,pitch,valid", comments="")


def model():
    p = VehicleParams.example_125g().replace(linear_drag=0.01)
    n = 200
    rows = []
    for _ in range(n):
        x = np.r_[rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3), rng.uniform(-0.6, 0.6, 2),
                  rng.uniform(-np.pi, np.pi), rng.uniform(-2, 2, 3)]
        w = rng.uniform(0.3, 0.9, 4)
        dt = 1e-3
        x1 = x + dt * derivative(p, x, w)
        x1[8] = (x1[8] + np.pi) % (2 * np.pi) - np.pi
        rows.append(np.r_[x, w, x1])
    cols = [f"x{i}" for i in range(12)] + [f"w{i}" for i in range(4)] + [f"x1_{i}" for i in range(12)]
    np.savetxt(HERE / "model.csv", np.array(rows), delimiter=",", fmt="%.9g",
               header=",".join(cols), comments="")


if __name__ == "__main__":
    attitude()
    model()
