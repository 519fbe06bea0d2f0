"""The package's batch helpers against the same formulas in vectorised NumPy, same run.

Run: python3 benches/helpers.py [--rows N] [--json]

For each helper (``imuguard.attitude_from_thrust``, ``accel_from_positions``,
``recover_attitude``) on N rows (default 1,000,000) of a manoeuvring flight's samples: the
median wall time of five calls, the NumPy form's, their ratio (target: at least 3), and the
largest difference between the two answers (the helpers compute in f32, NumPy in f64). The
NumPy forms are written here, operation for operation the Rust's: the attitude of the thrust
direction with the same validity rules; the fixed-lag quadratic fit over a sliding window
(``numpy.lib.stride_tricks.sliding_window_view``), normalised time, the same normal
equations solved by cofactors.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from imuguard import RecoveryConfig, accel_from_positions, attitude_from_thrust, recover_attitude
from imuguard.constants import GRAVITY

COS_MAX_TILT = np.cos(np.radians(89.0))


def np_attitude(thrust: np.ndarray, yaw: np.ndarray):
    """Roll, pitch, valid of thrust directions (NED) at ``yaw``, as attitude_recover does."""
    m = np.abs(thrust).max(axis=1)
    ok = np.isfinite(thrust).all(axis=1) & np.isfinite(yaw) & (m > 0)
    u = thrust / np.where(m > 0, m, 1.0)[:, None]
    nu2 = (u * u).sum(axis=1)
    d1, d2, d3 = -u[:, 0], -u[:, 1], -u[:, 2]
    ok &= (d3 > 0) & (d3 * d3 > COS_MAX_TILT**2 * nu2)
    s, c = np.sin(yaw), np.cos(yaw)
    e1 = c * d1 + s * d2
    e2 = -s * d1 + c * d2
    roll = np.where(ok, np.arctan2(-e2, np.sqrt(e1 * e1 + d3 * d3)), 0.0)
    pitch = np.where(ok, np.arctan2(e1, d3), 0.0)
    return roll, pitch, ok


def np_accel(t: np.ndarray, p: np.ndarray, window: int):
    """The window's quadratic fit per sample (rows before the first full window invalid):
    acceleration (N, 3), velocity (N, 3), valid (N,)."""
    n = t.size
    acc = np.zeros((n, 3))
    vel = np.zeros((n, 3))
    valid = np.zeros(n, bool)
    tw = np.lib.stride_tricks.sliding_window_view(t, window)  # (N - W + 1, W), oldest first
    pw = np.lib.stride_tricks.sliding_window_view(p, window, axis=0)  # (N - W + 1, 3, W)
    span = tw[:, -1] - tw[:, 0]
    t_ref = tw.mean(axis=1)
    s = (tw - t_ref[:, None]) / span[:, None]
    y = pw - pw[:, :, -1:]
    s1, s2 = s.sum(1), (s * s).sum(1)
    s3, s4 = (s**3).sum(1), (s**4).sum(1)
    s0 = float(window)
    b0 = y.sum(2)
    b1 = (y * s[:, None, :]).sum(2)
    b2 = (y * (s * s)[:, None, :]).sum(2)
    a01 = s2 * s3 - s1 * s4
    a02 = s1 * s3 - s2 * s2
    a11 = s0 * s4 - s2 * s2
    a12 = s1 * s2 - s0 * s3
    a22 = s0 * s2 - s1 * s1
    a00 = s2 * s4 - s3 * s3
    det = s0 * a00 + s1 * a01 + s2 * a02
    c1 = a01[:, None] * b0 + a11[:, None] * b1 + a12[:, None] * b2
    c2 = a02[:, None] * b0 + a12[:, None] * b1 + a22[:, None] * b2
    acc[window - 1:] = 2 * c2 / (det * span * span)[:, None]
    vel[window - 1:] = c1 / (det * span)[:, None]
    valid[window - 1:] = det > 0
    return acc, vel, valid


def np_recover(t, p, yaw, window: int):
    """Roll, pitch, valid from positions and heading: the fit, then the attitude of a - g."""
    acc, _, ok = np_accel(t, p, window)
    roll, pitch, ok2 = np_attitude(acc - np.array([0.0, 0.0, GRAVITY]), yaw)
    return roll, pitch, ok & ok2


def flight(n: int, seed: int = 0):
    """N samples of a manoeuvring vehicle at 50 Hz: times, positions (mm noise), headings and
    thrust directions (with some invalid rows)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.02
    p = np.stack([np.sin(0.3 * t), np.cos(0.2 * t), -1.0 - 0.1 * np.sin(0.5 * t)], axis=1)
    p += 1e-3 * rng.standard_normal(p.shape)
    yaw = np.angle(np.exp(1j * 0.05 * t))
    thrust = np.stack([0.3 * rng.standard_normal(n), 0.3 * rng.standard_normal(n), -1 - 0.1 * rng.random(n)], 1)
    thrust[::97] = [0.0, 0.0, 1.0]  # pointing down: invalid
    return t, p, yaw, thrust


def timed(f, *args, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f(*args)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--json", action="store_true", help="print one JSON line only")
    a = ap.parse_args()
    t, p, yaw, thrust = flight(a.rows)
    w = RecoveryConfig().window
    rows = []
    # attitude_from_thrust
    r, pi, v = attitude_from_thrust(thrust, yaw)
    nr, npi, nv = np_attitude(thrust, yaw)
    rows.append(("attitude_from_thrust", timed(attitude_from_thrust, thrust, yaw), timed(np_attitude, thrust, yaw),
                 int((v != nv).sum()), float(np.abs(np.where(v & nv, r - nr, 0)).max())))
    # accel_from_positions
    d = accel_from_positions(t, p)
    na, _, nv = np_accel(t, p, w)
    both = d["valid"] & nv
    rows.append(("accel_from_positions", timed(accel_from_positions, t, p), timed(np_accel, t, p, w),
                 int((d["valid"] != nv).sum()), float(np.abs(d["accel"][both] - na[both]).max())))
    # recover_attitude
    d = recover_attitude(t, p, yaw)
    nr, npi, nv = np_recover(t, p, yaw, w)
    both = d["valid"] & nv
    rows.append(("recover_attitude", timed(recover_attitude, t, p, yaw), timed(np_recover, t, p, yaw, w),
                 int((d["valid"] != nv).sum()), float(np.abs(d["roll"][both] - nr[both]).max())))
    out = {name: {"s": round(ours, 4), "numpy_s": round(ref, 4), "speedup": round(ref / ours, 2),
                  "valid_disagree": bad, "max_abs_diff": diff} for name, ours, ref, bad, diff in rows}
    if not a.json:
        print(f"{a.rows:,} rows, median of 5 (target: at least 3x NumPy)")
        for name, ours, ref, bad, diff in rows:
            print(f"  {name:22s} {ours * 1e3:8.1f} ms   numpy {ref * 1e3:8.1f} ms   {ref / ours:5.1f}x   "
                  f"valid differs in {bad} rows, max |diff| {diff:.1e}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
