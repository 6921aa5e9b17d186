"""Generated nets to draw from: flat grids, radial nets, chains, and the empty model.

Each net starts unstressed: every rest length is the drawn length times
``rest_scale``; gravity acts along -z. :func:`net` makes one by kind
(:data:`NETS`), as the live viewer's *Create* does. Sizes are checked like the
other builders' (whole counts, and the one size rule of every builder,
:func:`~funicular.examples._common.check_size`; finite positive lengths).

>>> m = net("grid", nx=3, ny=2, spacing=1.0)
>>> m.n_particles, m.n_springs
(6, 7)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ModelError
from ..model import Model
from ._common import _count, _positive, check_size

__all__ = [
    "NETS",
    "SUPPORTS",
    "chain_net",
    "empty_model",
    "grid_net",
    "net",
    "radial_net",
]

#: The nets :func:`net` makes (the viewer's *Create*), and the supports each may start with.
NETS = ("empty", "grid", "radial", "chain")
SUPPORTS = ("none", "corners", "edges", "ends")
_GRAVITY = (0.0, 0.0, -9.81)


def empty_model() -> Model:
    """A model with nothing in it (gravity along -z), to draw into."""
    return Model(
        positions=np.zeros((0, 3)),
        springs_ends=np.zeros((0, 2), np.int64),
        gravity=_GRAVITY,
        name="drawing",
    )


def _net(positions, ends, fixed, mass, stiffness, rest_scale, name, faces=None) -> Model:
    mass = _positive(mass, "mass", zero=True)
    stiffness = _positive(stiffness, "stiffness")
    rest_scale = _positive(rest_scale, "rest length scale")
    ends = np.asarray(ends, np.int64).reshape(-1, 2)
    lengths = np.linalg.norm(positions[ends[:, 1]] - positions[ends[:, 0]], axis=1)
    return Model(
        positions=positions,
        masses=np.full(len(positions), mass),
        fixed=fixed,
        springs_ends=ends,
        springs_stiffness=np.full(len(ends), stiffness),
        springs_rest_lengths=lengths * rest_scale,
        gravity=_GRAVITY,
        faces=faces,
        name=name,
    )


def grid_net(
    nx: int = 10,
    ny: int = 10,
    spacing: float = 1.0,
    *,
    supports: str = "none",
    mass: float = 1.0,
    stiffness: float = 1e3,
    rest_scale: float = 1.0,
) -> Model:
    """A flat rectangular net of ``nx`` × ``ny`` particles in the plane z = 0.

    Particle ``r * nx + c`` sits at (c·spacing, r·spacing, 0); springs join
    neighbours along x, then along y: ``ny (nx - 1) + nx (ny - 1)`` of them.
    ``supports``: "none", "corners" (the four corners) or "edges" (the boundary).

    >>> m = grid_net(10, 10)
    >>> m.n_particles, m.n_springs
    (100, 180)
    """
    nx = _count(nx, 2, "grid: nx")
    ny = _count(ny, 2, "grid: ny")
    check_size(nx * ny, ny * (nx - 1) + nx * (ny - 1))
    spacing = _positive(spacing, "grid: spacing")
    _supports(supports, ("none", "corners", "edges"), "grid")
    index = np.arange(nx * ny).reshape(ny, nx)
    r, c = np.divmod(np.arange(nx * ny), nx)
    positions = np.column_stack([c * spacing, r * spacing, np.zeros(nx * ny)])
    ends = np.concatenate(
        [
            np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()]),
            np.column_stack([index[:-1, :].ravel(), index[1:, :].ravel()]),
        ]
    )
    fixed = np.zeros((nx * ny, 3), bool)
    if supports == "corners":
        fixed[[index[0, 0], index[0, -1], index[-1, 0], index[-1, -1]]] = True
    elif supports == "edges":
        fixed[(r == 0) | (r == ny - 1) | (c == 0) | (c == nx - 1)] = True
    faces = np.column_stack(
        [index[:-1, :-1].ravel(), index[:-1, 1:].ravel(), index[1:, 1:].ravel(),
         index[1:, :-1].ravel()]
    )  # fmt: skip
    name = f"{nx}x{ny} grid"
    return _net(positions, ends, fixed, mass, stiffness, rest_scale, name, faces.tolist())


def radial_net(
    rings: int = 5,
    spokes: int = 12,
    radius: float = 5.0,
    *,
    supports: str = "edges",
    mass: float = 1.0,
    stiffness: float = 1e3,
    rest_scale: float = 1.0,
) -> Model:
    """A polar net: a centre particle, ``rings`` rings of ``spokes`` particles each.

    Particle 0 is the centre; ring k (1..rings, radius k·radius/rings) holds
    particles ``1 + (k - 1) spokes .. k spokes``. Springs run along each spoke
    (centre outwards) and around each ring. ``supports``: "none" or "edges"
    (the outer ring).

    >>> m = radial_net(3, 8)
    >>> m.n_particles, m.n_springs
    (25, 48)
    """
    rings = _count(rings, 1, "radial net: rings")
    spokes = _count(spokes, 3, "radial net: spokes")
    check_size(1 + rings * spokes, 2 * rings * spokes)
    radius = _positive(radius, "radial net: radius")
    _supports(supports, ("none", "edges"), "radial net")
    angle = 2 * np.pi * np.arange(spokes) / spokes
    k = np.repeat(np.arange(1, rings + 1), spokes)
    a = np.tile(angle, rings)
    ring_xyz = np.column_stack([k * radius / rings * np.cos(a), k * radius / rings * np.sin(a),
                                np.zeros(len(k))])  # fmt: skip
    positions = np.vstack([np.zeros((1, 3)), ring_xyz])
    index = 1 + np.arange(rings * spokes).reshape(rings, spokes)
    inner = np.vstack([np.zeros((1, spokes), np.int64), index[:-1]])
    spoke_ends = np.column_stack([inner.ravel(), index.ravel()])
    ring_ends = np.column_stack([index.ravel(), np.roll(index, -1, axis=1).ravel()])
    fixed = np.zeros((len(positions), 3), bool)
    if supports == "edges":
        fixed[index[-1]] = True
    name = f"radial net {rings}x{spokes}"
    return _net(positions, np.vstack([spoke_ends, ring_ends]), fixed, mass, stiffness,
                rest_scale, name)  # fmt: skip


def chain_net(
    n: int = 10,
    span: float = 10.0,
    *,
    supports: str = "ends",
    mass: float = 1.0,
    stiffness: float = 1e3,
    rest_scale: float = 1.0,
) -> Model:
    """A straight chain of ``n`` springs along x over ``span``; ``supports``: "ends" or "none".

    >>> chain_net(4).n_particles, chain_net(4).n_springs
    (5, 4)
    """
    n = _count(n, 1, "chain: n")
    check_size(n + 1, n)
    span = _positive(span, "chain: span")
    _supports(supports, ("none", "ends"), "chain")
    positions = np.column_stack([np.linspace(0, span, n + 1), np.zeros((n + 1, 2))])
    ends = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    fixed = np.zeros((n + 1, 3), bool)
    if supports == "ends":
        fixed[[0, -1]] = True
    return _net(positions, ends, fixed, mass, stiffness, rest_scale, f"chain of {n} springs")


def net(kind: str, **parameters: Any) -> Model:
    """The generated net ``kind`` (one of :data:`NETS`) with ``parameters``."""
    builders = {"grid": grid_net, "radial": radial_net, "chain": chain_net}
    if kind == "empty":
        if parameters:
            raise ModelError(f"an empty model takes no parameters, got {sorted(parameters)}")
        return empty_model()
    if kind not in builders:
        raise ModelError(
            f"unknown net {kind!r}; expected one of " + ", ".join(repr(k) for k in NETS)
        )
    try:
        return builders[kind](**parameters)
    except TypeError as exc:
        raise ModelError(f"{kind}: {exc}") from None


def _supports(value: Any, allowed: Sequence[str], what: str) -> None:
    if value not in allowed:
        raise ModelError(
            f"{what}: supports must be one of " + ", ".join(repr(a) for a in allowed)
            + f", got {value!r}"
        )  # fmt: skip
