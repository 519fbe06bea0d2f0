"""Argument checks shared by the public functions: clear TypeError/ValueError naming the argument."""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np


def float_array(name: str, value: object, shape: Sequence[Optional[int]]) -> np.ndarray:
    """Return ``value`` as a C-contiguous float64 array of ``shape`` (``None`` = any length).

    Raises TypeError when ``value`` is not numeric (or is boolean), ValueError on a wrong shape.
    """
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be a numeric array, got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except Exception as exc:  # pragma: no cover - numpy raises many kinds
        raise TypeError(f"{name} must be a numeric array: {exc}") from None
    if arr.dtype == object or arr.dtype.kind not in "fiu":
        raise TypeError(f"{name} must have a real numeric dtype, got {arr.dtype}")
    want = tuple("N" if s is None else s for s in shape)
    if arr.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, arr.shape)):
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    return np.ascontiguousarray(arr, dtype=np.float64)


def same_length(names: Sequence[str], *arrays: np.ndarray) -> None:
    """All arrays share their first dimension."""
    n = {a.shape[0] for a in arrays}
    if len(n) > 1:
        lens = ", ".join(f"{nm}: {a.shape[0]}" for nm, a in zip(names, arrays))
        raise ValueError(f"{' and '.join(names)} must have the same length ({lens})")


def finite_array(name: str, arr: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def finite_number(name: str, value: object, *, positive: bool = False, nonneg: bool = False) -> float:
    """A real, finite number (optionally > 0 or >= 0)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if positive and not v > 0.0:
        raise ValueError(f"{name} must be > 0, got {v}")
    if nonneg and not v >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def integer(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    v = int(value)
    if not lo <= v <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


def instance(name: str, value: object, cls: type, default: Optional[type] = None, article: str = "a"):
    """``value`` if it is a ``cls`` (``default()`` for None when a default is given), else a
    TypeError: ``{name} must be {article} {cls}, got {type}``."""
    if value is None and default is not None:
        return default()
    if not isinstance(value, cls):
        raise TypeError(f"{name} must be {article} {cls.__name__}, got {type(value).__name__}")
    return value
