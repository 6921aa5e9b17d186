"""Whole-model checks: what :meth:`funicular.model.Model.validate` runs.

One function per concern, each over the flat arrays at once (no per-item
Python loop on a valid model), each raising
:class:`~funicular.errors.ModelError` naming the first offending item:
particles, texts, magnitudes (what the solver computes with must not
overflow), faces, and the springs (ends, force densities, stiffness or EA,
rest lengths, scales, damping, duplicates). :func:`check_positions` checks
any form of a model (a result file's, an export's) the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ._validate import (
    LARGEST,
    array,
    norms,
    text,
)
from .elements import TABLE_KINDS
from .errors import ModelError, quote

if TYPE_CHECKING:
    from .model import Model

__all__ = ["check_model", "check_springs", "check_positions"]


def check_model(model: Model) -> None:
    """Raise :class:`ModelError` naming the first offending item of ``model``, if any."""
    _check_particles(model)
    _check_texts(model)
    _check_magnitudes(model)
    _check_faces(model)
    check_springs(model)


def check_springs(model: Model, only: slice | None = None) -> None:
    """Check the springs (``only`` a slice of them: those just added; duplicates always all)."""
    sl = slice(None) if only is None else only
    offset = 0 if only is None else (only.start or 0)
    _check_ends(model, sl, offset)
    for kind in TABLE_KINDS:  # each kind of the spring table checks its own rows
        kind.check_table(model, sl, offset)
    _check_spring_scales(model, sl, offset)
    _check_damping(model, sl, offset)
    _check_duplicates(model)


def _first(mask: np.ndarray) -> int:
    return int(np.argmax(mask))


def _check_particles(model: Model) -> None:
    bad = ~np.isfinite(model.positions).all(axis=1)
    if bad.any():
        i = _first(bad)
        raise ModelError(
            f"particle {i}: position must be 3 finite numbers, got {model.positions[i].tolist()}"
        )
    bad = ~(np.isfinite(model.masses) & (model.masses >= 0))
    if bad.any():
        i = _first(bad)
        raise ModelError(f"particle {i}: mass must be a finite number >= 0, got {model.masses[i]}")
    bad = ~np.isfinite(model.loads).all(axis=1)
    if bad.any():
        i = _first(bad)
        raise ModelError(
            f"particle {i}: load must be 3 finite numbers, got {model.loads[i].tolist()}"
        )
    if not np.isfinite(model.gravity).all():
        raise ModelError(f"gravity must be 3 finite numbers, got {model.gravity.tolist()}")


def _check_faces(model: Model) -> None:
    n = model.n_particles
    faces = model.faces
    if faces and min(map(len, faces)) >= 3:
        corners = [v for face in faces for v in face]
        if 0 <= min(corners) and max(corners) < n:
            return  # every face sound: no need to look for the first bad one
    for f, face in enumerate(faces):
        if len(face) < 3 or any(not 0 <= v < n for v in face):
            raise ModelError(
                f"face {f}: needs 3 or more existing particle indices, got {list(face)}"
            )


def _check_ends(model: Model, sl: slice, offset: int) -> None:
    n = model.n_particles
    ends = model.springs_ends[sl]
    out = (ends < 0) | (ends >= n)
    if out.any():
        s = _first(out.any(axis=1))
        e = int(ends[s][out[s]][0])
        raise ModelError(
            f"spring {s + offset}: end {e} is out of range (the model has {n} particles)"
        )
    same = ends[:, 0] == ends[:, 1]
    if same.any():
        s = _first(same)
        raise ModelError(f"spring {s + offset} joins particle {int(ends[s, 0])} to itself")


def _check_damping(model: Model, sl: slice, offset: int) -> None:
    damping = model.springs_damping[sl]
    bad = ~(np.isfinite(damping) & (damping >= 0))
    if bad.any():
        s = _first(bad)
        raise ModelError(f"spring {s + offset}: damping must be finite and >= 0, got {damping[s]}")


def _check_duplicates(model: Model) -> None:
    """The same unordered pair twice (over all springs): almost always a drawing mistake."""
    if model.n_springs < 2:
        return
    n = model.n_particles
    pairs = np.sort(model.springs_ends, axis=1)
    key = pairs[:, 0] * (n + 1) + pairs[:, 1]
    order = np.argsort(key, kind="stable")
    dup = np.flatnonzero(key[order][1:] == key[order][:-1])
    if dup.size:
        later, earlier = order[dup + 1], order[dup]
        pick = int(np.argmin(np.maximum(later, earlier)))
        s, t = sorted((int(later[pick]), int(earlier[pick])), reverse=True)
        i, j = (int(v) for v in model.springs_ends[s])
        raise ModelError(
            f"spring {s} duplicates spring {t}: both join particles {min(i, j)} and {max(i, j)}"
        )


def check_positions(model: Model, positions: np.ndarray, what: str) -> np.ndarray:
    """``positions (n, 3)`` as a form of ``model`` the analysis can compute with.

    They must be finite, and the form's extent, its spring lengths and forces
    k·l must stay below :data:`LARGEST` (a result file, an export of any form).
    Raise :class:`ModelError` starting with ``what``; return the positions (float).
    """
    x = array(positions, float, what)
    if x.shape != (model.n_particles, 3):
        raise ModelError(f"{what} must have shape ({model.n_particles}, 3), got {x.shape}")
    if not np.isfinite(x).all():
        raise ModelError(f"{what} must be finite numbers")
    form = model._assigned(positions=x)
    try:
        _check_extent(x, "the form's extent")
        _check_spring_scales(form, slice(None), 0)
    except ModelError as exc:
        raise ModelError(f"{what}: {exc}") from None
    return x


def _check_texts(model: Model) -> None:
    """The name, units and group names are text every file format can hold."""
    text(model.name, "'name'")
    if not isinstance(model.units, dict):
        raise ModelError(f"'units' must map quantity names to unit names, got {quote(model.units)}")
    for key, value in model.units.items():
        text(key, "'units'")
        text(value, f"'units' {quote(key)}")
    groups = model.springs_groups
    if len(groups) and not all(type(g) is str and g.isascii() for g in groups):
        for s, g in enumerate(groups):
            text(g, f"spring {s}: 'group'")


def _check_extent(x: np.ndarray, what: str) -> None:
    if len(x):
        with np.errstate(over="ignore", invalid="ignore"):
            low, high = x.min(axis=0), x.max(axis=0)
            extent = high - low
        a = int(np.argmax(extent))
        if not extent[a] <= LARGEST:
            raise _too_large(
                what, float(extent[a]), f"{'xyz'[a]} from {low[a]:.6g} to {high[a]:.6g}"
            )


def _check_magnitudes(model: Model) -> None:
    """What the solver computes with stays finite: extent, weights, loads, gravity."""
    _check_extent(model.positions, "the model's extent")
    g = float(norms(model.gravity[None, :])[0])
    if not g <= LARGEST:
        raise _too_large("gravity |g|", g, f"g = {model.gravity.tolist()}")
    with np.errstate(over="ignore"):
        weights = model.masses * g
    _refuse_large(
        weights,
        lambda i: f"particle {i}: its weight m·|g|",
        lambda i: f"mass {model.masses[i]:.6g}, |g| {g:.6g}",
    )
    _refuse_large(
        norms(model.loads),
        lambda i: f"particle {i}: its point load",
        lambda i: f"{model.loads[i].tolist()}",
    )


def _check_spring_scales(model: Model, sl: slice, offset: int) -> None:
    """Each spring's drawn length, stiffness and force scale k·L stay finite."""
    ends = model.springs_ends[sl]
    if not len(ends):
        return
    with np.errstate(over="ignore", invalid="ignore"):
        lengths = norms(model.positions[ends[:, 1]] - model.positions[ends[:, 0]])
        k = model.springs_k[sl]
        rest = model.springs_rest_lengths[sl]
        scale = np.abs(k) * np.maximum(rest, lengths)

    def particles(s: int) -> str:
        return f"particles {int(ends[s, 0])} and {int(ends[s, 1])}"

    _refuse_large(lengths, lambda s: f"spring {s + offset}: its drawn length", particles)
    _refuse_large(np.abs(k), lambda s: f"spring {s + offset}: its stiffness", particles)
    _refuse_large(
        scale,
        lambda s: f"spring {s + offset}: its force scale k·L",
        lambda s: f"k {k[s]:.6g}, length {max(rest[s], lengths[s]):.6g}",
    )


def _refuse_large(
    values: np.ndarray, what: Callable[[int], str], detail: Callable[[int], str]
) -> None:
    """Raise for the first of ``values`` over :data:`LARGEST` (or not a number)."""
    bad = ~(values <= LARGEST)
    if bad.any():
        i = int(np.argmax(bad))
        raise _too_large(what(i), float(values[i]), detail(i))


def _too_large(what: str, value: float, detail: str) -> ModelError:
    size = "overflows" if not np.isfinite(value) else f"= {value:.6g} is too large"
    return ModelError(
        f"{what} {size} ({detail}): the solver squares it, and beyond {LARGEST:.3g} that overflows"
    )
