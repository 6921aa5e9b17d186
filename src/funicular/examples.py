"""Built-in models: parametrised builders with the paper's values as defaults.

Each builder returns a :class:`~funicular.model.Model`; :data:`EXAMPLES`
maps the command-line names to builders and one-line descriptions.

>>> from funicular.examples import build
>>> build("grid-25").n_particles
676
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .errors import ModelError
from .model import Model

__all__ = ["EXAMPLES", "build", "chain", "grid"]


def chain(
    n: int = 10,
    *,
    rest_length: float = 1.2,
    span: float = 10.0,
    rise: float = 0.0,
    mass: float = 1.0,
    stiffness: float = 1e4,
    gravity: float = 9.81,
) -> Model:
    """A hanging chain of ``n`` springs and ``n - 1`` equal masses, drawn straight.

    The left support is at the origin, the right one at (``span``, 0, ``rise``).
    Every spring has rest length ``rest_length`` and stiffness ``stiffness``.

    >>> chain(4).n_particles, chain(4).n_springs
    (5, 4)
    """
    if int(n) < 1:
        raise ModelError(f"a chain needs n >= 1 springs, got {n!r}")
    n = int(n)
    t = np.linspace(0.0, 1.0, n + 1)
    positions = np.zeros((n + 1, 3))
    positions[:, 0] = t * span
    positions[:, 2] = t * rise
    fixed = np.zeros((n + 1, 3), bool)
    fixed[[0, -1]] = True
    masses = np.full(n + 1, float(mass))
    masses[[0, -1]] = 0.0
    ends = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    return Model(
        positions=positions,
        masses=masses,
        fixed=fixed,
        springs_ends=ends,
        springs_stiffness=np.full(n, float(stiffness)),
        springs_rest_lengths=np.full(n, float(rest_length)),
        gravity=(0.0, 0.0, -float(gravity)),
        name=f"chain of {n} springs",
    )


def grid(
    n: int = 26,
    *,
    spacing: float = 1.0,
    mass: float = 1.0,
    stiffness: float = 1e4,
    inset: int = 4,
    supports: Sequence[tuple[int, int]] | None = None,
    gravity: float = 9.81,
) -> Model:
    """A flat square grid of ``n`` × ``n`` particles joined by edge springs.

    Supported (all axes) at the nodes ``inset`` squares in from the edges near
    each corner, or at the given ``(row, column)`` nodes. Rest lengths equal
    the spacing, so the grid starts unstressed and flat.

    >>> m = grid(5, inset=1)
    >>> m.n_particles, m.n_springs, int(m.fixed.all(axis=1).sum())
    (25, 40, 4)
    """
    n = int(n)
    if n < 2:
        raise ModelError(f"a grid needs n >= 2 particles per side, got {n!r}")
    ij = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), axis=-1).reshape(-1, 2)
    positions = np.zeros((n * n, 3))
    positions[:, :2] = ij * float(spacing)
    index = np.arange(n * n).reshape(n, n)
    ends = np.concatenate(
        [
            np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()]),
            np.column_stack([index[:-1, :].ravel(), index[1:, :].ravel()]),
        ]
    )
    if supports is None:
        a, b = int(inset), n - 1 - int(inset)
        supports = [(a, a), (a, b), (b, a), (b, b)]
    fixed = np.zeros((n * n, 3), bool)
    for r, c in supports:
        if not (0 <= r < n and 0 <= c < n):
            raise ModelError(f"support node ({r}, {c}) is outside the {n}×{n} grid")
        fixed[index[r, c]] = True
    faces = np.column_stack(
        [index[:-1, :-1].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel(), index[:-1, 1:].ravel()]
    )
    return Model(
        positions=positions,
        masses=np.full(n * n, float(mass)),
        fixed=fixed,
        springs_ends=ends,
        springs_stiffness=np.full(len(ends), float(stiffness)),
        springs_rest_lengths=np.full(len(ends), float(spacing)),
        gravity=(0.0, 0.0, -float(gravity)),
        faces=[tuple(f) for f in faces.tolist()],
        name=f"{n - 1}x{n - 1} grid",
    )


EXAMPLES: dict[str, tuple[Callable[..., Model], str, dict[str, Any]]] = {
    "chain-40": (chain, "40 equal masses on springs between two supports (Fig. 2)", {"n": 41}),
    "grid-25": (grid, "25×25 squares hung at four nodes four squares in from the corners (Fig. 7)", {}),
}


def build(name: str, **params: Any) -> Model:
    """Build the example called ``name`` with ``params`` overriding its defaults."""
    if name not in EXAMPLES:
        known = ", ".join(sorted(EXAMPLES))
        raise ModelError(f"unknown example {name!r}; the examples are: {known}")
    builder, _, defaults = EXAMPLES[name]
    model = builder(**{**defaults, **params})
    model.name = name
    return model
