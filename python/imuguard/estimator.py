"""The SVSF estimator with residuals and chattering signals (Rust core, `svsf_core`).

State order and units: ``[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`` in NED m, m/s,
rad (ZYX Euler) and FRD rad/s. Motor commands ``u`` in [0, 1]. Freshness masks: bit ``j``
set when state ``j`` has a new measurement this tick (see :data:`MASK`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Tuple

import numpy as np

from . import _core
from ._validate import finite_number, float_array, instance, integer, same_length
from .vehicles.model import VehicleParams, motor_rows

STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r")
CH_NAMES = ("zdot", "p", "q", "r")
DEVIATION_NAMES = ("cl_over_m", "j1", "j2", "j3", "cl_over_jx", "cl_over_jy", "cd_over_jz")

#: Freshness bit masks of state groups.
MASK = {
    "position": 0b0000_0000_0111,
    "velocity": 0b0000_0011_1000,
    "roll_pitch": 0b0000_1100_0000,
    "yaw": 0b0001_0000_0000,
    "rates": 0b1110_0000_0000,
    "all": 0x0FFF,
}

WINDOW_CAPACITY: int = _core.WINDOW_CAPACITY


def _twelve(name: str, v) -> Tuple[float, ...]:
    a = float_array(name, v, (12,))
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class SvsfConfig:
    """Settings of the SVSF (units: ``dt`` s; ``boundary`` in each state's unit)."""

    dt: float = field(default=1e-3, metadata={"unit": "s"})
    #: convergence rate per state, 0 <= gamma < 1
    gamma: Tuple[float, ...] = field(default=(0.1,) * 12, metadata={"unit": "-"})
    #: smoothing boundary-layer width per state (0 = the paper's sign form)
    boundary: Tuple[float, ...] = field(
        default=(0.0,) * 3 + (0.05,) * 3 + (0.0,) * 6, metadata={"unit": "state unit"}
    )
    #: residual window N, ticks (1..WINDOW_CAPACITY)
    residual_window: int = field(default=20, metadata={"unit": "ticks"})
    #: RLS forgetting factor of the chattering estimator, (0, 1]
    forgetting: float = field(default=0.998, metadata={"unit": "-"})
    initial_cov: float = field(default=1.0, metadata={"unit": "-"})
    max_cov_trace: float = field(default=100.0, metadata={"unit": "-"})

    def __post_init__(self) -> None:
        finite_number("dt", self.dt, positive=True)
        object.__setattr__(self, "gamma", _twelve("gamma", self.gamma))
        object.__setattr__(self, "boundary", _twelve("boundary", self.boundary))
        if not all(0.0 <= g < 1.0 for g in self.gamma):
            raise ValueError("gamma must be in [0, 1) for every state")
        if not all(b >= 0.0 for b in self.boundary):
            raise ValueError("boundary must be >= 0 for every state")
        integer("residual_window", self.residual_window, 1, WINDOW_CAPACITY)
        f = finite_number("forgetting", self.forgetting, positive=True)
        if f > 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {f}")
        finite_number("initial_cov", self.initial_cov, positive=True)
        finite_number("max_cov_trace", self.max_cov_trace, positive=True)

    @classmethod
    def paper(cls, dt: float = 1e-3) -> "SvsfConfig":
        """The paper's sign-form SVSF: zero boundary layer on every state."""
        return cls(dt=dt, boundary=(0.0,) * 12)


def _check_params(params) -> VehicleParams:
    return instance("params", params, VehicleParams)


def _check_config(config) -> SvsfConfig:
    return instance("config", config, SvsfConfig, SvsfConfig, "an")


def _fresh_mask(fresh, n: int) -> np.ndarray:
    """(T,) integer masks or a (T, 12) boolean array -> (T,) uint16 masks."""
    arr = np.asarray(fresh)
    if arr.ndim == 2 and arr.shape[1] == 12 and arr.dtype == bool:
        m = (arr.astype(np.uint16) << np.arange(12, dtype=np.uint16)).sum(axis=1).astype(np.uint16)
    elif arr.ndim == 1 and arr.dtype.kind in "iu":
        if np.any(arr < 0) or np.any(arr > 0x0FFF):
            raise ValueError("fresh masks must be in [0, 0x0FFF]")
        m = arr.astype(np.uint16)
    else:
        raise TypeError("fresh must be a (T, 12) bool array or a (T,) integer mask array")
    if m.shape[0] != n:
        raise ValueError(f"fresh must have length {n}, got {m.shape[0]}")
    return np.ascontiguousarray(m)


class Svsf:
    """Smooth Variable Structure Filter on the 12-state model (filterpy-style names).

    ``step`` runs one tick (predict with the motor commands sent last tick, correct with the
    fresh measurements); ``run`` processes a whole log in one call without the GIL.
    Keeps the prior ``x_prior`` and posterior ``x_post``, a-priori errors (innovations)
    ``e_prior``, the windowed residual ``residual`` (eq. 5), the chattering ``ch`` (eq. 6)
    and the parameter-group deviations ``param_deviation``.
    """

    def __init__(self, params: VehicleParams, config: SvsfConfig | None = None) -> None:
        self.params = _check_params(params)
        self.config = _check_config(config)
        self._f = _core.Svsf(self.params, self.config)

    def step(self, u, z, fresh: int) -> Tuple[int, int, int]:
        """One tick. ``u`` (k,) last motor commands (PX4 order, k from the rotor count to
        8), ``z`` (12,) measurements, ``fresh`` bit mask. Returns ``(corrected, rejected,
        flags)`` masks."""
        u = motor_rows("u", np.reshape(np.asarray(u, float), (1, -1)), self.params.rotor_count)[0]
        z = float_array("z", z, (12,))
        fresh = integer("fresh", fresh, 0, 0x0FFF)
        return self._f.step(tuple(u), tuple(z), fresh)

    def run(self, u, z, fresh) -> Dict[str, np.ndarray]:
        """Process T ticks. ``u`` (T, k) (k motor columns, from the rotor count to 8),
        ``z`` (T, 12), ``fresh`` (T,) masks or (T, 12) bool.

        Returns arrays with a leading time axis: ``x_post``, ``x_prior``, ``e_prior``,
        ``residual`` (T, 12); ``ch`` (T, 4); ``param_deviation`` (T, 7) in the order of
        :data:`DEVIATION_NAMES`; ``corrected``, ``rejected`` (T,) masks; ``flags`` (T,).
        """
        u = motor_rows("u", u, self.params.rotor_count)
        z = float_array("z", z, (None, 12))
        same_length(("u", "z"), u, z)
        m = _fresh_mask(fresh, u.shape[0])
        return self._f.run(u, z, m)

    def reset(self, x0) -> None:
        """Restart from state ``x0`` (12,)."""
        self._f.reset(tuple(float_array("x0", x0, (12,))))

    @property
    def x_post(self) -> np.ndarray:
        return np.array(self._f.x_post)

    @property
    def x_prior(self) -> np.ndarray:
        return np.array(self._f.x_prior)

    @property
    def e_prior(self) -> np.ndarray:
        return np.array(self._f.e_prior)

    @property
    def e_post(self) -> np.ndarray:
        return np.array(self._f.e_post)

    @property
    def residual(self) -> np.ndarray:
        return np.array(self._f.residual)

    @property
    def residual_counts(self) -> np.ndarray:
        """Measured ticks of each state inside the residual window (``residual / counts`` is
        the mean squared innovation)."""
        return np.array(self._f.residual_counts, dtype=np.int64)

    @property
    def ch(self) -> np.ndarray:
        """Chattering ``[CH_zdot, CH_p, CH_q, CH_r]`` of eq. 6 (m/s, rad/s per tick)."""
        return np.array(self._f.ch)

    @property
    def param_deviation(self) -> Dict[str, float]:
        return dict(zip(DEVIATION_NAMES, self._f.param_deviation))


@dataclass(frozen=True)
class ModelRefinement:
    """Result of :func:`refine_model`."""

    params: VehicleParams
    #: which groups were refined: subset of {"thrust", "roll", "pitch", "yaw", "jz"}
    refined: Tuple[str, ...]
    #: relative deviations found, in the order of :data:`DEVIATION_NAMES`
    relative: Tuple[float, ...]
    #: regression samples used per channel (zdot, p, q, r)
    samples: Tuple[int, ...]


_REFINED = ("thrust", "roll", "pitch", "yaw", "jz")


def refine_model(
    params: VehicleParams,
    u,
    z,
    fresh,
    config: SvsfConfig | None = None,
    min_excitation: float = 1e-3,
) -> ModelRefinement:
    """The model refined from a stretch of nominal flight (the paper's "online calibration",
    III-B; not the detector thresholds, which ``imuguard calibrate`` sets).

    Runs the filter with ``params`` over the ticks, solves the chattering regressions and
    returns refined parameters; the mass is held (the groups fix the model only up to a
    common scale). Groups whose regressors were not excited (mean square below
    ``min_excitation``, (m/s^2)^2 or (rad/s^2)^2) keep their nominal values.
    """
    params = _check_params(params)
    config = _check_config(config)
    u = motor_rows("u", u, params.rotor_count)
    z = float_array("z", z, (None, 12))
    same_length(("u", "z"), u, z)
    m = _fresh_mask(fresh, u.shape[0])
    mx = finite_number("min_excitation", min_excitation, positive=True)
    d, bits, rel, samples = _core.calibrate(params, config, u, z, m, mx)
    refined = tuple(name for i, name in enumerate(_REFINED) if bits & (1 << i))
    return ModelRefinement(VehicleParams(**d), refined, tuple(rel), tuple(samples))


def table1_masks(n_ticks: int, dt: float = 1e-3) -> np.ndarray:
    """Freshness masks of the paper's Table I rates on a tick of ``dt``: gyro every tick,
    roll/pitch 400 Hz, heading 100 Hz, position 50 Hz (all starting at tick 0)."""
    n = integer("n_ticks", n_ticks, 0, 2**40)
    dt = finite_number("dt", dt, positive=True)
    t = np.arange(n) * dt
    m = np.full(n, MASK["rates"], dtype=np.uint16)

    def every(rate: float) -> np.ndarray:
        k = np.floor(t * rate + 1e-9)
        return np.concatenate(([True], k[1:] != k[:-1])) if n else np.zeros(0, bool)

    m[every(400.0)] |= MASK["roll_pitch"]
    m[every(100.0)] |= MASK["yaw"]
    m[every(50.0)] |= MASK["position"]
    return m


__all__ = [
    "Svsf",
    "SvsfConfig",
    "ModelRefinement",
    "refine_model",
    "table1_masks",
    "MASK",
    "STATE_NAMES",
    "CH_NAMES",
    "DEVIATION_NAMES",
    "WINDOW_CAPACITY",
]

