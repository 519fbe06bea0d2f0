"""Reference trajectories: ``hover`` (1 m above the start), ``waypoints`` (a 1 m square at
1 m, 4 s a side, smoothed), ``figure8`` (a 1.5 m x 0.75 m figure eight in 8 s at 1 m).

``reference(name, t, p0)`` returns an array (len(t), ``REFERENCE.width``) in the layout
:data:`imuguard.layout.REFERENCE`: position ``p``, velocity ``v``, acceleration ``a`` (NED)
and ``yaw`` (rad), relative to the start ``p0`` (NED).
"""

from __future__ import annotations

import numpy as np

from ..layout import REFERENCE

SCENARIOS = ("hover", "waypoints", "figure8")


def _smoothstep(s):
    """Quintic 0->1 with zero first and second derivatives at both ends; (value, d, dd)."""
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4, 60 * s - 180 * s**2 + 120 * s**3


def reference(name: str, t: np.ndarray, p0=(0.0, 0.0, 0.0)) -> np.ndarray:
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r} (known: {', '.join(SCENARIOS)})")
    t = np.asarray(t, dtype=np.float64)
    out = np.zeros((t.size, REFERENCE.width))
    p, v, a = out[:, REFERENCE.p], out[:, REFERENCE.v], out[:, REFERENCE.a]  # views
    p[:, 2] = -1.0
    if name == "waypoints":
        corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float)
        leg = 4.0
        k = np.minimum((t // leg).astype(int), len(corners) - 2)
        s = np.where(t >= leg * (len(corners) - 1), 1.0, (t - k * leg) / leg)
        sv, dv, ddv = _smoothstep(s)
        c0, c1 = corners[k], corners[k + 1]
        p[:, 0:2] = c0 + (c1 - c0) * sv[:, None]
        v[:, 0:2] = (c1 - c0) * (dv / leg)[:, None]
        a[:, 0:2] = (c1 - c0) * (ddv / leg**2)[:, None]
    elif name == "figure8":
        w = 2 * np.pi / 8.0
        # Ramp the amplitude in over the first period so the start is at rest.
        r, dr, ddr = _smoothstep(t / 8.0)
        x, dx, ddx = 0.75 * np.sin(w * t), 0.75 * w * np.cos(w * t), -0.75 * w**2 * np.sin(w * t)
        y, dy, ddy = 0.375 * np.sin(2 * w * t), 0.75 * w * np.cos(2 * w * t), -1.5 * w**2 * np.sin(2 * w * t)
        dr, ddr = dr / 8.0, ddr / 64.0
        p[:, 0] = r * x
        p[:, 1] = r * y
        v[:, 0] = dr * x + r * dx
        v[:, 1] = dr * y + r * dy
        a[:, 0] = ddr * x + 2 * dr * dx + r * ddx
        a[:, 1] = ddr * y + 2 * dr * dy + r * ddy
    p += np.asarray(p0, dtype=np.float64)
    return out
