"""Checks shared by the builders: positive sizes, whole counts and the one size rule."""

from __future__ import annotations

import math

import numpy as np

from .. import _validate
from ..errors import ModelError, quote


def _positive(value: float, what: str, zero: bool = False) -> float:
    """``value`` as a float, refused unless it is a finite number > 0 (``zero``: >= 0)."""
    try:
        number = _validate.number(value, what)
    except ModelError:  # not a number, or not finite: one message for all
        number = math.nan
    if not (number >= 0 if zero else number > 0):
        raise ModelError(
            f"{what} must be a finite number {'>=' if zero else '>'} 0, got {quote(value)}"
        )
    return number


#: The size rule of every builder: a model of more particles or more springs than these
#: is refused by :func:`check_size`, which each builder calls with the counts its
#: parameters give before it allocates anything (a slip such as ``n=1e9`` is refused
#: with one message, whichever builder and parameter it was). The same bounds as a
#: sweep's variants (:data:`funicular.sweep.MAX_PARTICLES`).
MAX_PARTICLES = 1_000_000
MAX_SPRINGS = 4_000_000


def _amount(count: int) -> str:
    return f"{count:,}" if count <= 10**12 else f"more than {10**12:,}"


def check_size(particles: int, springs: int) -> None:
    """Refuse a model of more than :data:`MAX_PARTICLES` particles or :data:`MAX_SPRINGS` springs.

    >>> check_size(1002001, 2002000)
    Traceback (most recent call last):
    ...
    funicular.errors.ModelError: the example would have 1,002,001 particles and 2,002,000 \
springs; examples are bounded to 1,000,000 particles and 4,000,000 springs
    """
    if particles > MAX_PARTICLES or springs > MAX_SPRINGS:
        raise ModelError(
            f"the example would have {_amount(particles)} particles and {_amount(springs)} "
            f"springs; examples are bounded to {MAX_PARTICLES:,} particles and "
            f"{MAX_SPRINGS:,} springs"
        )


def _count(value: int, low: int, what: str) -> int:
    """``value`` as an int, refused unless it is a whole number >= ``low``.

    How large it may be is the size rule's to say (:func:`check_size`), from the
    counts of the model it makes.
    """
    whole = _validate.is_number(value) and (
        isinstance(value, (int, np.integer)) or float(value).is_integer()
    )
    if not whole or int(value) < low:
        raise ModelError(f"{what} must be an integer >= {low}, got {quote(value)}")
    return int(value)
