"""Force-density nets: the benchmark problems of design by goals.

A spring given by its force density q carries q·l; a net of them is linear, and
its form is one solve of the q-weighted Laplacian (see
:mod:`funicular.solvers.force_density`).
"""

from __future__ import annotations

import numpy as np

from ..model import Model
from ._common import _count, _positive, check_size


def _square_grid(n: int, size: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """Nodes (n², 3), edges (m, 2), the (n, n) index and the quad faces of a flat square grid."""
    t = np.linspace(0.0, float(size), n)
    x, y = np.meshgrid(t, t, indexing="ij")
    positions = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    index = np.arange(n * n).reshape(n, n)
    ends = np.concatenate(
        [
            np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()]),
            np.column_stack([index[:-1, :].ravel(), index[1:, :].ravel()]),
        ]
    )
    faces = np.column_stack(
        [index[:-1, :-1].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel(),
         index[:-1, 1:].ravel()]
    )  # fmt: skip
    return positions, ends, index, [tuple(f) for f in faces.tolist()]


def cable_net(
    n: int = 11,
    *,
    size: float = 10.0,
    lift: float = 5.0,
    boundary_force: float = 20.0,
    interior_force: float = 1.0,
) -> Model:
    """A prestressed cable net of force-density springs: jax_fdm's documented example.

    A ``size`` × ``size`` square grid of ``n`` × ``n`` nodes held at its four
    corners, two opposite ones raised by ``lift``; every cable has the force
    density of its target force over its drawn length (``boundary_force`` on the
    edge cables, group ``boundary``; ``interior_force`` inside, group
    ``interior``). No weight: the net is a state of prestress, a saddle. The
    optimisation benchmark (``benchmarks/bench_optimize.py``) asks the boundary
    cables for their force and the interior ones for their length.

    >>> m = cable_net()
    >>> m.n_particles, m.n_springs, m.is_force_density
    (121, 220, True)
    """
    n = _count(n, 3, "a cable net's nodes per side n")
    check_size(n * n, 2 * n * (n - 1))
    size = _positive(size, "size")
    positions, ends, index, faces = _square_grid(n, size)
    corners = [index[0, 0], index[0, -1], index[-1, 0], index[-1, -1]]
    fixed = np.zeros((n * n, 3), bool)
    fixed[corners] = True
    positions[[index[0, 0], index[-1, -1]], 2] = float(lift)
    rim = np.zeros(n * n, bool)
    rim[np.concatenate([index[0], index[-1], index[:, 0], index[:, -1]])] = True
    boundary = rim[ends].all(axis=1)
    spacing = size / (n - 1)
    q = np.where(boundary, float(boundary_force), float(interior_force)) / spacing
    return Model(
        positions=positions,
        masses=np.zeros(n * n),
        fixed=fixed,
        springs_ends=ends,
        springs_force_density=q,
        springs_groups=np.where(boundary, "boundary", "interior").tolist(),
        faces=faces,
        name="cable net",
    )


def compression_grid(
    n: int = 11,
    *,
    size: float = 10.0,
    load: float = -0.1,
    force_density: float = -1.0,
) -> Model:
    """A compression grid of force-density springs standing up under point loads.

    A ``size`` × ``size`` square grid of ``n`` × ``n`` nodes supported (all axes)
    along its whole boundary, a point load ``load`` (along z) on every free node
    and every member at ``force_density`` (negative: a strut). The shape-matching
    benchmark asks it for the form that random force densities make.

    >>> m = compression_grid(5)
    >>> m.n_particles, int(m.fixed.all(axis=1).sum()), m.is_force_density
    (25, 16, True)
    """
    n = _count(n, 3, "a compression grid's nodes per side n")
    check_size(n * n, 2 * n * (n - 1))
    size = _positive(size, "size")
    positions, ends, index, faces = _square_grid(n, size)
    fixed = np.zeros((n * n, 3), bool)
    fixed[np.concatenate([index[0], index[-1], index[:, 0], index[:, -1]])] = True
    loads = np.zeros((n * n, 3))
    loads[~fixed.any(axis=1), 2] = float(load)
    return Model(
        positions=positions,
        masses=np.zeros(n * n),
        fixed=fixed,
        loads=loads,
        springs_ends=ends,
        springs_force_density=np.full(len(ends), float(force_density)),
        faces=faces,
        name="compression grid",
    )
