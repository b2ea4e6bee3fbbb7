"""Input validation shared by the Python API layer (kernels never validate)."""

from __future__ import annotations

import math


def check_number(name, value, *, positive=False, nonneg=False, lo=None, hi=None):
    """Return ``float(value)`` or raise ``ValueError`` naming the parameter.

    Rejects non-numbers, NaN and infinities, and values outside the requested range
    (``lo < x < hi``, both open).
    """
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and x <= 0.0:
        raise ValueError(f"{name} must be > 0, got {x!r}")
    if nonneg and x < 0.0:
        raise ValueError(f"{name} must be >= 0, got {x!r}")
    if lo is not None and not x > lo:
        raise ValueError(f"{name} must be > {lo}, got {x!r}")
    if hi is not None and not x < hi:
        raise ValueError(f"{name} must be < {hi}, got {x!r}")
    return x


def check_rtol(rtol, lo=1e-14, hi=1e-2):
    """Relative tolerance of a physics solve, within ``[lo, hi]``."""
    x = check_number("rtol", rtol, positive=True)
    if not lo <= x <= hi:
        raise ValueError(f"rtol must be between {lo:g} and {hi:g}, got {x!r}")
    return x
