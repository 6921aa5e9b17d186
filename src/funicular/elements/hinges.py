"""Shell bending: a hinge energy on the dihedral angle of each pair of triangles.

A hinge (i, j, k, l) joins the triangles (i, j, k) and (j, i, l), which share the edge
i–j (discrete shells, Grinspun, Hirani, Desbrun & Schröder 2003). Its angle θ is the
rotation about e = x_j − x_i (right hand) that takes the first triangle's normal
n₁ = (x_j − x_i) × (x_k − x_i) to the second's, n₂ = (x_i − x_j) × (x_l − x_j): zero
where the two lie flat, and

    θ = atan2((n₁ × n₂) · e / |e|,  n₁ · n₂).

Its energy is ½ k φ², with φ = θ − θ̄ wrapped into (−π, π] (θ̄ the rest angle: zero for a
flat plate, or the angle as drawn), and the moment it reports is M = k φ (N·m, about the
edge; M / |e| per unit length). :func:`hinge_stiffness` maps a plate's rigidity
D = E t³ / 12 (1 − ν²) to k = D |ē|² / (Ā₁ + Ā₂) on the rest edge and triangle areas
(``docs/elements.md`` derives it), and :func:`net_hinges` builds the hinges of a
triangulated net.

The gradient and Hessian are exact: θ is evaluated in second-order forward
differentiation (each quantity carries its 12 first and 12 × 12 second derivatives in the
hinge's coordinates), so they are the derivatives of the same formula to round-off. The
energy is not convex; the ``"pd"`` treatment keeps the Gauss–Newton part k ∇φ ∇φᵀ.

>>> import numpy as np
>>> x = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0.0]])
>>> h = Hinges([[0, 1, 2, 3]], stiffness=[2.0])
>>> float(h.angles(x)[0]), h.energy(x)
(0.0, 0.0)
>>> x[3, 2] = 1.0  # lift the second wing: the hinge folds by 45 degrees
>>> round(float(np.degrees(h.angles(x)[0])), 9)
-45.0
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from ..errors import ModelError

__all__ = ["Hinges", "hinge_stiffness", "net_hinges", "plate_rigidity", "triangles_of_net"]

_N = 12  # coordinates of a hinge


class _Jet:
    """Values with their gradient and Hessian in the hinge's 12 coordinates, per hinge
    (``second`` False: the gradient alone, every Hessian left None)."""

    __slots__ = ("v", "g", "h", "second")

    def __init__(
        self, v: np.ndarray, g: np.ndarray, h: np.ndarray | None, second: bool = True
    ) -> None:
        self.v, self.g, self.h = v, g, h  # h None: zero (a linear quantity)
        self.second = second

    def __add__(self, o: _Jet) -> _Jet:
        return _Jet(self.v + o.v, self.g + o.g, _sum(self.h, o.h), self.second)

    def __sub__(self, o: _Jet) -> _Jet:
        h = _sum(self.h, None if o.h is None else -o.h)
        return _Jet(self.v - o.v, self.g - o.g, h, self.second)

    def __mul__(self, o: _Jet) -> _Jet:
        g = self.v[:, None] * o.g + o.v[:, None] * self.g
        if not self.second:
            return _Jet(self.v * o.v, g, None, False)
        cross = np.einsum("mi,mj->mij", self.g, o.g)
        h = cross + cross.transpose(0, 2, 1)
        if self.h is not None:
            h += o.v[:, None, None] * self.h
        if o.h is not None:
            h += self.v[:, None, None] * o.h
        return _Jet(self.v * o.v, g, h)


def _sum(a: np.ndarray | None, b: np.ndarray | None) -> np.ndarray | None:
    if a is None:
        return b
    return a if b is None else a + b


def _zero_h(m: int, h: np.ndarray | None) -> np.ndarray:
    return np.zeros((m, _N, _N)) if h is None else h


def _atan2(y: _Jet, x: _Jet, shift: np.ndarray) -> _Jet:
    """atan2(y, x) − shift wrapped into (−π, π], with its derivatives (shift: constants)."""
    r2 = y.v * y.v + x.v * x.v
    value = np.arctan2(y.v, x.v) - shift
    value = value - 2 * np.pi * np.ceil((value - np.pi) / (2 * np.pi))
    dy, dx = x.v / r2, -y.v / r2
    g = dy[:, None] * y.g + dx[:, None] * x.g
    if not y.second:
        return _Jet(value, g, None, False)
    r4 = r2 * r2
    dyy, dxx, dxy = -2 * x.v * y.v / r4, 2 * x.v * y.v / r4, (y.v * y.v - x.v * x.v) / r4
    gy, gx = y.g, x.g
    h = (
        dyy[:, None, None] * np.einsum("mi,mj->mij", gy, gy)
        + dxx[:, None, None] * np.einsum("mi,mj->mij", gx, gx)
        + dxy[:, None, None] * (np.einsum("mi,mj->mij", gy, gx) + np.einsum("mi,mj->mij", gx, gy))
    )
    m = len(value)
    h += dy[:, None, None] * _zero_h(m, y.h) + dx[:, None, None] * _zero_h(m, x.h)
    return _Jet(value, g, h)


def _sqrt(u: _Jet) -> _Jet:
    s = np.sqrt(u.v)
    d1, d2 = 0.5 / s, -0.25 / (s * u.v)
    if not u.second:
        return _Jet(s, d1[:, None] * u.g, None, False)
    h = d2[:, None, None] * np.einsum("mi,mj->mij", u.g, u.g)
    if u.h is not None:
        h += d1[:, None, None] * u.h
    return _Jet(s, d1[:, None] * u.g, h)


def _divide(u: _Jet, w: _Jet) -> _Jet:
    """u / w."""
    inv_v = 1.0 / w.v
    g = -(inv_v * inv_v)[:, None] * w.g
    if not w.second:
        return u * _Jet(inv_v, g, None, False)
    h = 2 * (inv_v**3)[:, None, None] * np.einsum("mi,mj->mij", w.g, w.g)
    if w.h is not None:
        h -= (inv_v * inv_v)[:, None, None] * w.h
    return u * _Jet(inv_v, g, h)


def _cross(a: list[_Jet], b: list[_Jet]) -> list[_Jet]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _dot(a: list[_Jet], b: list[_Jet]) -> _Jet:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _coordinates(p: np.ndarray, second: bool = True) -> list[list[_Jet]]:
    """The 4 × 3 coordinates of each hinge (m, 4, 3) as jets of themselves."""
    m = len(p)
    out = []
    for a in range(4):
        row = []
        for c in range(3):
            g = np.zeros((m, _N))
            g[:, 3 * a + c] = 1.0
            row.append(_Jet(p[:, a, c], g, None, second))
        out.append(row)
    return out


def _minus(a: list[_Jet], b: list[_Jet]) -> list[_Jet]:
    return [a[c] - b[c] for c in range(3)]


def _angle_jet(p: np.ndarray, rest: np.ndarray, second: bool = True) -> _Jet:
    """φ = θ − θ̄ (wrapped) with its exact derivatives, for hinges at positions p (m, 4, 3)
    (``second`` False: the gradient alone)."""
    xi, xj, xk, xl = _coordinates(p, second)
    e = _minus(xj, xi)
    n1 = _cross(e, _minus(xk, xi))
    n2 = _cross(_minus(xi, xj), _minus(xl, xj))
    sine = _divide(_dot(_cross(n1, n2), e), _sqrt(_dot(e, e)))
    return _atan2(sine, _dot(n1, n2), rest)


def _plain_angles(p: np.ndarray) -> np.ndarray:
    """θ of hinges at positions p (m, 4, 3), values only."""
    e = p[:, 1] - p[:, 0]
    n1 = np.cross(e, p[:, 2] - p[:, 0])
    n2 = np.cross(p[:, 0] - p[:, 1], p[:, 3] - p[:, 1])
    sine = np.einsum("mi,mi->m", np.cross(n1, n2), e) / np.linalg.norm(e, axis=1)
    return np.arctan2(sine, np.einsum("mi,mi->m", n1, n2))


def _wrap(angle: np.ndarray) -> np.ndarray:
    return angle - 2 * np.pi * np.ceil((angle - np.pi) / (2 * np.pi))


class Hinges:
    """Bending hinges between pairs of triangles (an :class:`~funicular.elements.ElementSet`).

    Parameters
    ----------
    particles : (m, 4) int
        Each hinge's particles (i, j, k, l): the shared edge i–j, then the wing k of the
        triangle (i, j, k) and the wing l of the triangle (j, i, l).
    stiffness : (m,) float
        k of each hinge (N·m per radian), at least 0.
    rest_angle : (m,) float, optional
        θ̄ of each hinge in radians, in (−π, π] (default 0: flat).
    """

    kind: ClassVar[str] = "hinge"
    reports = "moment"  # what member_forces gives (the command line's summary)
    file_block: ClassVar[str] = "hinges"
    arity: ClassVar[int] = 4
    convex: ClassVar[bool] = False
    index = None

    def __init__(
        self,
        particles: np.ndarray | Sequence[Sequence[int]],
        stiffness: np.ndarray | Sequence[float] | float,
        rest_angle: np.ndarray | Sequence[float] | float = 0.0,
    ) -> None:
        p = np.asarray(particles, np.int64).reshape(-1, 4)
        m = len(p)
        k = np.broadcast_to(np.asarray(stiffness, float), (m,)).copy()
        rest = np.broadcast_to(np.asarray(rest_angle, float), (m,)).copy()
        for j in range(m):
            if len(set(p[j].tolist())) < 4:
                raise ModelError(f"hinge {j}: its four particles must differ, got {p[j].tolist()}")
            if not (np.isfinite(k[j]) and k[j] >= 0):
                raise ModelError(f"hinge {j}: stiffness must be a number >= 0, got {float(k[j])!r}")
            if not (np.isfinite(rest[j]) and -np.pi < rest[j] <= np.pi):
                raise ModelError(
                    f"hinge {j}: rest angle must be in (-pi, pi], got {float(rest[j])!r}"
                )
        self.particles = p
        self.stiffness = k
        self.rest_angle = rest

    def __len__(self) -> int:
        return len(self.particles)

    def __repr__(self) -> str:
        return f"<Hinges: {len(self)} hinges>"

    def angles(self, x: np.ndarray) -> np.ndarray:
        """(m,) each hinge's dihedral angle θ in (−π, π] at positions ``x``."""
        return _plain_angles(np.asarray(x, float)[self.particles])

    def _phi(self, x: np.ndarray) -> np.ndarray:
        return _wrap(self.angles(x) - self.rest_angle)

    def energy(self, x: np.ndarray) -> float:
        """Σ ½ k (θ − θ̄)²."""
        phi = self._phi(x)
        return 0.5 * float(np.sum(self.stiffness * phi * phi))

    def _jet(self, x: np.ndarray, second: bool = True) -> _Jet:
        return _angle_jet(np.asarray(x, float)[self.particles], self.rest_angle, second)

    def forces(self, x: np.ndarray) -> np.ndarray:
        """Minus the energy gradient (n, 3): −k φ ∇φ summed on the particles."""
        out = np.zeros((len(x), 3))
        if len(self):
            phi = self._jet(x, second=False)
            grad = (self.stiffness * phi.v)[:, None] * phi.g
            np.add.at(out, self.particles.ravel(), -grad.reshape(-1, 3))
        return out

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        """(m, 12, 12): k (∇φ ∇φᵀ + φ ∇²φ); ``"pd"``: the first term alone."""
        if not len(self):
            return np.zeros((0, _N, _N))
        phi = self._jet(x)
        k = self.stiffness[:, None, None]
        blocks = k * np.einsum("mi,mj->mij", phi.g, phi.g)
        if treatment == "exact":
            blocks = blocks + k * phi.v[:, None, None] * phi.h
        return blocks

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        """(m,) each hinge's moment k (θ − θ̄) about its edge (N·m)."""
        return self.stiffness * self._phi(x)

    def scaled(self, factor: float) -> Hinges:
        """The hinges with every stiffness times ``factor``."""
        return Hinges(self.particles, self.stiffness * factor, self.rest_angle)

    def attributes(self, j: int) -> list[tuple[str, float]]:
        """Hinge ``j``'s stiffness and rest angle."""
        return [("stiffness", float(self.stiffness[j])), ("rest_angle", float(self.rest_angle[j]))]


def plate_rigidity(modulus: float, thickness: float, poisson: float = 0.0) -> float:
    """D = E t³ / 12 (1 − ν²), the bending rigidity of a plate (N·m)."""
    return modulus * thickness**3 / (12.0 * (1.0 - poisson**2))


def hinge_stiffness(particles: np.ndarray, positions: np.ndarray, rigidity: float) -> np.ndarray:
    """(m,) k = D |e|² / (A₁ + A₂) of hinges (m, 4) on the triangles at ``positions``.

    On a mesh of equilateral triangles the hinges' energy is then that of a plate of
    rigidity D (with a Poisson's term of ν = 1/3, which a simply supported or clamped
    polygonal plate integrates away); ``docs/elements.md`` derives it.
    """
    p = np.asarray(positions, float)[np.asarray(particles, np.int64).reshape(-1, 4)]
    e = p[:, 1] - p[:, 0]
    a1 = 0.5 * np.linalg.norm(np.cross(e, p[:, 2] - p[:, 0]), axis=1)
    a2 = 0.5 * np.linalg.norm(np.cross(p[:, 0] - p[:, 1], p[:, 3] - p[:, 1]), axis=1)
    area = a1 + a2
    bad = np.flatnonzero(~(area > 0))
    if len(bad):
        raise ModelError(f"hinge {int(bad[0])}: its triangles have no area")
    return rigidity * np.einsum("mi,mi->m", e, e) / area


def triangles_of_net(faces: Sequence[Sequence[int]]) -> np.ndarray:
    """(t, 3) triangles of a net's faces: each triangle as it is, each quad (a, b, c, d)
    split along its diagonal a–c, a larger polygon as a fan from its first corner."""
    out = []
    for f, face in enumerate(faces):
        face = [int(v) for v in face]
        if len(face) < 3:
            raise ModelError(f"face {f}: a face needs at least 3 particles, got {len(face)}")
        out.extend([face[0], face[s], face[s + 1]] for s in range(1, len(face) - 1))
    return np.asarray(out, np.int64).reshape(-1, 3)


def net_hinges(
    triangles: np.ndarray | Sequence[Sequence[int]],
    positions: np.ndarray,
    *,
    rigidity: float | None = None,
    stiffness: float | None = None,
    rest: str = "flat",
) -> Hinges:
    """The hinges of a triangulated net: one on each edge that two triangles share.

    Parameters
    ----------
    triangles : (t, 3) int
        The net's triangles (:func:`triangles_of_net` makes them from its faces).
    positions : (n, 3) float
        The drawn positions (the rest edges and areas, and the drawn angles).
    rigidity : float, optional
        The plate's D (N·m): each hinge's stiffness by :func:`hinge_stiffness`.
    stiffness : float, optional
        One k for every hinge instead (give one of the two).
    rest : {"flat", "drawn"}
        Rest angle zero, or the angle as drawn.

    Raises
    ------
    ModelError
        Neither or both of ``rigidity`` and ``stiffness``; an edge shared by more than
        two triangles; an unknown ``rest``.

    >>> import numpy as np
    >>> x = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    >>> net_hinges([[0, 1, 2], [0, 2, 3]], x, stiffness=1.0).particles.tolist()
    [[2, 0, 1, 3]]
    """
    if (rigidity is None) == (stiffness is None):
        raise ModelError("net hinges: give one of rigidity and stiffness")
    if rest not in ("flat", "drawn"):
        raise ModelError(f"net hinges: rest must be 'flat' or 'drawn', got {rest!r}")
    tri = np.asarray(triangles, np.int64).reshape(-1, 3)
    seen: dict[tuple[int, int], tuple[int, int, int]] = {}
    hinges = []
    for t, (a, b, c) in enumerate(tri.tolist()):
        for i, j, k in ((a, b, c), (b, c, a), (c, a, b)):
            key = (min(i, j), max(i, j))
            if key not in seen:
                seen[key] = (i, j, k)
                continue
            first = seen[key]
            if first[0] < 0:
                raise ModelError(f"triangle {t}: edge {key[0]}-{key[1]} is in three triangles")
            fi, fj, fk = first
            hinges.append([fi, fj, fk, k])  # the second triangle is (j, i, l) oriented
            seen[key] = (-1, -1, -1)
    p = np.asarray(hinges, np.int64).reshape(-1, 4)
    x = np.asarray(positions, float)
    k = hinge_stiffness(p, x, rigidity) if rigidity is not None else np.full(len(p), stiffness)
    rest_angle = _plain_angles(x[p]) if rest == "drawn" and len(p) else 0.0
    return Hinges(p, k, rest_angle)


def hinges_from_block(entries: list, n: int) -> Hinges:
    """The model file's ``hinges`` block as a set: each entry
    ``{"particles": [i, j, k, l], "stiffness": k, "rest_angle": θ̄}`` (θ̄ optional, 0).

    Raises
    ------
    ModelError
        An entry that is not an object, a particle out of range, a value that is not a
        number or out of range; the message names the hinge.
    """
    from .._validate import index, number
    from ..errors import quote

    particles, stiffness, rest = [], [], []
    for h, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ModelError(f"hinge {h}: must be an object, got {quote(entry)}")
        p = entry.get("particles")
        if not isinstance(p, list) or len(p) != 4:
            raise ModelError(
                f"hinge {h}: 'particles' must be four particle indices, got {quote(p)}"
            )
        ids = [index(v, f"hinge {h}: particle") for v in p]
        for i in ids:
            if not 0 <= i < n:
                raise ModelError(
                    f"hinge {h}: particle {i} is out of range (the model has {n} particles)"
                )
        particles.append(ids)
        if "stiffness" not in entry:
            raise ModelError(f"hinge {h}: 'stiffness' is missing")
        stiffness.append(number(entry["stiffness"], f"hinge {h}: stiffness"))
        rest.append(number(entry.get("rest_angle", 0.0), f"hinge {h}: rest angle"))
    return Hinges(np.asarray(particles, np.int64).reshape(-1, 4), stiffness, rest)


def hinges_block(hinges: Hinges) -> list[dict]:
    """The set as the model file's ``hinges`` entries (what :func:`hinges_from_block` reads)."""
    return [
        {"particles": p, "stiffness": k, "rest_angle": r}
        for p, k, r in zip(
            hinges.particles.tolist(),
            hinges.stiffness.tolist(),
            hinges.rest_angle.tolist(),
            strict=True,
        )
    ]
