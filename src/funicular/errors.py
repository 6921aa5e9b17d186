"""The project's own error types.

Every problem a user can act on is raised as a :class:`FunicularError`
subclass whose message names the offending item, e.g.
``ModelError: spring 12 joins particle 3 to itself``.
"""

from __future__ import annotations

import reprlib
from typing import Any

__all__ = ["FunicularError", "ModelError", "SolverError", "quote"]

#: How many characters of an input's text a message quotes (:func:`quote`).
QUOTE_LIMIT = 40


class FunicularError(Exception):
    """Base class of every error funicular raises on purpose."""


class ModelError(FunicularError, ValueError):
    """The model (file, builder call or session edit) is not valid."""


class SolverError(FunicularError, RuntimeError):
    """The solver was asked something it cannot do (not: did not converge)."""


def quote(value: Any, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` for a message, at most about ``limit`` characters of it.

    Every message that echoes what a user gave (a line of a file, a name, a
    unit, a value of the wrong type) quotes it through this, so that one huge
    input never makes a huge message. A longer string is cut to its first
    ``limit`` characters and says how long it was; another value is shortened
    the way :mod:`reprlib` does (a few items of a list, ``...`` for the rest).

    >>> quote("kN")
    "'kN'"
    >>> quote("x" * 50, limit=4)
    "'xxxx…' (50 characters)"
    >>> quote([1, 2])
    '[1, 2]'
    >>> quote(list(range(100)))
    '[0, 1, 2, 3, 4, 5, ...]'
    """
    if isinstance(value, str):
        if len(value) <= limit:
            return repr(value)
        return f"{value[:limit] + '…'!r} ({len(value)} characters)"
    short = _SHORT.repr(value)
    return short if len(short) <= 2 * limit else short[: 2 * limit] + "…"


_SHORT = reprlib.Repr()
_SHORT.maxlevel, _SHORT.maxstring, _SHORT.maxother = 3, QUOTE_LIMIT, QUOTE_LIMIT
