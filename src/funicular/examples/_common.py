"""Checks shared by the builders: positive sizes and bounded counts."""

from __future__ import annotations

import math

import numpy as np

from .. import _validate
from ..errors import ModelError


def _positive(value: float, what: str, zero: bool = False) -> float:
    """``value`` as a float, refused unless it is a finite number > 0 (``zero``: >= 0)."""
    try:
        number = _validate.number(value, what)
    except ModelError:  # not a number, or not finite: one message for all
        number = math.nan
    if not (number >= 0 if zero else number > 0):
        raise ModelError(f"{what} must be a finite number {'>=' if zero else '>'} 0, got {value!r}")
    return number


#: The largest model a builder makes: every count that sizes a model is bounded so
#: that the particles stay below this (a typing slip such as ``n=1e9`` is refused
#: with a message instead of exhausting the memory).
MAX_PARTICLES = 1_000_000


def _count(value: int, low: int, what: str, high: int = MAX_PARTICLES) -> int:
    """``value`` as an int, refused unless it is a whole number from ``low`` to ``high``."""
    whole = _validate.is_number(value) and (
        isinstance(value, (int, np.integer)) or float(value).is_integer()
    )
    if not whole or int(value) < low:
        raise ModelError(f"{what} must be an integer >= {low}, got {value!r}")
    if int(value) > high:
        raise ModelError(
            f"{what} must be at most {high} (models are bounded to about "
            f"{MAX_PARTICLES:,} particles), got {value!r}"
        )
    return int(value)
