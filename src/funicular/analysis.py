"""Analysis: quantities that are functions of (model, positions).

Forces are positive in tension. Reactions are the forces the supports exert
on the particles, per restrained axis (zero on free axes), so that reactions
plus applied loads sum to zero for a structure in equilibrium.

Examples
--------
>>> from funicular import solve
>>> from funicular.examples import chain
>>> from funicular.analysis import reactions_balance
>>> model = chain(n=10, stiffness=1e5)
>>> r = solve(model)
>>> bool(reactions_balance(model, r.positions) < 1e-9)
True
"""

from __future__ import annotations

import numpy as np

from .assembly import springs_vectors
from .elements import element_sets, internal_forces
from .errors import ModelError
from .model import Model

__all__ = [
    "STATES",
    "springs_lengths",
    "springs_extensions",
    "springs_strains",
    "springs_forces",
    "springs_states",
    "particles_residuals",
    "particles_reactions",
    "reactions_balance",
    "load_scale",
    "load_path",
    "standing_datum",
    "standing_positions",
    "standing_loads",
    "vertical_axis",
    "reference_height",
    "forces_summary",
    "standing_model",
]

STATES = ("tension", "compression", "slack")


def springs_lengths(model: Model, positions: np.ndarray) -> np.ndarray:
    """(m,) current spring lengths."""
    return springs_vectors(positions, model.springs_ends)[1]


def springs_extensions(model: Model, positions: np.ndarray) -> np.ndarray:
    """(m,) length minus rest length."""
    return springs_lengths(model, positions) - model.springs_rest_lengths


def springs_strains(model: Model, positions: np.ndarray) -> np.ndarray:
    """(m,) engineering strain (length - rest length) / rest length."""
    return springs_extensions(model, positions) / model.springs_rest_lengths


def springs_forces(model: Model, positions: np.ndarray) -> np.ndarray:
    """(m,) axial forces, + tension, - compression, 0 for slack cables / struts: each
    element set stored in the spring table reports its members' forces."""
    stored = [s for s in element_sets(model) if s.index is not None]
    if len(stored) == 1 and len(stored[0]) == model.n_springs:
        return stored[0].member_forces(positions)  # one kind: the whole table in order
    out = np.zeros(model.n_springs)
    for elements in stored:
        out[elements.index] = elements.member_forces(positions)
    return out


def springs_states(
    model: Model, positions: np.ndarray, forces: np.ndarray | None = None
) -> np.ndarray:
    """(m,) state names: ``tension``, ``compression`` or ``slack``.

    A spring is slack when it carries no force: a ``tension_only`` spring shorter
    than its rest length, a ``compression_only`` one longer, or any spring at
    exactly its rest length.
    """
    f = springs_forces(model, positions) if forces is None else forces
    out = np.full(len(f), "slack", dtype=object)
    out[f > 0] = "tension"
    out[f < 0] = "compression"
    return out


def _net_forces(model: Model, positions: np.ndarray) -> np.ndarray:
    return internal_forces(model, positions) + model.external_forces


def particles_residuals(model: Model, positions: np.ndarray) -> np.ndarray:
    """(n, 3) out-of-balance force on free dofs (zero on restrained ones)."""
    return np.where(model.fixed, 0.0, _net_forces(model, positions))


def particles_reactions(model: Model, positions: np.ndarray) -> np.ndarray:
    """(n, 3) support reactions on restrained dofs (zero on free ones)."""
    return np.where(model.fixed, -_net_forces(model, positions), 0.0)


def load_scale(model: Model) -> float:
    """The total applied load Σ |m_i g + P_i| that residuals are measured against.

    A model with no load at all (a pure state of self-stress) is measured against
    its largest spring force in the drawn position instead, and against 1 when that
    is zero too (nothing to balance).
    """
    forces = model.external_forces
    peak = float(np.abs(forces).max(initial=0.0))
    w = peak * float(np.sum(np.linalg.norm(forces / peak, axis=1))) if peak > 0 else 0.0
    if w > 0:
        return w
    if model.n_springs:
        largest = float(np.abs(springs_forces(model, model.positions)).max())
        if largest > 0:
            return largest
    return 1.0


def reactions_balance(model: Model, positions: np.ndarray) -> float:
    """|Σ reactions + Σ loads| / total load: zero (to round-off) in equilibrium.

    The reactions come from the spring forces at the supports alone, so this
    measures how well the supports carry what the structure is loaded with.
    """
    total = particles_reactions(model, positions).sum(axis=0) + model.external_forces.sum(axis=0)
    return float(np.linalg.norm(total) / load_scale(model))


def load_path(model: Model, positions: np.ndarray) -> float:
    """Σ |N| · l over the springs (force × length), a measure of material need."""
    lengths = springs_lengths(model, positions)
    return float(np.sum(np.abs(springs_forces(model, positions)) * lengths))


def reference_height(model: Model, positions: np.ndarray, axis: int = 2) -> float:
    """The supports' level: mean height of the particles restrained along ``axis``.

    Falls back to the mean of the restrained particles, then of all particles.
    """
    mask = model.fixed[:, axis]
    if not mask.any():
        mask = model.fixed.any(axis=1)
    if not mask.any():
        mask = np.ones(model.n_particles, bool)
    return float(positions[mask, axis].mean())


def standing_datum(model: Model, positions: np.ndarray, axis: int | None = None) -> float:
    """The ground of the standing form: the height of the highest support.

    Heights are along ``axis`` (default :func:`vertical_axis`), "highest" against
    gravity. The supports are the particles restrained along that axis (else on
    any axis, else every particle). Mirrored about this plane, a support on it
    stays exactly where it is.

    >>> from funicular.examples import chain
    >>> m = chain(4)
    >>> x = m.positions.copy()
    >>> x[4, 2] = -1.0   # one support lower than the other
    >>> standing_datum(m, x)
    0.0
    """
    axis = vertical_axis(model) if axis is None else axis
    mask = model.fixed[:, axis]
    if not mask.any():
        mask = model.fixed.any(axis=1)
    if not mask.any():
        mask = np.ones(model.n_particles, bool)
    heights = np.asarray(positions, float)[mask, axis]
    if not len(heights):
        return 0.0
    up = -1.0 if model.gravity[axis] > 0 else 1.0  # gravity along +axis: "up" is -axis
    return float(up * np.max(up * heights))


def standing_positions(
    model: Model,
    positions: np.ndarray,
    axis: int | None = None,
    datum: float | None = None,
) -> np.ndarray:
    """The inverted (standing) form: mirror vertically about its ground.

    ``z -> 2 z_0 - z``, with z the axis of the largest gravity component (default)
    and z_0 the ``datum`` (default :func:`standing_datum`, the highest support's
    height, so that the supports on it stay where they are). Under the same
    downward loads every tension of the hanging form becomes the same compression
    of the standing one (Hooke's inversion). Loads across that axis do not invert
    so: the standing form is in equilibrium with their horizontal parts reversed
    (see :func:`standing_loads`).

    >>> from funicular.examples import chain
    >>> m = chain(4)
    >>> up = standing_positions(m, m.positions - [0.0, 0.0, 1.0] * ~m.fixed)
    >>> up[:, 2].tolist()
    [0.0, 1.0, 1.0, 1.0, 0.0]
    """
    axis = vertical_axis(model) if axis is None else axis
    if datum is None:
        z_ref = standing_datum(model, positions, axis)
    else:
        z_ref = float(datum)
        if not np.isfinite(z_ref):
            raise ModelError(f"the standing form's datum must be a finite number, got {datum!r}")
    out = np.array(positions, dtype=float, copy=True)
    out[:, axis] = 2.0 * z_ref - out[:, axis]
    return out


def vertical_axis(model: Model) -> int:
    """The axis of the largest gravity component (z when there is no gravity)."""
    return int(np.argmax(np.abs(model.gravity))) if np.any(model.gravity) else 2


def standing_loads(model: Model, axis: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Gravity (3,) and point loads (n, 3) under which the standing form is in equilibrium.

    Mirroring the hanging form vertically and negating every member force keeps
    each node in balance only if the loads' vertical parts stay and their
    horizontal parts are reversed: a chain pulled to the right stands as an arch
    pushed to the left. For loads along gravity (the usual case) nothing changes.

    >>> from funicular.examples import chain
    >>> m = chain(4).with_added_load(2, [1.0, 0.0, -2.0])
    >>> g, p = standing_loads(m)
    >>> g.tolist(), p[2].tolist()
    ([0.0, 0.0, -9.81], [-1.0, 0.0, -2.0])
    """
    axis = vertical_axis(model) if axis is None else axis
    flip = -np.ones(3)
    flip[axis] = 1.0
    return model.gravity * flip + 0.0, model.loads * flip + 0.0


def forces_summary(forces: np.ndarray) -> dict[str, float | int]:
    """Counts and extremes of a force array: tension / compression / slack."""
    return {
        "tension": int(np.sum(forces > 0)),
        "compression": int(np.sum(forces < 0)),
        "slack": int(np.sum(forces == 0)),
        "max_tension": float(forces.max(initial=0.0)),
        "max_compression": max(0.0, float(-forces.min(initial=0.0))),
    }


def standing_model(
    model: Model, positions: np.ndarray, axis: int | None = None, datum: float | None = None
) -> Model:
    """The inverted model: in equilibrium at the standing form with every force negated.

    Positions are :func:`standing_positions` (about ``datum``); each spring keeps its stiffness k
    (given explicitly, also where EA was) and gets the rest length 2 l - L, so
    that its force k (l - L') is minus the hanging one; tension-only springs
    become compression-only and vice versa. Supports are kept; loads are
    :func:`standing_loads` (the same, but for horizontal parts, which reverse).

    >>> from funicular import solve
    >>> from funicular.examples import chain
    >>> m = chain(6)
    >>> r = solve(m)
    >>> up = standing_model(m, r.positions)
    >>> bool(np.allclose(springs_forces(up, up.positions), -r.forces))
    True
    """
    lengths = springs_lengths(model, positions)
    behavior = model.springs_behavior.copy()
    behavior[model.springs_behavior == 1] = 2
    behavior[model.springs_behavior == 2] = 1
    gravity, loads = standing_loads(model, axis)
    return model.replace(
        validate=False,  # as the hanging model was checked
        positions=standing_positions(model, positions, axis, datum),
        springs_stiffness=model.springs_k.astype(float),
        springs_EA=np.full(model.n_springs, np.nan),
        springs_rest_lengths=2.0 * lengths - model.springs_rest_lengths,
        springs_behavior=behavior,
        gravity=gravity,
        loads=loads,
        name=f"{model.name} (standing)" if model.name else "standing form",
    )
