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
        "rest_length": model.springs_rest_lengths[rows],
        "stiffness": model.springs_stiffness[rows],  # NaN where EA gives it
        "EA": model.springs_EA[rows],
    }
    return AxialSprings(_springs(model, rows), rows, law)


def _springs(model, rows: np.ndarray) -> Springs:
    return Springs(
        ends=np.ascontiguousarray(model.springs_ends[rows]),
        k=np.ascontiguousarray(model.springs_k[rows]),
        rest_lengths=np.ascontiguousarray(model.springs_rest_lengths[rows]),
        behavior=np.ascontiguousarray(model.springs_behavior[rows]),
        damping=np.ascontiguousarray(model.springs_damping[rows]),
    )
