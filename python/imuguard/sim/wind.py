"""Wind for the simulators: a spec string, and the wind it stands for, batched over vehicles.

``KIND:key=value,...`` (``imuguard simulate --wind``), world NED, m/s:

- ``none``: no wind;
- ``steady:x=,y=,z=``: a constant wind (keys default 0);
- ``gust:sigma=[,tau=1]``: the built-in engine's Gauss-Markov gusts, the same on every axis,
  standard deviation ``sigma`` m/s and time constant ``tau`` s;
- ``dryden:sigma=[,altitude=2,airspeed=1,x=,y=,z=]``: low-altitude Dryden turbulence
  (MIL-F-8785C), intensity ``sigma`` m/s on every axis, on top of the mean wind ``x, y, z``.
  Its length scales at ``altitude`` h (m; the formulas take feet) are ``L_w = h`` and
  ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``. The frozen-turbulence speed is ``airspeed``
  V (m/s; RotorPy's DrydenGust takes V = 1 and h = 2 too). The spectra, with ``T = L / V``:
  longitudinal (x) ``sigma sqrt(2 L / (pi V)) / (1 + T s)``; lateral (y) and vertical (z)
  ``sigma sqrt(L / (pi V)) (1 + sqrt(3) T s) / (1 + T s)^2``.

Each filter is discretised at the tick and driven by unit Gaussian noise. Its output gain
comes from the discrete system's stationary variance, so each axis has exactly ``sigma^2``
whatever the tick. Each filter starts from a draw of its stationary state, so the wind is
stationary from t = 0. This is our own code: RotorPy's Dryden classes import PyTorch.

The filters' ticks run compiled, a block of ticks per call (:meth:`Wind.block`,
``quadsim::wind``), with fixed operations. They used to run as numpy products every tick,
whose last bits depend on the OpenBLAS kernel the CPU selects and on the number of
vehicles; for one vehicle (the RotorPy engine) the compiled filter gives the bits those
products had on OpenBLAS's FMA kernels, those of this project's machines. (The set-up, the
stationary covariance and the first state's draw, is still numpy's linear algebra.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict

import numpy as np

from .. import _core
from .._validate import finite_number

KINDS = {
    "none": {},
    "steady": {"x": 0.0, "y": 0.0, "z": 0.0},
    "gust": {"sigma": None, "tau": 1.0},
    "dryden": {"sigma": None, "altitude": 2.0, "airspeed": 1.0, "x": 0.0, "y": 0.0, "z": 0.0},
}
_FT = 3.281  # ft per m


@dataclass(frozen=True)
class WindSpec:
    """A parsed wind spec (see the module docs)."""

    kind: str = "none"
    params: Dict[str, float] = field(default_factory=dict)

    @property
    def mean(self) -> np.ndarray:
        """The mean wind, NED m/s."""
        return np.array([self.params.get(k, 0.0) for k in "xyz"])


def parse_wind(text: str) -> WindSpec:
    """A wind spec from ``KIND:key=value,...``; ``ValueError`` naming what is wrong."""
    if not isinstance(text, str):
        raise TypeError(f"wind spec must be a string, got {type(text).__name__}")
    kind, _, rest = text.strip().partition(":")
    if kind not in KINDS:
        raise ValueError(f"unknown wind kind {kind!r} (known: {', '.join(KINDS)})")
    keys = KINDS[kind]
    params: Dict[str, float] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        k, eq, v = item.partition("=")
        if not eq:
            raise ValueError(f"wind {kind}: expected key=value, got {item!r}")
        if k not in keys:
            raise ValueError(f"wind {kind}: unknown key {k!r} (keys: {', '.join(keys) or 'none'})")
        try:
            params[k] = float(v)
        except ValueError:
            raise ValueError(f"wind {kind}: {k} is not a number: {v!r}") from None
        finite_number(f"wind {kind} {k}", params[k])
    for k, default in keys.items():
        if k not in params:
            if default is None:
                raise ValueError(f"wind {kind}: missing key {k!r}")
            params[k] = default
    for k in ("sigma", "tau", "altitude", "airspeed"):
        if k in params and not (params[k] > 0 or (k == "sigma" and params[k] == 0)):
            raise ValueError(f"wind {kind}: {k} must be > 0, got {params[k]!r}")
    return WindSpec(kind, params)


def dryden_scales(altitude: float):
    """Low-altitude Dryden length scales ``(L_u, L_v, L_w)`` (m) at ``altitude`` (m)."""
    h = altitude * _FT
    lu = h / (0.177 + 0.000823 * h) ** 1.2
    return lu / _FT, lu / _FT, h / _FT


def _discrete(kind: str, t: float, dt: float):
    """``(A, B, C)`` of one filter at tick ``dt`` (unit-variance noise in, unit variance out):
    ``first``, ``1 / (1 + T s)``; ``second``, ``(1 + sqrt(3) T s) / (1 + T s)^2`` as two
    first-order stages, the output ``sqrt(3) x1 + (1 - sqrt(3)) x2``."""
    a = math.exp(-dt / t)
    if kind == "first":
        A, B, C = np.array([[a]]), np.array([[1.0]]), np.array([1.0])
    else:
        # x1 = n / (1 + T s), x2 = x1 / (1 + T s), both stages exact zero-order holds.
        A = np.array([[a, 0.0], [1.0 - a, a]])
        B = np.array([[1.0], [0.0]])
        C = np.array([math.sqrt(3.0), 1.0 - math.sqrt(3.0)])
    # The stationary covariance P = A P A^T + B B^T, solved as a linear system.
    n = A.shape[0]
    P = np.linalg.solve(np.eye(n * n) - np.kron(A, A), (B @ B.T).reshape(-1)).reshape(n, n)
    var = float(C @ P @ C)
    return A, B, C / math.sqrt(var), P


class Wind:
    """The wind of ``spec`` for ``n`` vehicles at tick ``dt`` s: :meth:`step` gives the next
    tick's wind, (n, 3) NED m/s. ``rng``: a numpy Generator (its draws are this wind's own)."""

    def __init__(self, spec: WindSpec, n: int, dt: float, rng: np.random.Generator) -> None:
        self.spec, self.n, self.rng = spec, int(n), rng
        self.mean = np.tile(spec.mean, (self.n, 1))
        self._axes = []
        p = spec.params
        if spec.kind == "gust" and p["sigma"] > 0:
            self._axes = [_discrete("first", p["tau"], dt) for _ in range(3)]
            self._sigma = np.full(3, p["sigma"])
        elif spec.kind == "dryden" and p["sigma"] > 0:
            lu, lv, lw = dryden_scales(p["altitude"])
            v = p["airspeed"]
            self._axes = [_discrete("first", lu / v, dt), _discrete("second", lv / v, dt),
                          _discrete("second", lw / v, dt)]
            self._sigma = np.full(3, p["sigma"])
        # Each axis's state (n, states), drawn from its stationary distribution.
        self._x = [rng.multivariate_normal(np.zeros(P.shape[0]), P, size=self.n) for (_, _, _, P) in self._axes]

    @property
    def steady(self) -> bool:
        """Whether the wind is its mean at every tick (no gusts, no turbulence: :meth:`step`
        draws nothing)."""
        return not self._axes

    def step(self) -> np.ndarray:
        """The wind at the next tick, (n, 3) NED m/s."""
        return self.block(1)[0]

    def block(self, k: int) -> np.ndarray:
        """The wind of the next ``k`` ticks, (k, n, 3) NED m/s: the same as ``k`` calls of
        :meth:`step` (the noise drawn in the same order: tick, axis, vehicle)."""
        out = np.repeat(self.mean[None], int(k), axis=0)
        if not self._axes or k <= 0:
            return out
        z = self.rng.standard_normal((int(k), len(self._axes), self.n))
        for j, ((A, B, C, _), x) in enumerate(zip(self._axes, self._x)):
            y = _core.wind_filter_block(A, B[:, 0], C, x, z[:, j, :])  # (read in any layout)
            out[:, :, j] += self._sigma[j] * y
        return out


__all__ = ["KINDS", "WindSpec", "parse_wind", "dryden_scales", "Wind"]
