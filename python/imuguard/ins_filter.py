"""The INS step test's filter (``crates/imuguard_core/src/guard/ins.rs``), computed from the
sensor specification: the steady-state Kalman gain and innovation variance of the filter the
core runs per horizontal axis, one step per position fix.

States: position (m), velocity (m/s), an acceleration error (m/s^2: the accelerometer's bias
plus tilt times g) and its rate (m/s^3). The filter is driven by the accelerometer's specific
force rotated to NED; its process noise is the acceleration's white noise ``accel_noise``
(the accelerometer's density and the test's own attitude's slop), a random walk of the
acceleration error ``bias_walk`` and of its rate ``jerk_walk``; the fixes have white noise
``position_noise`` and arrive every ``fix_dt`` s.

The design values (``DESIGN``) are those of the design study (``scripts/ins_glr.py``,
docs/fdi.md "Slow attacks"): chosen there, not fitted per vehicle.
"""
from __future__ import annotations

from typing import Tuple

import numpy as np

#: The study's process noise: acceleration white noise (m/s^2/sqrt(Hz)), the acceleration
#: error's random walk (m/s^3/sqrt(Hz)) and its rate's (m/s^4/sqrt(Hz)).
DESIGN = {"accel_noise": 0.005, "bias_walk": 0.005, "jerk_walk": 0.01}


def transition(fix_dt: float) -> np.ndarray:
    """The filter's transition over one fix interval (the core's ``predict``)."""
    dt = float(fix_dt)
    return np.array([[1, dt, -dt * dt / 2, -dt ** 3 / 6], [0, 1, -dt, -dt * dt / 2], [0, 0, 1, dt], [0, 0, 0, 1]])


def ins_filter(position_noise: float, fix_dt: float, accel_noise: float = DESIGN["accel_noise"],
               bias_walk: float = DESIGN["bias_walk"], jerk_walk: float = DESIGN["jerk_walk"]
               ) -> Tuple[Tuple[float, float, float, float], float]:
    """``(gain, innovation_var)``: the steady-state Kalman gain (1, 1/s, 1/s^2, 1/s^3) and
    innovation variance (m^2) for fixes of white noise ``position_noise`` (m) every ``fix_dt``
    s, as :class:`imuguard.guard.DetectorConfig`'s ``ins_gain`` and ``ins_innovation_var``."""
    for name, v in (("position_noise", position_noise), ("fix_dt", fix_dt), ("accel_noise", accel_noise),
                    ("bias_walk", bias_walk), ("jerk_walk", jerk_walk)):
        if not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
            raise ValueError(f"{name} must be a positive finite number, got {v!r}")
    if fix_dt > 1.0:
        raise ValueError(f"fix_dt must be at most 1 s, got {fix_dt!r}")
    dt, sa = float(fix_dt), float(accel_noise)
    F = transition(dt)
    Q = np.diag([sa ** 2 * dt ** 3 / 3, sa ** 2 * dt, bias_walk ** 2 * dt, jerk_walk ** 2 * dt])
    Q[0, 1] = Q[1, 0] = sa ** 2 * dt ** 2 / 2
    P = np.eye(4)
    K = np.zeros(4)
    for _ in range(200_000):
        Pp = F @ P @ F.T + Q
        S = Pp[0, 0] + position_noise ** 2
        K_new = Pp[:, 0] / S
        P = Pp - np.outer(K_new, Pp[0])
        if np.allclose(K_new, K, rtol=1e-12, atol=0.0):
            break
        K = K_new
    return tuple(float(k) for k in K_new), float(S)


def signatures(gain, fix_dt: float, n: int) -> np.ndarray:
    """The innovations, shape (2, n), of a unit velocity step in the position (a ramp in the
    fixes) and of a unit acceleration step in the INS (a parabola) through the filter, from the
    step's onset: what each of the core's onset slots correlates with."""
    F, K = transition(fix_dt), np.asarray(gain, float)
    out = np.zeros((2, n))
    for h, meas in enumerate((lambda k: (k + 1) * fix_dt, lambda k: 0.5 * ((k + 1) * fix_dt) ** 2)):
        x = np.zeros(4)
        for k in range(n):
            x = F @ x
            out[h, k] = meas(k) - x[0]
            x = x + K * out[h, k]
    return out


def step_sigma(gain, innovation_var: float, fix_dt: float, onset_s: float) -> Tuple[float, float]:
    """The white-noise standard deviation of the two steps' least-squares sizes (m/s, m/s^2)
    over ``onset_s`` s from the onset: a GLR threshold ``T`` is a step of ``sqrt(T)`` times
    these."""
    sig = signatures(gain, fix_dt, int(round(onset_s / fix_dt)) + 1)
    return tuple(float(np.sqrt(innovation_var / (s @ s))) for s in sig)


__all__ = ["DESIGN", "ins_filter", "signatures", "step_sigma", "transition"]
