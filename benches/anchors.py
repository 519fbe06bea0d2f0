"""Anchors for the guard's cost: a filterpy EKF step of the same size, same run.

Run: python3 benches/anchors.py [--json]   (needs ``pip install filterpy``)

A 12-state, 12-measurement filterpy ``ExtendedKalmanFilter`` (``predict`` then ``update``
with ``H = I``, the SVSF's measurement model) stepped 20,000 times: the median time of a
step over five runs, against the guard's whole monitoring tick from Python
(``imuguard._core.Guard.run`` over recorded frames, per frame) on the same machine. The
criterion figure of the Rust tick (no Python) is ``cargo bench -p imuguard_benches``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np


def filterpy_step_us(steps: int = 20_000) -> float:
    from filterpy.kalman import ExtendedKalmanFilter

    n = 12
    ekf = ExtendedKalmanFilter(dim_x=n, dim_z=n)
    ekf.F = np.eye(n) + 1e-3 * np.eye(n, k=3)
    ekf.Q = 1e-6 * np.eye(n)
    ekf.R = 1e-4 * np.eye(n)
    z = np.zeros(n)
    hj = lambda x: np.eye(n)  # noqa: E731
    hx = lambda x: x  # noqa: E731
    out = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(steps):
            ekf.predict()
            ekf.update(z, hj, hx)
        out.append((time.perf_counter() - t) / steps * 1e6)
    return statistics.median(out)


def guard_frame_us(frames: int = 20_000) -> float:
    from imuguard.guard import GuardConfig, make_guard
    from imuguard.layout import FRAME, FRESH
    from imuguard.vehicles import load_preset

    p = load_preset("paper")
    k = np.arange(1, frames + 1)
    f = np.zeros((frames, FRAME.width))
    f[:, FRAME.t] = k * 1e-3
    f[:, FRAME.accel] = [0.0, 0.0, -9.81]
    f[:, FRAME.position] = [0.0, 0.0, -1.0]
    f[:, FRAME.position_time] = f[:, FRAME.t] - 0.025
    h = p.model_params().hover_command()
    f[:, FRAME.u_prev.start:FRAME.u_prev.start + 4] = h
    f[:, FRAME.fresh] = (FRESH.gyro | FRESH.accel | FRESH.attitude
                         + FRESH.heading * (k % 10 == 0) + FRESH.position * (k % 20 == 0))
    out = []
    for _ in range(5):
        g = make_guard([p.model_params()], GuardConfig.preset("default", p), 250.0)
        t = time.perf_counter()
        g.run(f)
        out.append((time.perf_counter() - t) / frames * 1e6)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description="The guard's cost beside a filterpy EKF step.")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    fig = {"filterpy_ekf12_step_us": round(filterpy_step_us(), 2), "guard_tick_from_python_us": round(guard_frame_us(), 3)}
    if not a.json:
        print(f"filterpy EKF, 12 states, predict + update: {fig['filterpy_ekf12_step_us']:8.2f} us per step")
        print(f"imuguard guard tick (Guard.run, per frame): {fig['guard_tick_from_python_us']:8.3f} us")
    print(json.dumps(fig))


if __name__ == "__main__":
    main()
