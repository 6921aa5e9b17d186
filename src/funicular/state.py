"""The state: an immutable snapshot of the particles in time."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["State", "initial_state"]


class State(NamedTuple):
    """Positions (n, 3), velocities (n, 3) and time (s).

    The arrays are read-only so that a state handed to a plot, an export or
    another thread never changes under it.
    """

    positions: np.ndarray
    velocities: np.ndarray
    time: float = 0.0

    @classmethod
    def of(
        cls, positions: np.ndarray, velocities: np.ndarray | None = None, time: float = 0.0
    ) -> State:
        """A state holding read-only copies of the arrays."""
        p = np.array(positions, dtype=float)
        v = np.zeros_like(p) if velocities is None else np.array(velocities, dtype=float)
        p.setflags(write=False)
        v.setflags(write=False)
        return cls(p, v, float(time))


def initial_state(model) -> State:
    """The model at rest in its drawn position at t = 0."""
    return State.of(model.positions)
