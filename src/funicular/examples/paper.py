"""The paper's structures (Kilian & Ochsendorf, Figs. 2-9) as parametrised builders.

Each builder returns a :class:`~funicular.model.Model` drawn in its start position;
the solver finds the hanging form. Defaults are the paper's values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from ..errors import ModelError, quote
from ..model import Model
from ._common import _count, _positive, check_size


def chain(
    n: int = 10,
    *,
    rest_length: float = 1.2,
    span: float = 10.0,
    rise: float = 0.0,
    mass: float = 1.0,
    stiffness: float = 1e4,
    gravity: float = 9.81,
    planar: bool = False,
) -> Model:
    """A hanging chain of ``n`` springs and ``n - 1`` equal masses, drawn straight.

    The left support is at the origin, the right one at (``span``, 0, ``rise``).
    Every spring has rest length ``rest_length`` and stiffness ``stiffness``.
    With ``planar`` the free particles are restrained along y.

    >>> chain(4).n_particles, chain(4).n_springs
    (5, 4)
    """
    n = _count(n, 1, "a chain's spring count n")
    check_size(n + 1, n)
    t = np.linspace(0.0, 1.0, n + 1)
    positions = np.zeros((n + 1, 3))
    positions[:, 0] = t * span
    positions[:, 2] = t * rise
    fixed = np.zeros((n + 1, 3), bool)
    if planar:
        fixed[:, 1] = True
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


def catenary(
    masses: int = 7,
    *,
    length: float = 12.0,
    span: float = 10.0,
    mass: float = 1.0,
    stiffness: float = 1e6,
    gravity: float = 9.81,
) -> Model:
    """A chain of length ``length`` carrying ``masses`` equal masses between level supports.

    The paper's Fig. 6: the chain is cut into ``masses + 1`` springs of equal rest
    length ``length / (masses + 1)``, drawn straight between supports ``span``
    apart, and its hanging form is compared with the inextensible catenary of
    the same length and span (weight per unit length ``mass * gravity`` over
    the rest length of one spring).

    >>> m = catenary(7)
    >>> m.n_particles, round(float(m.springs_rest_lengths.sum()), 12)
    (9, 12.0)
    """
    masses = _count(masses, 1, "the number of masses")
    length, span = _positive(length, "length"), _positive(span, "span")
    if length <= span:
        raise ModelError(f"the chain's length ({length}) must exceed the span ({span}) to hang")
    model = chain(
        masses + 1,
        rest_length=length / (masses + 1),
        span=span,
        mass=mass,
        stiffness=_positive(stiffness, "stiffness"),
        gravity=gravity,
        planar=True,
    )
    return model.replace(validate=False, name=f"catenary of {masses} masses")


def _polyline(a: np.ndarray, b: np.ndarray, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Interior points of the straight line a-b cut into ``segments``, and the parameters."""
    t = np.linspace(0.0, 1.0, segments + 1)[1:-1]
    return a[None, :] + t[:, None] * (b - a)[None, :], t


class _Net:
    """A small helper to assemble networks of chains (particles joined by polylines)."""

    def __init__(self) -> None:
        self.positions: list[np.ndarray] = []
        self.masses: list[float] = []
        self.fixed: list[np.ndarray] = []
        self.ends: list[tuple[int, int]] = []
        self.rest: list[float] = []
        self.groups: list[str] = []

    def particle(self, position: Sequence[float], mass: float = 0.0, fixed: Any = False) -> int:
        self.positions.append(np.asarray(position, float))
        self.masses.append(float(mass))
        self.fixed.append(np.broadcast_to(np.asarray(fixed, bool), (3,)).copy())
        return len(self.positions) - 1

    def polyline(
        self, i: int, j: int, segments: int, length: float, mass: float, group: str
    ) -> list[int]:
        """Join particles i and j by ``segments`` equal springs of total rest length ``length``.

        Every interior particle gets ``mass``; returns the particle indices i..j.
        """
        points, _ = _polyline(self.positions[i], self.positions[j], segments)
        chain_ids = [i] + [self.particle(p, mass) for p in points] + [j]
        for a, b in zip(chain_ids[:-1], chain_ids[1:], strict=True):
            self.ends.append((a, b))
            self.rest.append(length / segments)
            self.groups.append(group)
        return chain_ids

    def model(self, stiffness: float, gravity: float, name: str, **extra: Any) -> Model:
        return Model(
            positions=np.array(self.positions),
            masses=np.array(self.masses),
            fixed=np.array(self.fixed),
            springs_ends=np.array(self.ends, np.int64).reshape(-1, 2),
            springs_stiffness=np.full(len(self.ends), float(stiffness)),
            springs_rest_lengths=np.array(self.rest),
            springs_groups=self.groups,
            gravity=(0.0, 0.0, -float(gravity)),
            name=name,
            **extra,
        )


def chains(
    *,
    span: float = 12.0,
    drop: float = 3.0,
    segments: int = 12,
    slack: float = 1.15,
    mass: float = 1.0,
    stiffness: float = 1e5,
    gravity: float = 9.81,
) -> Model:
    """Combined hanging chains in the x-z plane, every junction three chains (Fig. 3).

    Four supports at z = 0 and x = 0, ``span``/3, 2 ``span``/3, ``span``; two
    junction particles J1, J2 drawn at (``span``/4, -``drop``) and
    (3 ``span``/4, -``drop``). Five chains of ``segments`` springs each join
    S0-J1, S1-J1, J1-J2, S2-J2 and S3-J2 (groups ``S0-J1`` ...); each chain's
    rest length is ``slack`` times its drawn length. Every particle other than
    the supports carries ``mass``. With three chains at each junction the
    network is statically determinate: its form depends only on the lengths
    and the loads, so it is unique and (for stiff springs) independent of k.

    >>> m = chains()
    >>> degree = np.bincount(m.springs_ends.ravel(), minlength=m.n_particles)
    >>> sorted(set(degree[~m.fixed.all(axis=1)].tolist()))
    [2, 3]
    """
    span, drop, slack = _positive(span, "span"), _positive(drop, "drop"), float(slack)
    segments = _count(segments, 1, "segments")
    check_size(6 + 5 * (segments - 1), 5 * segments)
    if not slack > 0:
        raise ModelError(f"slack must be > 0, got {quote(slack)}")
    net = _Net()
    supports = [net.particle([span * f, 0.0, 0.0], fixed=True) for f in (0, 1 / 3, 2 / 3, 1)]
    planar = [False, True, False]  # free particles: restrain y only
    j1 = net.particle([span / 4, 0.0, -drop], mass, planar)
    j2 = net.particle([3 * span / 4, 0.0, -drop], mass, planar)
    for a, b, label in [
        (supports[0], j1, "S0-J1"),
        (supports[1], j1, "S1-J1"),
        (j1, j2, "J1-J2"),
        (supports[2], j2, "S2-J2"),
        (supports[3], j2, "S3-J2"),
    ]:
        drawn = float(np.hypot.reduce(net.positions[b] - net.positions[a]))  # no overflow
        net.polyline(a, b, segments, slack * drawn, mass, label)
    fixed = np.array(net.fixed)
    fixed[:, 1] = True
    net.fixed = list(fixed)
    return net.model(stiffness, gravity, "combined hanging chains")


THREE_BAR_GROUPS = ("BC", "CD", "AD")


def three_bar(
    *,
    load: float = 10.0,
    EA: float = 1e5,
    height: float = 3.0,
    supports_x: Sequence[float] = (-2.0, 0.5, 4.0),
    cd_extra_length: float = 0.0,
) -> Model:
    """A point load carried by three pinned bars in the x-z plane (Fig. 4, indeterminate).

    The loaded node is drawn at the origin; the bars hang from supports at
    height ``height`` and x = ``supports_x`` (left, middle, right). In Bow's
    notation, going clockwise round the node from the downward load AB, the
    bars are BC (left), CD (middle) and AD (right); they carry those names as
    spring groups. Each bar has axial rigidity ``EA`` and its drawn length as
    rest length, except CD, whose rest length is ``cd_extra_length`` longer:
    it has to be forced into place, which puts the structure into a state of
    self-stress (CD in compression, more tension in BC and AD). The node has
    no mass; the load is ``load`` downwards, and its y axis is restrained.

    >>> m = three_bar(cd_extra_length=0.01)
    >>> [str(g) for g in m.springs_groups], round(float(m.springs_rest_lengths[1]), 6)
    (['BC', 'CD', 'AD'], 3.051381)
    """
    check_size(4, 3)  # a fixed size, under the same rule as every builder
    xs = [float(v) for v in supports_x]
    if len(xs) != 3:
        raise ModelError(
            f"supports_x must be 3 numbers (left, middle, right), got {quote(supports_x)}"
        )
    if not xs[0] < xs[1] < xs[2]:
        raise ModelError(f"supports_x must increase from left to right, got {quote(xs)}")
    height = _positive(height, "height")
    positions = np.array([[0.0, 0.0, 0.0]] + [[x, 0.0, height] for x in xs])
    fixed = np.ones((4, 3), bool)
    fixed[0] = [False, True, False]
    ends = np.array([[1, 0], [2, 0], [3, 0]])
    bars = positions[1:] - positions[0]
    # hypot, not the norm's sum of squares: a huge height must reach the model's own
    # check (which names it), not overflow here first
    lengths = np.hypot(bars[:, 0], np.hypot(bars[:, 1], bars[:, 2]))
    rest = lengths.copy()
    rest[1] += float(cd_extra_length)
    if not rest[1] > 0:
        raise ModelError(
            f"cd_extra_length {quote(cd_extra_length)} leaves CD no positive rest length"
        )
    loads = np.zeros((4, 3))
    loads[0, 2] = -float(load)
    return Model(
        positions=positions,
        masses=np.zeros(4),
        fixed=fixed,
        loads=loads,
        springs_ends=ends,
        springs_EA=np.full(3, _positive(EA, "EA")),
        springs_rest_lengths=rest,
        springs_groups=list(THREE_BAR_GROUPS),
        name="three bars" + (" with self-stress" if cd_extra_length else ""),
    )


def _cone_dome_heights(shape: str, radii: np.ndarray, radius: float, rise: float) -> np.ndarray:
    """Hanging target heights of the rings (crown lowest, supports at z = 0)."""
    if shape == "cone":
        return -rise * (1.0 - radii / radius)
    sphere = (radius**2 + rise**2) / (2.0 * rise)
    return -rise + sphere - np.sqrt(sphere**2 - radii**2)


def cone_dome(
    *,
    shape: Literal["dome", "cone"] = "dome",
    radius: float = 5.0,
    rise: float = 1.5,
    rings: int = 8,
    radials: int = 16,
    density: float = 0.1,
    stiffness: float = 1e4,
    gravity: float = 9.81,
) -> Model:
    """One radial-and-ring net on a circular base that hangs as a cone or a dome (Fig. 5).

    A crown particle, ``rings - 1`` free rings of ``radials`` particles at
    radii ``radius * i / rings`` and a supported outer ring of the same count,
    joined by meridians (crown to support) and hoops (group ``meridian`` /
    ``hoop``). The net is drawn flat in the plane z = 0. Each particle's mass is
    ``density`` times its tributary plan area, so the two forms carry exactly
    the same weights; they differ only in the springs' rest lengths.

    How the lengths are chosen (force densities): for the target hanging shape
    of the given ``rise`` (``shape="cone"``: straight meridians; ``"dome"``: a
    spherical cap through the support ring), the axial forces N that hold it in
    equilibrium under those weights follow ring by ring from the crown: the
    vertical meridian force grows by each ring's weight, the horizontal thrust
    is that over the meridian's slope, and the hoop force takes up the change
    of thrust, T = ΔH / (2 sin(π / radials)). A spring of target length l then
    gets the rest length l - N / ``stiffness`` (force density N / l). All N are
    tensions for the cone, and for domes flatter than the hoop sign change
    (a half-angle below about 45° under plan-uniform weight); a steeper dome is
    refused. The net hangs in pure tension and stands (inverted) in pure
    compression.

    >>> m = cone_dome(shape="cone")
    >>> m.n_particles, m.n_springs, int(m.fixed.all(axis=1).sum())
    (129, 240, 16)
    """
    if shape not in ("dome", "cone"):
        raise ModelError(f"shape must be 'dome' or 'cone', got {quote(shape)}")
    radius, rise = _positive(radius, "radius"), _positive(rise, "rise")
    rings, radials = _count(rings, 2, "rings"), _count(radials, 3, "radials")
    check_size(1 + rings * radials, (2 * rings - 1) * radials)
    density, stiffness = _positive(density, "density"), _positive(stiffness, "stiffness")
    g = float(gravity)
    r = radius * np.arange(rings + 1) / rings
    z = _cone_dome_heights(shape, r, radius, rise)
    half = np.concatenate([[0.0], 0.5 * (r[:-1] + r[1:]), [radius]])
    area = np.pi * (half[1:] ** 2 - half[:-1] ** 2)
    area[1:] /= radials
    weight = density * area * g
    # meridian forces ring by ring (segment j joins ring j to ring j + 1; ring 0 is the crown)
    vertical = weight[0] / radials + np.concatenate([[0.0], np.cumsum(weight[1:rings])])
    slope = np.diff(z) / np.diff(r)
    thrust = vertical / slope
    hoop = np.diff(thrust) / (2.0 * math.sin(math.pi / radials))  # rings 1 .. rings-1
    if np.any(hoop <= 0):
        ring = int(np.argmax(hoop <= 0)) + 1
        raise ModelError(
            f"a {shape} of rise {rise} on radius {radius} would need compression in hoop {ring}; "
            "choose a smaller rise"
        )
    meridian_force = np.hypot(thrust, vertical)
    meridian_length = np.hypot(np.diff(r), np.diff(z))
    chord = 2.0 * r[1:rings] * math.sin(math.pi / radials)

    angles = 2.0 * math.pi * np.arange(radials) / radials
    ring_xy = np.column_stack([np.cos(angles), np.sin(angles)])
    positions = [np.zeros((1, 3))]
    for i in range(1, rings + 1):
        positions.append(np.column_stack([r[i] * ring_xy, np.zeros(radials)]))
    positions = np.concatenate(positions)

    def node(i: int, k: np.ndarray) -> np.ndarray:
        return 1 + (i - 1) * radials + (k % radials) if i else np.zeros_like(k)

    k = np.arange(radials)
    ends, rest, groups = [], [], []
    for j in range(rings):
        ends.append(np.column_stack([node(j, k), node(j + 1, k)]))
        rest.append(np.full(radials, meridian_length[j] - meridian_force[j] / stiffness))
        groups += ["meridian"] * radials
    for i in range(1, rings):
        ends.append(np.column_stack([node(i, k), node(i, k + 1)]))
        rest.append(np.full(radials, chord[i - 1] - hoop[i - 1] / stiffness))
        groups += ["hoop"] * radials
    rest = np.concatenate(rest)
    if np.any(rest <= 0):
        raise ModelError(
            f"stiffness {stiffness} is too soft for these weights: a spring would need a rest "
            "length <= 0; raise the stiffness"
        )
    masses = np.concatenate([[density * area[0]], np.repeat(density * area[1:], radials)])
    masses[-radials:] = 0.0
    fixed = np.zeros((len(positions), 3), bool)
    fixed[-radials:] = True
    faces = [(0, int(node(1, k)), int(node(1, k + 1))) for k in range(radials)]
    for i in range(1, rings):
        for kk in range(radials):
            a, b = int(node(i, kk)), int(node(i, kk + 1))
            faces.append((a, int(node(i + 1, kk)), int(node(i + 1, kk + 1)), b))
    return Model(
        positions=positions,
        masses=masses,
        fixed=fixed,
        springs_ends=np.concatenate(ends),
        springs_stiffness=np.full(sum(len(e) for e in ends), stiffness),
        springs_rest_lengths=rest,
        springs_groups=groups,
        gravity=(0.0, 0.0, -g),
        faces=faces,
        name=f"radial net hanging as a {shape}",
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
    """A flat square grid of ``n`` × ``n`` particles joined by edge springs (Fig. 7).

    Supported (all axes) at the nodes ``inset`` squares in from the edges near
    each corner, or at the given ``(row, column)`` nodes. Rest lengths equal
    the spacing, so the grid starts unstressed and flat.

    Compression members in the hanging form, as the paper reports for its
    Fig. 7, appear only with soft springs: with ``spacing`` 1, ``mass`` 1 and
    g = 9.81 the 26 × 26 grid has 8 compressed springs for ``stiffness`` 80 to
    150 (k·a / (m g) ≲ 15, strains of several hundred per cent near the
    supports) and more below; from k = 200 up every spring is in tension.

    >>> m = grid(5, inset=1)
    >>> m.n_particles, m.n_springs, int(m.fixed.all(axis=1).sum())
    (25, 40, 4)
    """
    n = _count(n, 2, "a grid's particles per side n")
    check_size(n * n, 2 * n * (n - 1))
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
        if not 0 <= a <= b:
            raise ModelError(f"inset {quote(inset)} does not fit a grid of {n} particles per side")
        supports = [(a, a), (a, b), (b, a), (b, b)]
    fixed = np.zeros((n * n, 3), bool)
    for item in supports:
        try:
            r, c = (int(v) for v in item)
        except (TypeError, ValueError):
            raise ModelError(f"a support must be a (row, column) pair, got {quote(item)}") from None
        if not (0 <= r < n and 0 <= c < n):
            raise ModelError(f"support node ({r}, {c}) is outside the {n}×{n} grid")
        fixed[index[r, c]] = True
    faces = np.column_stack(
        [
            index[:-1, :-1].ravel(),
            index[1:, :-1].ravel(),
            index[1:, 1:].ravel(),
            index[:-1, 1:].ravel(),
        ]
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


def cathedral(
    *,
    bays: int = 4,
    span: float = 8.0,
    bay_length: float = 5.0,
    segments: int = 16,
    slack: float = 1.3,
    mass: float = 1.0,
    stiffness: float = 1e4,
    longitudinal: bool = False,
    towers: bool = False,
    tower_height: float = 14.0,
    tower_width: float = 3.0,
    gravity: float = 9.81,
) -> Model:
    """A skeletal cathedral of hanging arches in the manner of Gaudí (Fig. 8).

    ``bays`` bays of transverse arches: ``bays + 1`` chains across the nave
    (along y, span ``span``), at x = 0, ``bay_length``, ..., each cut into
    ``segments`` springs (even) with masses lumped evenly along the line and
    ``slack`` times the span of rest length (groups ``arch 0`` ...). With
    ``longitudinal`` the crowns of neighbouring arches are joined by chains of
    ``segments // 2`` springs with the same slack (intersecting arches between
    the bays, group ``rib``). With ``towers`` two spires stand before the west
    front: four chains from the corners of a square of side ``tower_width``
    meet at a lantern particle; each leg has the rest length of a straight line
    ``tower_height`` deep (group ``tower``). Mass ``mass`` per particle
    (the lantern carries four).

    >>> m = cathedral()
    >>> m.n_particles, m.n_springs
    (85, 80)
    """
    bays = _count(bays, 1, "bays")
    segments = _count(segments, 2, "segments")
    if segments % 2:
        raise ModelError(
            f"segments must be even (each arch needs a crown particle), got {segments}"
        )
    half = segments // 2
    check_size(
        (bays + 1) * (segments + 1)
        + bool(longitudinal) * bays * (half - 1)
        + bool(towers) * 2 * (4 * half + 1),
        (bays + 1) * segments + bool(longitudinal) * bays * half + bool(towers) * 8 * half,
    )
    span, bay_length = _positive(span, "span"), _positive(bay_length, "bay_length")
    slack = _positive(slack, "slack")
    net = _Net()
    crowns = []
    for b in range(bays + 1):
        x = b * bay_length
        left = net.particle([x, 0.0, 0.0], fixed=True)
        right = net.particle([x, span, 0.0], fixed=True)
        ids = net.polyline(left, right, segments, slack * span, mass, f"arch {b}")
        crowns.append(ids[segments // 2])
    if longitudinal:
        for a, b in zip(crowns[:-1], crowns[1:], strict=True):
            net.polyline(a, b, segments // 2, slack * bay_length, mass, "rib")
    if towers:
        height = _positive(tower_height, "tower_height")
        half = 0.5 * _positive(tower_width, "tower_width")
        x0 = -(half + 0.5 * bay_length)
        for y0 in (0.0, span):
            apex = net.particle([x0, y0, 0.0], 4.0 * mass)
            legs = segments // 2
            for dx, dy in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
                foot = net.particle([x0 + dx * half, y0 + dy * half, 0.0], fixed=True)
                length = math.hypot(half * math.sqrt(2.0), height)
                net.polyline(foot, apex, legs, length, mass, "tower")
    return net.model(stiffness, gravity, "cathedral of hanging arches")


GRIDSHELL_SUPPORTS: tuple[tuple[int, int], ...] = (
    (0, 0),
    (0, 15),
    (15, 0),
    (15, 15),
    (0, 7),
    (8, 0),
    (15, 11),
    (5, 9),
    (10, 4),
)
"""The default supports of :func:`gridshell`: the corners, three irregular
edge points and two interior points, as (row, column)."""


def gridshell(
    n: int = 16,
    *,
    spacing: float = 1.0,
    mass: float = 1.0,
    stiffness: float = 1e4,
    supports: Sequence[tuple[int, int]] = GRIDSHELL_SUPPORTS,
    drop: float = 0.0,
    gravity: float = 9.81,
) -> Model:
    """A regular grid supported at its corners and at irregular edge / interior points (Fig. 9).

    ``n`` × ``n`` particles of mass ``mass`` at ``spacing``, springs of rest
    length ``spacing`` and stiffness ``stiffness``, supported at ``supports``
    (row, column). The supports inside the grid (not on its edge) can be pulled
    ``drop`` below the others, as a designer drags them while the model hangs
    (standing, they become columns rising above the edge supports). The net
    is statically indeterminate: with the defaults its hanging form has 13
    compression members among 467 in tension, in the squeezed regions around
    the interior supports; with softer springs (stiffness 1000) the same
    layout hangs in pure tension.

    >>> m = gridshell()
    >>> m.n_particles, int(m.fixed.all(axis=1).sum())
    (256, 9)
    >>> float(gridshell(drop=4).positions[:, 2].min())
    -4.0
    """
    model = grid(
        n, spacing=spacing, mass=mass, stiffness=stiffness, supports=supports, gravity=gravity
    )
    n = int(n)
    positions = model.positions.copy()
    for r, c in supports:
        if 0 < int(r) < n - 1 and 0 < int(c) < n - 1:
            positions[int(r) * n + int(c), 2] = -float(drop)
    return model.replace(positions=positions, name="free-form grid shell")
