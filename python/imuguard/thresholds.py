"""The threshold of a test statistic for a target false-alarm rate, from its maxima in nominal
flight: the one peaks-over-threshold procedure that the simulator's calibration
(:func:`imuguard.sim.calibrate_detector`) and the replay of a real log both use (docs/fdi.md).

Above the 90th percentile ``u`` of the per-second maxima, the excesses are fitted with an
exponential tail (maximum likelihood: their mean ``beta``). The rate of seconds whose maximum
exceeds ``x`` is then ``0.1 exp(-(x - u) / beta)`` per second; the threshold is the ``x``
where that equals the target rate. Pure numpy: no simulator, no log.
"""

from __future__ import annotations

import math
from typing import Dict, Tuple

import numpy as np

#: The quantile above which the excesses are fitted.
TAIL_QUANTILE = 0.9


def tail_threshold(maxima: np.ndarray, rate_per_s: float) -> Tuple[float, Dict[str, float]]:
    """The threshold exceeded by the per-second ``maxima``'s tail at ``rate_per_s`` (per second
    of flight), and the fit: ``u``, ``beta``, the observed maximum and the sample count."""
    q = TAIL_QUANTILE
    u = float(np.quantile(maxima, q))
    exc = maxima[maxima > u] - u
    beta = float(exc.mean()) if exc.size else 0.0
    beta = max(beta, 1e-12 * max(abs(u), 1e-30))
    x = u + beta * math.log((1.0 - q) / rate_per_s)
    return x, {"u": u, "beta": beta, "observed_max": float(maxima.max()), "samples": int(maxima.size)}


__all__ = ["tail_threshold", "TAIL_QUANTILE"]
