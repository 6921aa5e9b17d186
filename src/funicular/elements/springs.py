"""Axial springs: elastic, tension-only (cables) and compression-only (struts).

A spring from particle i to j of stiffness k (or EA / L) and rest length L carries the
axial force N = k (l − L), + tension; a tension-only spring shorter than L and a
compression-only one longer than L are slack (N = 0). Its energy is ½ k (l − L)², not
convex where the spring is shorter than its rest length. The model file's ``springs``
block holds them (``stiffness`` or ``EA``, ``rest_length``, ``behavior``); in memory they
are the rows of the model's spring table without a force density.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .._validate import LARGEST, SMALLEST
from ..assembly import Springs
from ..errors import ModelError
from .base import AxialMembers, _first_of

__all__ = ["AxialSprings", "springs_set"]


class AxialSprings(AxialMembers):
    """The model's axial springs (:class:`~funicular.elements.base.AxialMembers`)."""

    kind: ClassVar[str] = "spring"
    convex = False

    @staticmethod
    def check_table(model, sl: slice, offset: int) -> None:
        """Its rows of ``model``'s spring table (within ``sl``, numbered from ``offset``):
        exactly one of stiffness and EA, finite and > 0; a rest length finite, > 0 and not
        below the smallest length."""
        _check_laws(model, sl, offset)
        _check_rest_lengths(model, sl, offset)


def springs_set(model, rows: np.ndarray) -> AxialSprings:
    """The springs at ``rows`` of ``model``'s spring table, as an element set."""
    law = {
        "rest_length": _at(model.springs_rest_lengths, rows, model),
        "stiffness": _at(model.springs_stiffness, rows, model),  # NaN where EA gives it
        "EA": _at(model.springs_EA, rows, model),
    }
    return AxialSprings(_springs(model, rows), rows, law)


def _at(values: np.ndarray, rows: np.ndarray, model) -> np.ndarray:
    """``values[rows]``, contiguous: the model's own (read-only) array where ``rows`` are
    all of its springs (ascending, as a mask's rows are), no copy."""
    return np.ascontiguousarray(values if len(rows) == model.n_springs else values[rows])


def _springs(model, rows: np.ndarray) -> Springs:
    """The spring-kernel arrays (:class:`~funicular.assembly.Springs`) of ``rows``."""
    return Springs(
        ends=_at(model.springs_ends, rows, model),
        k=_at(model.springs_k, rows, model),
        rest_lengths=_at(model.springs_rest_lengths, rows, model),
        behavior=_at(model.springs_behavior, rows, model),
        damping=_at(model.springs_damping, rows, model),
    )


def _check_laws(model, sl: slice, offset: int) -> None:
    """An ordinary spring gives exactly one of k and EA, finite and > 0."""
    by_q = ~np.isnan(model.springs_force_density[sl])
    k, ea = model.springs_stiffness[sl], model.springs_EA[sl]
    both = ~by_q & ~np.isnan(k) & ~np.isnan(ea)
    neither = ~by_q & np.isnan(k) & np.isnan(ea)
    for mask, word in ((both, "both"), (neither, "neither")):
        if mask.any():
            s = _first_of(mask)
            raise ModelError(
                f"spring {s + offset}: give exactly one of 'stiffness' and 'EA', got {word}"
            )
    for values, label in ((k, "stiffness"), (ea, "EA")):
        bad = ~np.isnan(values) & ~(np.isfinite(values) & (values > 0))
        if bad.any():
            s = _first_of(bad)
            raise ModelError(
                f"spring {s + offset}: {label} must be finite and > 0, got {values[s]}"
            )


def _check_rest_lengths(model, sl: slice, offset: int) -> None:
    """Finite and > 0, and not below :data:`SMALLEST`: the strain l / L - 1 stays finite."""
    by_q = ~np.isnan(model.springs_force_density[sl])
    rest = model.springs_rest_lengths[sl]
    tiny = ~by_q & (rest > 0) & (rest < SMALLEST)
    if tiny.any():
        s = _first_of(tiny)
        raise ModelError(
            f"spring {s + offset}: rest length {rest[s]:.6g} is below {SMALLEST:.3g}, the "
            f"smallest a length may be (a length up to {LARGEST:.3g} divided by it overflows)"
        )
    bad = ~by_q & ~(np.isfinite(rest) & (rest > 0))
    if bad.any():
        s = _first_of(bad)
        defaulted = getattr(model, "_rest_defaulted", None)
        from_distance = defaulted is not None and len(defaulted) == model.n_springs
        coincide = from_distance and bool(defaulted[s + offset]) and rest[s] == 0
        hint = " (its ends coincide: give rest_length)" if coincide else ""
        raise ModelError(
            f"spring {s + offset}: rest length must be finite and > 0, got {rest[s]}{hint}"
        )
