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

from ..assembly import Springs
from .base import AxialMembers

__all__ = ["AxialSprings", "springs_set"]


class AxialSprings(AxialMembers):
    """The model's axial springs (:class:`~funicular.elements.base.AxialMembers`)."""

    kind: ClassVar[str] = "spring"
    convex = False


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
