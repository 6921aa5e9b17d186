"""Finding the items an edit names, and the read-only arrays a session's world holds.

Each lookup returns the index of an existing item or raises
:class:`~funicular.errors.ModelError` naming it, with the same words wherever
the session checks.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import index as _index
from ..errors import ModelError
from ..model import Model

__all__ = ["frozen", "particle", "particles", "replace_rows", "selection", "spring", "support"]


def frozen(array: Any) -> np.ndarray:
    """A read-only float copy of ``array``."""
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def replace_rows(array: np.ndarray, rows: Any, values: Any) -> np.ndarray:
    """A read-only copy of ``array`` with ``rows`` set to ``values``."""
    out = array.copy()
    out[rows] = values
    out.setflags(write=False)
    return out


def particle(model: Model, i: Any) -> int:
    """``i`` as an index of an existing particle, else :class:`ModelError`."""
    i = _index(i, "particle")
    if not 0 <= i < model.n_particles:
        raise ModelError(
            f"particle {i} does not exist (the model has {model.n_particles} particles)"
        )
    return i


def particles(model: Model, which: int | tuple[int, ...]) -> Any:
    """One index (an int) or several (an array) of existing particles."""
    if isinstance(which, tuple):
        return np.array([particle(model, i) for i in which], np.int64)
    return particle(model, which)


def support(model: Model, i: Any) -> int:
    """``i`` as the index of a particle restrained on some axis, else :class:`ModelError`."""
    i = particle(model, i)
    if not model.fixed[i].any():
        raise ModelError(f"particle {i} is not a support (restrained on no axis); fix() it first")
    return i


def spring(model: Model, s: Any) -> int:
    """``s`` as an index of an existing spring, else :class:`ModelError`."""
    s = _index(s, "spring")
    if not 0 <= s < model.n_springs:
        raise ModelError(f"spring {s} does not exist (the model has {model.n_springs} springs)")
    return s


def selection(model: Model, springs: Any, group: str | None, what: str) -> Any:
    """The springs an edit acts on: a ``group``, the indices ``springs``, or all (a slice)."""
    if group is not None:
        mask = model.springs_groups == str(group)
        if not mask.any():
            names = sorted({g for g in model.springs_groups if g})
            known = ", ".join(repr(g) for g in names) if names else "none"
            raise ModelError(f"{what}: no spring is in group {group!r} (groups: {known})")
        return np.flatnonzero(mask)
    if springs is None:
        return slice(None)
    return np.array([spring(model, s) for s in np.atleast_1d(springs).tolist()], np.int64)
