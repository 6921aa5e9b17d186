"""The edits of a model, one function each: what every way of building or changing one calls.

:class:`~funicular.builder.ModelBuilder` (appending into growable arrays), the
copying operations of a frozen :class:`~funicular.model.Model` (``with_*``) and
the live session's edits all check what they are given here, so the same
arguments mean the same thing and the same bad value raises the same
:class:`~funicular.errors.ModelError` wherever it enters. The functions read
plain values and arrays; the ``*_rows`` ones write into an array the caller owns.

Examples
--------
>>> spring_values(0, 0, 1, stiffness=10.0).behavior
0
>>> spring_values(3, 0, 1, force_density=2.0, rest_length=1.0)
Traceback (most recent call last):
...
funicular.errors.ModelError: spring 3: 'force_density' is exclusive with 'rest_length' (a \
force-density spring has force q·l and no rest length), got rest_length=1.0
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ._validate import BEHAVIORS
from ._validate import add_load as _add_load
from ._validate import axes_mask as _axes_mask
from ._validate import force_density_exclusive as _force_density_exclusive
from ._validate import index as _index
from ._validate import number as _number
from ._validate import text as _text
from ._validate import vec3 as _vec3
from .errors import ModelError

__all__ = [
    "Axes",
    "Behavior",
    "ParticleValues",
    "SpringValues",
    "add_load_rows",
    "axes",
    "behavior_code",
    "fix_rows",
    "label",
    "particle_values",
    "release_rows",
    "rows",
    "set_load_rows",
    "spring_values",
]

Axes = bool | str | Sequence[bool]


class Behavior(enum.IntEnum):
    """How a spring acts: both ways, as a cable (pulls only), or as a strut (pushes only)."""

    ELASTIC = 0
    TENSION_ONLY = 1
    COMPRESSION_ONLY = 2


class ParticleValues(NamedTuple):
    """One particle's values, checked: position (3,), mass, support mask (3,), load (3,)."""

    position: np.ndarray
    mass: float
    fixed: np.ndarray
    load: np.ndarray


class SpringValues(NamedTuple):
    """One spring's values, checked; NaN where not given (the rest length: not yet known)."""

    ends: tuple[int, int]
    stiffness: float
    EA: float
    force_density: float
    rest_length: float
    damping: float
    behavior: int
    group: str


def behavior_code(behavior: Any, s: int) -> int:
    """``behavior`` (a :class:`Behavior`, its code or its name) as its code, for spring ``s``."""
    if isinstance(behavior, (int, np.integer)) and not isinstance(behavior, (bool, np.bool_)):
        if not 0 <= int(behavior) < len(BEHAVIORS):
            raise ModelError(f"spring {s}: unknown behavior code {behavior!r}")
        return int(behavior)
    if behavior not in BEHAVIORS:
        raise ModelError(
            f"spring {s}: unknown behavior {behavior!r}; expected one of "
            + ", ".join(repr(b) for b in BEHAVIORS)
        )
    return BEHAVIORS.index(behavior)


def particle_values(
    i: int,
    position: Sequence[float],
    *,
    mass: float = 1.0,
    fixed: Axes = False,
    load: Sequence[float] | None = None,
) -> ParticleValues:
    """The values of new particle ``i`` (the arguments of ``add_particle``), checked."""
    p = _vec3(position, f"particle {i}: position")
    m = _number(mass, f"particle {i}: mass")
    if not m >= 0:
        raise ModelError(f"particle {i}: mass must be a finite number >= 0, got {mass!r}")
    mask = _axes_mask(fixed, f"particle {i}")
    f = np.zeros(3) if load is None else _vec3(load, f"load on particle {i}: force")
    return ParticleValues(p, m, mask, f)


def spring_values(
    s: int,
    i: int,
    j: int,
    *,
    stiffness: float | None = None,
    EA: float | None = None,
    rest_length: float | None = None,
    force_density: float | None = None,
    damping: float = 0.0,
    behavior: Behavior | str | int = "elastic",
    group: str = "",
) -> SpringValues:
    """The values of new spring ``s`` from ``i`` to ``j`` (the arguments of ``add_spring``).

    Give exactly one of ``stiffness`` (k, force per unit extension), ``EA``
    (axial rigidity, k = EA / rest length) and ``force_density`` (q: axial force
    q·l, tension for q > 0, compression for q < 0; no rest length, elastic).
    Without ``rest_length`` it is NaN here: the distance of the ends, once the
    model is made. Whether the ends exist is the model's check.
    """
    if force_density is not None:
        _force_density_exclusive(s, {"stiffness": stiffness, "EA": EA, "rest_length": rest_length})
    elif (stiffness is None) == (EA is None):
        which = "neither" if stiffness is None else "both"
        raise ModelError(f"spring {s}: give exactly one of 'stiffness' and 'EA', got {which}")
    code = behavior_code(behavior, s)
    ends = (_index(i, f"spring {s}: end"), _index(j, f"spring {s}: end"))

    def value(x: Any, what: str, default: float = np.nan) -> float:
        return default if x is None else _number(x, f"spring {s}: {what}")

    q = value(force_density, "force density")
    return SpringValues(
        ends,
        value(stiffness, "stiffness"),
        value(EA, "EA"),
        q,
        0.0 if force_density is not None else value(rest_length, "rest length"),
        value(damping, "damping", 0.0),
        code,
        _text(group, f"spring {s}: 'group'"),
    )


def label(which: Any) -> str:
    """How a message names particle ``which`` or the particles ``which``."""
    if isinstance(which, (list, tuple, np.ndarray)):
        return "particles " + ", ".join(str(v) for v in np.asarray(which).ravel().tolist())
    return f"particle {which}"


def rows(n: int, which: Any, what: str = "particle", count: str = "particles") -> Any:
    """``which`` (one index, or a sequence of them) as existing items of ``n``: an int or an
    int64 array; else :class:`ModelError` naming the first that is not."""
    several = isinstance(which, (list, tuple, np.ndarray))
    values = np.asarray(which).ravel().tolist() if several else [which]
    if several and not values:
        raise ModelError(f"no {what} given")
    out = [_index(v, what) for v in values]
    for v in out:
        if not 0 <= v < n:
            raise ModelError(f"{what} {v} does not exist (the model has {n} {count})")
    return np.array(out, np.int64) if several else out[0]


def axes(which: Any, given: Axes) -> np.ndarray:
    """The (3,) mask of ``given`` axes (True, "xz" or 3 booleans) for ``which`` particles."""
    return _axes_mask(given, label(which))


def fix_rows(fixed: np.ndarray, which: Any, mask: np.ndarray) -> None:
    """Restrain the particles ``which`` (from :func:`rows`) on ``mask``, in ``fixed``."""
    fixed[which] |= mask


def release_rows(fixed: np.ndarray, which: Any, mask: np.ndarray) -> None:
    """Free the particles ``which`` (from :func:`rows`) on ``mask``, in ``fixed``."""
    fixed[which] &= ~mask


def load_vector(which: Any, force: Sequence[float]) -> np.ndarray:
    """``force`` (3 finite numbers) for a load on ``which``."""
    return _vec3(force, f"load on {label(which)}: force")


def set_load_rows(loads: np.ndarray, which: Any, force: np.ndarray) -> None:
    """Set (replace) the point load on the particles ``which`` to ``force``, in ``loads``."""
    loads[which] = force


def add_load_rows(loads: np.ndarray, which: Any, force: np.ndarray) -> None:
    """Add ``force`` to the point load on the particles ``which``, in ``loads``."""
    for i in np.atleast_1d(which).tolist():
        _add_load(loads, int(i), force, "add_load")
