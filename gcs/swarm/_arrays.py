"""Shape and value checks shared by the swarm functions; every error names the argument."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def points(name: str, value: ArrayLike, dim: int = 3, count: int | None = None) -> FloatArray:
    """``value`` as a finite float array of shape ``(N, dim)`` (``N == count`` if given)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != dim or (count is not None and arr.shape[0] != count):
        rows = "N" if count is None else str(count)
        raise ValueError(f"{name} must have shape ({rows}, {dim}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def vector(name: str, value: ArrayLike, length: int) -> FloatArray:
    """``value`` as a finite float array of shape ``(length,)``."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (length,):
        raise ValueError(f"{name} must have shape ({length},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def positive(name: str, value: float) -> float:
    """``value`` as a finite float greater than zero."""
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def non_negative(name: str, value: float) -> float:
    """``value`` as a finite float greater than or equal to zero."""
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return v
