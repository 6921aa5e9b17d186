"""Validation of the values a user gives: numbers, vectors, indices, axes, behaviours.

One module that every boundary (model files, the builder API, session edits,
sweep plans, buckling and example parameters) uses, so that the same bad value
gets the same message wherever it enters. Each function returns the value in
its canonical form or raises :class:`~funicular.errors.ModelError` naming
``what``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import ModelError, quote

__all__ = [
    "AXES",
    "BEHAVIORS",
    "LARGEST",
    "SMALLEST",
    "add_load",
    "array",
    "axes_mask",
    "behaviors",
    "block",
    "column",
    "force_density_exclusive",
    "index",
    "is_number",
    "norms",
    "number",
    "text",
    "vec3",
]

BEHAVIORS = ("elastic", "tension_only", "compression_only")
AXES = {"x": 0, "y": 1, "z": 2}


def axes_mask(axes: bool | str | Sequence[bool] | None, what: str) -> np.ndarray:
    """Turn ``True`` / ``"xz"`` / ``[True, False, True]`` into a (3,) bool mask."""
    if axes is None or isinstance(axes, (bool, np.bool_)):
        return np.full(3, bool(axes))
    if isinstance(axes, str):
        mask = np.zeros(3, bool)
        for ch in axes.lower():
            if ch not in AXES:
                raise ModelError(
                    f"{what}: unknown axis {quote(ch)} in {quote(axes)}; use x, y and z"
                )
            mask[AXES[ch]] = True
        return mask
    if not isinstance(axes, (list, tuple, np.ndarray)):
        raise ModelError(f"{what}: 'fixed' must be true/false or 3 booleans, got {quote(axes)}")
    values = list(axes)
    if len(values) != 3 or not all(isinstance(v, (bool, np.bool_)) for v in values):
        raise ModelError(f"{what}: 'fixed' must be true/false or 3 booleans, got {quote(axes)}")
    return np.array(values, bool)


def array(values: Any, dtype: type, what: str) -> np.ndarray:
    """``values`` as a numpy array of ``dtype``; anything that is not one is a ModelError."""
    try:
        return np.array(values, dtype=dtype)
    except (TypeError, ValueError, OverflowError):
        kind = "integers" if dtype is np.int64 else "booleans" if dtype is bool else "numbers"
        raise ModelError(
            f"{what} must be an array of {kind}, got {type(values).__name__} {quote(values)}"
        ) from None


def column(values: Any, n: int, default: float, dtype: type, what: str) -> np.ndarray:
    """A per-item array of shape (n,) (a scalar fills it; None gives ``default``)."""
    if values is None:
        return np.full(n, default, dtype=dtype)
    arr = array(values, dtype, what)
    if arr.ndim == 0:
        arr = np.full(n, arr.item(), dtype=dtype)
    if arr.shape != (n,):
        raise ModelError(f"{what} must have shape ({n},), got {arr.shape}")
    return arr


def block(values: Any, n: int, dtype: type, what: str) -> np.ndarray:
    """A per-particle array of shape (n, 3) (None gives zeros)."""
    if values is None:
        return np.zeros((n, 3), dtype=dtype)
    arr = array(values, dtype, what)
    if arr.shape != (n, 3):
        raise ModelError(f"{what} must have shape ({n}, 3), got {arr.shape}")
    return arr


def behaviors(values: Any, m: int) -> np.ndarray:
    if values is None:
        return np.zeros(m, np.int8)
    if isinstance(values, np.ndarray) and values.dtype.kind in "iu" and values.shape == (m,):
        if ((values >= 0) & (values <= 2)).all():  # codes already: nothing to translate
            return values.astype(np.int8)
    out = np.empty(m, np.int8)
    values = list(values)
    if len(values) != m:
        raise ModelError(f"springs_behavior must have length {m}")
    for s, v in enumerate(values):
        if isinstance(v, str):
            if v not in BEHAVIORS:
                raise ModelError(
                    f"spring {s}: unknown behavior {quote(v)}; expected one of "
                    + ", ".join(repr(b) for b in BEHAVIORS)
                )
            out[s] = BEHAVIORS.index(v)
        else:
            if int(v) not in (0, 1, 2):
                raise ModelError(f"spring {s}: unknown behavior code {quote(v)}")
            out[s] = int(v)
    return out


def is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def number(value: Any, what: str) -> float:
    if not is_number(value):
        raise ModelError(f"{what} must be a number, got {quote(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ModelError(f"{what} must be a finite number, got {quote(value)}") from None
    if not math.isfinite(x):
        raise ModelError(f"{what} must be a finite number, got {quote(value)}")
    return x


def vec3(value: Any, what: str) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ModelError(f"{what} must be 3 finite numbers, got {quote(value)}")
    try:
        return np.array([number(v, what) for v in value], float)
    except ModelError:
        raise ModelError(f"{what} must be 3 finite numbers, got {quote(value)}") from None


def index(value: Any, what: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise ModelError(f"{what} must be an integer index, got {quote(value)}")
    return int(value)


def text(value: Any, what: str) -> str:
    """A string that every file format can hold: valid Unicode (no lone surrogates).

    The string is data, kept as it is; each writer escapes it for its format.
    """
    if not isinstance(value, str):
        raise ModelError(f"{what} must be a string, got {quote(value)}")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise ModelError(f"{what} must be valid Unicode text, got {quote(value)}") from None
    return value


#: The largest magnitude a coordinate difference, force or stiffness may have: the
#: solver squares lengths and forces (norms, energies), and the square of anything
#: larger overflows to infinity.
LARGEST = float(np.sqrt(np.finfo(float).max))
#: The smallest length a rest length may be: a length up to :data:`LARGEST` divided by
#: it (a strain, a stiffness EA / L) stays below the float range.
SMALLEST = 1.0 / LARGEST


def norms(vectors: np.ndarray) -> np.ndarray:
    """Row norms of ``vectors (k, 3)``, infinite only where the norm itself is.

    The plain ``np.linalg.norm`` (so lengths are the same bits as elsewhere), and
    where squaring overflowed, the norm recomputed on the rows scaled by their
    largest component.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.linalg.norm(vectors, axis=1)
        wrong = ~np.isfinite(out) & np.isfinite(vectors).all(axis=1)
        if wrong.any():
            v = vectors[wrong]
            peak = np.abs(v).max(axis=1)
            out[wrong] = peak * np.linalg.norm(v / peak[:, None], axis=1)
    return out


def add_load(loads: np.ndarray, i: int, force: np.ndarray, what: str) -> None:
    """``loads[i] += force``, refusing a sum beyond the float range."""
    with np.errstate(over="ignore", invalid="ignore"):
        total = loads[i] + force
    if not np.isfinite(total).all():
        raise ModelError(f"{what}: the loads on particle {i} add up to more than the float range")
    loads[i] = total


def force_density_exclusive(s: int, given: dict[str, Any]) -> None:
    """Raise naming the first of ``given`` (stiffness, EA, rest_length) that is not None."""
    for key, value in given.items():
        if value is not None:
            raise ModelError(
                f"spring {s}: 'force_density' is exclusive with {key!r} "
                f"(a force-density spring has force q·l and no rest length), "
                f"got {key}={quote(value)}"
            )


def check_drag(drag: float) -> float:
    """A drag coefficient must be a finite number >= 0."""
    value = number(drag, "drag")
    if value < 0:
        raise ModelError(f"drag must be a finite number >= 0, got {drag!r}")
    return value


MAX_DT = 1e30  # dt² multiplies stiffnesses in the implicit step: keep it far from overflow


def check_dt(dt: float) -> float:
    """A time step must be a finite number > 0 and at most ``MAX_DT``.

    The implicit step works with ``dt²`` times stiffnesses and ``masses / dt²``; the
    bound keeps both finite for every model the model checks admit.
    """
    value = number(dt, "dt")
    if value <= 0:
        raise ModelError(f"dt must be a finite number > 0, got {dt!r}")
    if value > MAX_DT:
        raise ModelError(f"dt must be at most {MAX_DT:g} (its square enters the step), got {dt!r}")
    return value


def check_count(value: int, name: str) -> int:
    """An integer >= 1 (``max_substeps``, ``record_every``), else :class:`ModelError`."""
    if (
        isinstance(value, (bool, np.bool_))
        or not isinstance(value, (int, np.integer))
        or int(value) < 1
    ):
        raise ModelError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)
