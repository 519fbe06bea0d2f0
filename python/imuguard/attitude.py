"""Attitude recovery without the IMU: roll and pitch from the thrust vector and the heading
(paper section IV, eq. 7-9), Rust core ``attitude_recover``.

Frames: world NED (z down), body FRD, ZYX Euler angles. The thrust direction is that of the
rotor force in NED: ``a - g`` with ``g = [0, 0, +GRAVITY]`` (:data:`imuguard.constants.GRAVITY`,
m/s^2), so hover is ``[0, 0, -1]``.

:class:`RecoveryConfig` is the one set of recovery settings: this module's offline pipeline
reads its fit (``window``, ``max_span_s``) and ``min_specific_force``; the guard's and the
simulator's in-loop recovery (Rust ``imuguard_core::RecoveryConfig``) read all of it. Its
defaults are Rust's (``_core.RECOVERY_DEFAULTS``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Dict, Tuple

import numpy as np

from . import _core
from .constants import GRAVITY
from ._validate import finite_number, float_array, instance, integer, same_length

FIT_CAPACITY: int = _core.FIT_CAPACITY


def attitude_from_thrust(thrust, yaw) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll and pitch (rad) from thrust directions ``thrust`` (N, 3) in NED (any magnitude;
    hover is ``[0, 0, -1]``) and yaw ``yaw`` (N,) in rad.

    Returns ``(roll, pitch, valid)``: two float arrays (rad) and a bool array. Rows whose
    thrust is (near) zero, points down or sideways (tilt >= 89 deg), or is not finite are
    invalid, with roll = pitch = 0.
    """
    thrust = float_array("thrust", thrust, (None, 3))
    yaw = float_array("yaw", yaw, (None,))
    same_length(("thrust", "yaw"), thrust, yaw)
    return _core.attitude_from_thrust(thrust, yaw)


#: The recovery's defaults, from Rust (``imuguard_core::RecoveryConfig::default()``).
_DEFAULTS = _core.RECOVERY_DEFAULTS
#: The guard's attitude history, entries (Rust's ``GUARD_HISTORY_CAPACITY``).
HISTORY_ENTRIES: int = _DEFAULTS["history_entries"]
#: The position rate the default observer gains were chosen at, Hz (the paper's 50 Hz VICON).
GAINS_TUNED_HZ: float = 50.0
#: The position delay they were chosen with, s (the presets' motion capture).
GAINS_TUNED_DELAY_S: float = 0.025


@dataclass(frozen=True)
class RecoveryConfig:
    """The recovery's settings: gains per recovered attitude (angle 1, rate 1/s, torque bias
    1/s^2), per compass sample (yaw 1, yaw rate 1/s), the position fit and the least specific
    force it trusts. Defaults: Rust's."""

    gains: Tuple[float, float, float] = field(default=tuple(_DEFAULTS["gains"]),
                                              metadata={"unit": "1, 1/s, 1/s^2"})
    yaw_gains: Tuple[float, float] = field(default=tuple(_DEFAULTS["yaw_gains"]), metadata={"unit": "1, 1/s"})
    #: position samples in the quadratic fit (3..FIT_CAPACITY); lag (window-1)/2 samples
    window: int = field(default=_DEFAULTS["window"], metadata={"unit": "samples"})
    #: a window spanning longer than this (a sensor gap) is invalid
    max_span_s: float = field(default=_DEFAULTS["max_span_s"], metadata={"unit": "s"})
    #: below this specific force (free fall) the attitude is invalid
    min_specific_force: float = field(default=_DEFAULTS["min_specific_force"], metadata={"unit": "m/s^2"})
    #: least spacing of the attitude history's entries: its 56 entries must span the fit's
    #: lag plus the position delay (:meth:`for_position_sensor`)
    history_spacing_s: float = field(default=_DEFAULTS["history_spacing_s"], metadata={"unit": "s"})

    @classmethod
    def for_position_sensor(cls, sensor, **overrides) -> "RecoveryConfig":
        """The settings for a position sensor (:class:`imuguard.vehicles.PositionSensor`),
        derived from its rate and delay; for the presets' 50 Hz motion capture these are the
        defaults (``overrides`` replace the defaults first, then the rules apply):

        - **gains**: the defaults were chosen for fixes every ``h0`` = 20 ms, 25 ms late.
          Corrections every ``h`` s give the error dynamics (angle, rate, torque bias) the
          polynomial ``s^3 + (l1/h) s^2 + (l2/h) s + l3/h``. Its poles are placed as the
          defaults' at ``h0``, scaled by ``h0 / h_eff``: ``l1 h/h_eff``, ``l2 h h0/h_eff^2``,
          ``l3 h h0^2/h_eff^3``, with ``h_eff = max(h, (lag + delay) / r0)``, ``lag`` the
          fit's ((window - 1) / 2 fixes) and ``r0`` = 4.25 the defaults' ratio of that dead
          time to the fix interval. So the poles follow the fix rate (kept per fix, 10 Hz
          fixes put them in the right half-plane, ``l1 l2 < l3 h``: the attitude oscillated
          and diverged in 20-45 s on RTK fixes) and slow down when the dead time grows
          beyond what they were tuned with (50 Hz fixes 150 ms late on the 50 Hz gains: lost
          in every seed of the envelope);
        - **fit span**: the longest span is one fix more than the window (at least the
          default 0.5 s), or a 10 Hz fit is never valid;
        - **history spacing**: the history's entries cover 1.25 times the fit's lag plus the
          delay (at least the default 1.9 ms), or every correction is skipped."""
        base = cls(**overrides)
        rate, delay = float(sensor.rate), float(sensor.delay)
        h, h0 = 1.0 / rate, 1.0 / GAINS_TUNED_HZ
        lag = (base.window - 1) / 2 / rate
        r0 = ((base.window - 1) / 2 * h0 + GAINS_TUNED_DELAY_S) / h0
        h_eff = max(h, (lag + delay) / r0)
        l1, l2, l3 = base.gains
        if abs(h_eff - h0) > 1e-12:
            gains = (l1 * h / h_eff, l2 * h * h0 / h_eff**2, l3 * h * h0**2 / h_eff**3)
        else:
            gains = base.gains
        span = max(base.max_span_s, (base.window + 1) / rate)
        spacing = max(base.history_spacing_s, round(1.25 * (lag + delay) / HISTORY_ENTRIES, 6))
        return replace(base, gains=gains, max_span_s=span, history_spacing_s=spacing)

    def __post_init__(self) -> None:
        integer("window", self.window, 3, FIT_CAPACITY)
        finite_number("max_span_s", self.max_span_s, positive=True)
        finite_number("min_specific_force", self.min_specific_force, positive=True)
        s = finite_number("history_spacing_s", self.history_spacing_s, positive=True)
        if not 1e-6 <= s <= 0.1:
            raise ValueError(f"history_spacing_s must be 1e-6 to 0.1 s, got {s!r}")


def _check_cfg(config) -> RecoveryConfig:
    return instance("config", config, RecoveryConfig, RecoveryConfig)


def _times(t) -> np.ndarray:
    t = float_array("t", t, (None,))
    if not np.all(np.isfinite(t)):
        raise ValueError("t must be finite")
    return t


def accel_from_positions(t, p, config: RecoveryConfig | None = None) -> Dict[str, np.ndarray]:
    """World acceleration (NED, m/s^2) from position samples ``p`` (N, 3) at times ``t`` (N,)
    in s, by a fixed-lag quadratic least-squares fit over the last ``config.window`` samples.

    One estimate per sample: ``accel`` (N, 3), ``vel`` (N, 3), ``t_ref`` (N,) the time the
    estimate refers to (the window's mean time: it lags the newest sample), ``valid`` (N,),
    ``noise_gain`` (N,) the acceleration std per metre of white position noise (1/s^2).
    Samples with non-increasing times or non-finite positions are skipped (``valid`` False).
    """
    cfg = _check_cfg(config)
    t = _times(t)
    p = float_array("p", p, (None, 3))
    same_length(("t", "p"), t, p)
    return _core.accel_from_positions(t, p, cfg.window, cfg.max_span_s)


def recover_attitude(t, p, yaw, config: RecoveryConfig | None = None) -> Dict[str, np.ndarray]:
    """Roll and pitch (rad) from position samples ``p`` (N, 3, NED m) at ``t`` (N,, s) and the
    heading ``yaw`` (N,, rad) at each sample: the paper's FR attitude source.

    Returns ``roll``, ``pitch``, ``valid`` and ``t_ref`` (the time the estimate refers to).
    """
    cfg = _check_cfg(config)
    t = _times(t)
    p = float_array("p", p, (None, 3))
    yaw = float_array("yaw", yaw, (None,))
    same_length(("t", "p", "yaw"), t, p, yaw)
    return _core.recover_attitude(
        t, p, yaw, cfg.window, cfg.max_span_s, GRAVITY, cfg.min_specific_force
    )


def euler_to_thrust(roll, pitch, yaw) -> np.ndarray:
    """Unit thrust directions (N, 3) in NED of attitudes (rad): ``R @ [0, 0, -1]`` with
    ``R = Rz(yaw) Ry(pitch) Rx(roll)``. The inverse of :func:`attitude_from_thrust`."""
    r = np.asarray(roll, dtype=np.float64)
    p = np.asarray(pitch, dtype=np.float64)
    y = np.asarray(yaw, dtype=np.float64)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    b3 = np.stack([cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr], axis=-1)
    return -b3


__all__ = ["FIT_CAPACITY", "RecoveryConfig", "accel_from_positions", "attitude_from_thrust", "euler_to_thrust",
           "recover_attitude"]
