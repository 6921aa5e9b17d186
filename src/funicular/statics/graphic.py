"""Graphic statics of planar networks: the reciprocal force diagram in Bow's notation.

The *form diagram* is the planar network with every external force (applied
load plus support reaction) drawn as a ray from its particle. The rays and
members cut the plane into *spaces*, lettered in Bow's notation: the spaces
between external forces A, B, C, ... clockwise around the outside, then the
spaces enclosed by members. Each member or external force is named by the two
spaces it separates (member ``CD``).

The *force diagram* has one point per space (lower-case letters). Reading the
spaces clockwise around a particle, the vector from one letter to the next is
the force that the member (or external force) between them exerts on the
particle, so its length is the member force and it is parallel to the member;
the vectors around each particle form its closed force polygon. The points
are found by walking from space ``a`` (placed at the origin) across members
and rays; each particle's polygon then closes to within its out-of-balance
force, which :attr:`ForceDiagram.closure` reports.

Drawing the rays: each external force leaves its particle into the outer
space of the network, along its direction where that points outside, else
against it (a push drawn as an arrow onto the particle); the rays reach the
outside in the order of the network's boundary. A network with crossing
members, several separate parts, or a force acting inside a closed space has
no such drawing and raises :class:`~funicular.errors.ModelError`.

Examples
--------
One mass hung from two supports by two springs (a "V"):

>>> from funicular import Model, solve
>>> from funicular.statics.graphic import force_diagram
>>> m = Model(positions=[[-1, 0, 1], [0, 0, 0], [1, 0, 1]], masses=[0, 1, 0],
...           fixed=[[1, 1, 1], [0, 1, 0], [1, 1, 1]], springs_ends=[[0, 1], [1, 2]],
...           springs_stiffness=[1e6, 1e6], gravity=(0, 0, -2))
>>> r = solve(m)
>>> fd = force_diagram(m, r.positions)
>>> sorted(fd.member_labels)
['AC', 'BC']
>>> bool(abs(fd.segment_lengths - abs(r.forces)).max() < 1e-9)
True
"""

from __future__ import annotations

from collections import deque
from typing import Any, NamedTuple

import numpy as np

from ..analysis import particles_reactions, springs_forces
from ..errors import ModelError
from ..model import Model
from .determinacy import plane_axes

__all__ = [
    "ForceDiagram",
    "force_diagram",
    "space_name",
]


def space_name(k: int) -> str:
    """Bow's letter for space ``k``: A..Z, then AA, AB, ...

    >>> space_name(0), space_name(25), space_name(26)
    ('A', 'Z', 'AA')
    """
    name = ""
    k += 1
    while k:
        k, r = divmod(k - 1, 26)
        name = chr(65 + r) + name
    return name


class ForceDiagram(NamedTuple):
    """A form diagram with its reciprocal force diagram.

    Attributes
    ----------
    axes : tuple of int
        The coordinate axes of the plane (e.g. (0, 2): x horizontal, z up).
    form : (n, 2) float
        Particle coordinates in the plane.
    spaces : list of str
        Space letters (upper case), in diagram point order.
    points : (k, 2) float
        Force diagram point of each space.
    member_spaces : (b, 2) int
        The two spaces on either side of each member.
    member_labels : list of str
        Bow's name of each member (``"CD"``).
    forces : (b,) float
        Member forces, + tension.
    segment_lengths : (b,) float
        Lengths of the member segments in the force diagram (= |forces|).
    externals : list of dict
        Per external force: ``particle``, ``force`` (2,), ``direction`` of its
        ray (+1 along the force, -1 against), ``spaces`` (i, j), ``label``.
    polygons : list of list of int
        Per particle, its spaces read clockwise (the vertices of its force polygon).
    closure : float
        Largest mismatch between a diagram segment and the force it stands for
        (round-off for a network in equilibrium).
    ray_length : float
        Length used to draw the rays in figures.
    members : (b, 2) int
        The particles each member joins.
    anchors : (k, 2) float
        A point inside each space of the form diagram, for its letter.
    """

    axes: tuple
    form: np.ndarray
    spaces: list
    points: np.ndarray
    member_spaces: np.ndarray
    member_labels: list
    forces: np.ndarray
    segment_lengths: np.ndarray
    externals: list
    polygons: list
    closure: float
    ray_length: float
    members: np.ndarray
    anchors: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary: labels, forces and diagram points."""
        return {
            "plane": "".join("xyz"[a] for a in self.axes),
            "spaces": {
                s.lower(): [float(v) for v in p]
                for s, p in zip(self.spaces, self.points, strict=True)
            },
            "members": [
                {"label": lab, "force": float(f), "segment": float(seg)}
                for lab, f, seg in zip(
                    self.member_labels, self.forces, self.segment_lengths, strict=True
                )
            ],
            "external_forces": [
                {
                    "label": e["label"],
                    "particle": int(e["particle"]),
                    "force": [float(v) for v in e["force"]],
                }
                for e in self.externals
            ],
            "closure": float(self.closure),
        }


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def force_diagram(
    model: Model,
    positions: np.ndarray | None = None,
    *,
    forces: np.ndarray | None = None,
    reactions: np.ndarray | None = None,
    first_space_at: int | None = None,
) -> ForceDiagram:
    """The reciprocal force diagram of a planar network in equilibrium.

    Made in named steps, each refusing what it cannot draw: the form in its
    plane, no two particles at one point, no crossing members, the faces of the
    member graph, a ray per external force into the outer face, the graph closed
    by the rays, the spaces lettered in Bow's notation, the points of the force
    diagram, and the diagram itself (see the module notes).

    Parameters
    ----------
    model : Model
        A network lying in a coordinate plane.
    positions : (n, 3) float, optional
        Its equilibrium form (default: the model's positions).
    forces : (b,) float, optional
        Member forces (default: from the springs at ``positions``).
    reactions : (n, 3) float, optional
        Support reactions (default: from the forces at the supports).
    first_space_at : int, optional
        The particle whose external force separates spaces A and B (default:
        the first loaded free particle, else the first loaded particle).

    Raises
    ------
    ModelError
        When the network is not planar, has two particles at one point (coincident
        supports) or cannot be drawn without crossings.
    """
    d = _plane_form(model, positions, forces, reactions)
    _refuse_coincident(d)
    _refuse_crossings(d)
    _member_faces(d)
    _external_rays(d)
    _close_with_rays(d)
    _letter_spaces(d, first_space_at)
    _place_points(d)
    return _diagram(d)


class _Drawing:
    """What the steps of :func:`force_diagram` find, each step adding its part."""

    def __init__(self, **values: Any) -> None:
        self.__dict__.update(values)


def _plane_form(model, positions, forces, reactions) -> _Drawing:
    """The form in its coordinate plane, the forces on it and the scales of the drawing."""
    x = model.positions if positions is None else np.asarray(positions, float)
    axes = plane_axes(x)
    if len(axes) != 2:
        raise ModelError(
            "a force diagram needs a planar network; this one spans x, y and z "
            "(it lies in no coordinate plane)"
        )
    n, ends = model.n_particles, model.springs_ends
    p = x[:, list(axes)]
    t = springs_forces(model, x) if forces is None else np.asarray(forces, float)
    react = particles_reactions(model, x) if reactions is None else np.asarray(reactions, float)
    external = (model.external_forces + react)[:, list(axes)]
    size = float(np.ptp(p, axis=0).max()) if n > 1 else 1.0
    size = size if size > 0 else 1.0
    eps = 1e-12 * size
    scale = float(np.abs(external).max(initial=0.0) + np.abs(t).max(initial=0.0)) or 1.0
    lengths = np.linalg.norm(p[ends[:, 1]] - p[ends[:, 0]], axis=1)
    if np.any(lengths <= eps):
        s = int(np.flatnonzero(lengths <= eps)[0])
        raise ModelError(f"member {s} has zero length in the plane: no direction to draw")
    return _Drawing(axes=axes, n=n, ends=ends, p=p, t=t, external=external, size=size, eps=eps,
                    scale=scale, lengths=lengths, fixed=model.fixed)  # fmt: skip


def _refuse_coincident(d: _Drawing) -> None:
    """Two particles at one point of the plane make no form diagram: refuse the first pair.

    Their members meet at a point that is no particle (so they cross there), and a
    polygon of forces cannot be drawn round a point that is two particles.
    """
    if d.n < 2:
        return
    order = np.lexsort((d.p[:, 1], d.p[:, 0]))
    same = np.all(np.abs(np.diff(d.p[order], axis=0)) <= d.eps, axis=1)
    if not same.any():
        return
    k = int(np.argmax(same))
    i, j = sorted((int(order[k]), int(order[k + 1])))
    names = "".join("xyz"[a] for a in d.axes)
    at = ", ".join(f"{names[a]} = {d.p[i, a]:.6g}" for a in range(2))
    both = " (both supports)" if d.fixed[i].any() and d.fixed[j].any() else ""
    raise ModelError(
        f"particles {i} and {j}{both} coincide at {at}: a form diagram needs every "
        "particle at a point of its own"
    )


def _refuse_crossings(d: _Drawing) -> None:
    """Crossing members make the form non-planar: refuse the first pair."""
    ends = d.ends
    a, b = d.p[ends[:, 0]], d.p[ends[:, 1]]
    for s in range(len(ends)):
        others = np.flatnonzero(
            np.all(ends != ends[s, 0], axis=1) & np.all(ends != ends[s, 1], axis=1)
        )
        others = others[others > s]
        if others.size and _segments_cross(a[s], b[s], a[others], b[others], d.eps):
            o = int(others[_first_crossing(a[s], b[s], a[others], b[others], d.eps)])
            raise ModelError(f"members {s} and {o} cross: the form diagram is not planar")


def _member_faces(d: _Drawing) -> None:
    """The member graph alone: its faces, and the outer one the external forces leave through."""
    n, ends, p = d.n, d.ends, d.p
    a, b = p[ends[:, 0]], p[ends[:, 1]]
    d.edges = [(int(i), int(j)) for i, j in ends]
    member_angle = np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])
    keys = np.empty(2 * len(d.edges))
    keys[0::2] = member_angle
    keys[1::2] = np.where(member_angle > 0, member_angle - np.pi, member_angle + np.pi)
    d.keys = keys
    _, _, _, d.faces0 = _trace(n, d.edges, keys)
    if _components(n, d.edges) - int(np.sum(np.bincount(ends.ravel(), minlength=n) == 0)) > 1:
        raise ModelError("a force diagram needs one connected network; this one has several parts")
    area = [_signed_area(p, d.edges, f) for f in d.faces0]
    d.outer = int(np.argmin(area)) if d.faces0 else -1


def _external_rays(d: _Drawing) -> None:
    """A ray per external force, leaving its particle into the outer face."""
    edges, keys, external = d.edges, d.keys, d.external
    loaded = np.flatnonzero(np.linalg.norm(external, axis=1) > 1e-14 * d.scale)
    corner_of: dict[int, list[tuple[int, float, float]]] = {}  # particle -> outer sectors
    walk = d.faces0[d.outer] if d.outer >= 0 else []
    for k, h in enumerate(walk):
        v = edges[h // 2][1 - h % 2]  # head of h
        nxt = walk[(k + 1) % len(walk)]
        start_angle = keys[nxt]  # leaving edge
        end_angle = keys[h ^ 1]  # back along the arriving edge
        corner_of.setdefault(v, []).append((k, start_angle, end_angle))
    rays: list[tuple[int, np.ndarray, float, int]] = []  # (particle, direction, sign, walk pos)
    for i in loaded:
        i = int(i)
        f = external[i] / np.linalg.norm(external[i])
        if i not in corner_of:
            raise ModelError(f"particle {i} carries a force but no member: nothing to draw")
        chosen = None
        for sign in (1.0, -1.0):
            phi = float(np.arctan2(sign * f[1], sign * f[0]))
            for k, lo, hi in corner_of[i]:
                width = (hi - lo) % (2 * np.pi) or 2 * np.pi
                offset = (phi - lo) % (2 * np.pi)
                if 1e-12 < offset < width - 1e-12:
                    chosen = (i, sign * f, sign, k)
                    break
            if chosen:
                break
        if chosen is None:
            raise ModelError(
                f"the external force at particle {i} acts inside a closed space of the network: "
                "it cannot be drawn outside, so there is no Bow's notation for it"
            )
        rays.append(chosen)
    d.rays = rays


def _close_with_rays(d: _Drawing) -> None:
    """The graph of members, rays and the arcs between the rays' ends, and its faces."""
    n, ends, edges, rays = d.n, d.ends, d.edges, d.rays
    # rays leave in the outer walk's order (clockwise round the network): ccw is the reverse
    order = np.argsort([-r[3] for r in rays], kind="stable")
    nr = len(rays)
    ray_edge, arc_edges = [], []
    for r, (i, _, _, _) in enumerate(rays):
        ray_edge.append(len(edges))
        edges.append((i, n + r))
    for k in range(nr):
        arc_edges.append(len(edges))
        edges.append((n + int(order[k]), n + int(order[(k + 1) % nr])))
    nv, ne = n + nr, len(edges)
    keys = np.concatenate([d.keys, np.zeros(2 * (ne - len(ends)))])
    for r, (_, direction, _, _) in enumerate(rays):
        keys[2 * ray_edge[r]] = np.arctan2(direction[1], direction[0])
        keys[2 * ray_edge[r] + 1] = 0.0  # at the ray's far end: inward first,
    for e in arc_edges:
        keys[2 * e] = 2.0  # then the arc to the next ray counter-clockwise,
        keys[2 * e + 1] = 1.0  # after the arc from the previous one
    d.out, _, d.face_of, d.faces = _trace(nv, edges, keys)
    d.rays = [(i, direction, sign) for i, direction, sign, _ in rays]
    if nv - ne + len(d.faces) != 1 + _components(nv, edges):
        raise ModelError(
            "the form diagram with its external forces is not planar: no reciprocal force diagram"
        )
    arc_set = set(arc_edges)
    d.outside = (
        {f for f, hs in enumerate(d.faces) if hs and all(h // 2 in arc_set and h % 2 for h in hs)}
        if nr
        else set()
    )
    d.order, d.nr, d.ray_edge, d.arc_edges = order, nr, ray_edge, arc_edges


def _letter_spaces(d: _Drawing, first_space_at: int | None) -> None:
    """Letter the spaces: the external ones clockwise from the first load, then the enclosed."""
    rays, order, nr, faces, face_of = d.rays, d.order, d.nr, d.faces, d.face_of
    external_face = {}  # ray-order position k -> face between order[k] and order[k+1]
    for k, e in enumerate(d.arc_edges):
        external_face[k] = int(face_of[2 * e])
    if first_space_at is None:
        free_loaded = [r for r, (i, _, _) in enumerate(rays) if not d.fixed[i, list(d.axes)].any()]
        first_ray = free_loaded[0] if free_loaded else 0
    else:
        matches = [r for r, (i, _, _) in enumerate(rays) if i == int(first_space_at)]
        if not matches:
            raise ModelError(f"particle {first_space_at} carries no external force")
        first_ray = matches[0]
    letter_of: dict[int, int] = {}
    if nr:
        k0 = int(np.flatnonzero(order == first_ray)[0])
        for step in range(nr):
            f = external_face[(k0 - step) % nr]
            if f not in letter_of:
                letter_of[f] = len(letter_of)
    d.inner = [f for f in range(len(faces)) if f not in letter_of and f not in d.outside]
    centre = d.p.mean(axis=0) if d.n else np.zeros(2)

    def centroid(f: int) -> tuple[float, float]:
        vs = [d.edges[h // 2][h % 2] for h in faces[f]]
        c = d.p[[v for v in vs if v < d.n]].mean(axis=0) if any(v < d.n for v in vs) else centre
        return (round(float(c[0]) / d.size, 9), -round(float(c[1]) / d.size, 9))

    for f in sorted(d.inner, key=centroid):
        letter_of[f] = len(letter_of)
    d.nspace = len(letter_of)
    d.space_index = np.full(len(faces), -1, np.int64)
    for f, k in letter_of.items():
        d.space_index[f] = k


def _place_points(d: _Drawing) -> None:
    """The force diagram's points: walk the dual, each crossing adding its force vector."""
    space_index, face_of = d.space_index, d.face_of
    # crossing a real-tailed half-edge h clockwise at its tail
    jumps: list[list[tuple[int, np.ndarray]]] = [[] for _ in range(d.nspace)]

    def constraint(h: int, vector: np.ndarray) -> None:
        left, right = int(space_index[face_of[h]]), int(space_index[face_of[h ^ 1]])
        jumps[left].append((right, vector))
        jumps[right].append((left, -vector))

    d.member_vectors = []
    for s, (i, j) in enumerate(d.ends):
        u = (d.p[j] - d.p[i]) / d.lengths[s]
        d.member_vectors.append(d.t[s] * u)
        constraint(2 * s, d.t[s] * u)
    for r, (i, _, _) in enumerate(d.rays):
        constraint(2 * d.ray_edge[r], d.external[i])
    points = np.full((d.nspace, 2), np.nan)
    for start in range(d.nspace):  # one breadth-first walk per part of the dual
        if not np.isnan(points[start, 0]):
            continue
        points[start] = 0.0 if start == 0 else points[~np.isnan(points[:, 0])].mean(axis=0)
        queue = deque([start])
        while queue:
            k = queue.popleft()
            for other, vec in jumps[k]:
                if np.isnan(points[other, 0]):
                    points[other] = points[k] + vec
                    queue.append(other)
    d.points = points


def _diagram(d: _Drawing) -> ForceDiagram:
    """The labels, the polygons, the closure and the anchors: the finished diagram."""
    ends, space_index, face_of, points, rays = d.ends, d.space_index, d.face_of, d.points, d.rays
    member_spaces = np.array(
        [[space_index[face_of[2 * s]], space_index[face_of[2 * s + 1]]] for s in range(len(ends))],
        np.int64,
    ).reshape(-1, 2)
    names = [space_name(k) for k in range(d.nspace)]
    mismatch = 0.0
    for s in range(len(ends)):
        lft, rgt = member_spaces[s]
        mismatch = max(
            mismatch, float(np.linalg.norm(points[rgt] - points[lft] - d.member_vectors[s]))
        )
    externals = []
    for r, (i, _, sign) in enumerate(rays):
        lft = space_index[face_of[2 * d.ray_edge[r]]]
        rgt = space_index[face_of[2 * d.ray_edge[r] + 1]]
        mismatch = max(mismatch, float(np.linalg.norm(points[rgt] - points[lft] - d.external[i])))
        externals.append(
            {
                "particle": i,
                "force": d.external[i].copy(),
                "direction": sign,
                "spaces": (int(lft), int(rgt)),
                "label": "".join(sorted((names[lft], names[rgt]), key=_bow_key)),
            }
        )
    polygons = [[int(space_index[face_of[h]]) for h in reversed(d.out[v])] for v in range(d.n)]
    ray_length = 0.25 * d.size
    anchors = np.zeros((d.nspace, 2))
    for k, e in enumerate(d.arc_edges):
        v, w = int(d.order[k]), int(d.order[(k + 1) % d.nr])
        tips = [d.p[rays[r][0]] + 1.4 * ray_length * rays[r][1] for r in (v, w)]
        anchors[space_index[face_of[2 * e]]] = 0.5 * (tips[0] + tips[1])
    for f in d.inner:
        vs = [d.edges[h // 2][h % 2] for h in d.faces[f]]
        anchors[space_index[f]] = d.p[[v for v in vs if v < d.n]].mean(axis=0)
    labels = ["".join(sorted((names[a_], names[b_]), key=_bow_key)) for a_, b_ in member_spaces]
    return ForceDiagram(
        axes=d.axes,
        form=d.p,
        spaces=names,
        points=points,
        member_spaces=member_spaces,
        member_labels=labels,
        forces=d.t.copy(),
        segment_lengths=np.linalg.norm(
            points[member_spaces[:, 1]] - points[member_spaces[:, 0]], axis=1
        )
        if len(ends)
        else np.zeros(0),
        externals=externals,
        polygons=polygons,
        closure=mismatch,
        ray_length=ray_length,
        members=np.asarray(ends, np.int64).reshape(-1, 2),
        anchors=anchors,
    )


def _bow_key(name: str) -> tuple[int, str]:
    return (len(name), name)


def _segments_cross(p, q, a, b, eps) -> bool:
    return _first_crossing(p, q, a, b, eps) >= 0


def _first_crossing(p, q, a, b, eps) -> int:
    r, e = q - p, b - a
    denom = _cross(r[None], e)
    w = a - p[None]
    ok = np.abs(denom) > eps * eps
    t = np.where(ok, _cross(w, e) / np.where(ok, denom, 1.0), -1.0)
    u = np.where(ok, _cross(w, r[None]) / np.where(ok, denom, 1.0), -1.0)
    hit = ok & (t >= -1e-12) & (t <= 1 + 1e-12) & (u >= -1e-12) & (u <= 1 + 1e-12)
    col = ~ok & (np.abs(_cross(w, r[None])) <= eps * np.linalg.norm(r))
    if col.any():
        rr = float(np.dot(r, r))
        ta = np.einsum("ij,j->i", a[col] - p, r) / rr
        tb = np.einsum("ij,j->i", b[col] - p, r) / rr
        overlap = (np.maximum(ta, tb) > 1e-12) & (np.minimum(ta, tb) < 1 - 1e-12)
        hit[np.flatnonzero(col)[overlap]] = True
    found = np.flatnonzero(hit)
    return int(found[0]) if found.size else -1


def _trace(nv: int, edges: list[tuple[int, int]], keys: np.ndarray):
    """Faces of the embedding whose rotation at each vertex sorts half-edges by ``keys``.

    Half-edge 2e runs along edge e, 2e + 1 against it; each face is traced with
    itself on the left. Returns (out, position, face_of, faces).
    """
    ne = len(edges)
    out: list[list[int]] = [[] for _ in range(nv)]
    for e, (u, v) in enumerate(edges):
        out[u].append(2 * e)
        out[v].append(2 * e + 1)
    position = np.empty(2 * ne, np.int64)
    for v in range(nv):
        out[v].sort(key=lambda h: keys[h])
        for k, h in enumerate(out[v]):
            position[h] = k
    face_of = np.full(2 * ne, -1, np.int64)
    faces: list[list[int]] = []
    for h0 in range(2 * ne):
        if face_of[h0] >= 0:
            continue
        face, h = [], h0
        for _ in range(2 * ne + 1):
            face_of[h] = len(faces)
            face.append(h)
            u, v = edges[h // 2]
            head = v if h % 2 == 0 else u
            h = out[head][(position[h ^ 1] - 1) % len(out[head])]
            if h == h0:
                break
        faces.append(face)
    return out, position, face_of, faces


def _signed_area(p: np.ndarray, edges: list[tuple[int, int]], face: list[int]) -> float:
    tails = [edges[h // 2][h % 2] for h in face]
    q = p[tails]
    return 0.5 * float(np.sum(q[:, 0] * np.roll(q[:, 1], -1) - np.roll(q[:, 0], -1) * q[:, 1]))


def _components(nv: int, edges: list[tuple[int, int]]) -> int:
    parent = list(range(nv))

    def root(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for u, v in edges:
        ru, rv = root(u), root(v)
        if ru != rv:
            parent[ru] = rv
    return len({root(v) for v in range(nv)})
