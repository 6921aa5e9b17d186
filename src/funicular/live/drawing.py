"""Drawing a network in the live viewer: generated nets and edits of what is drawn.

:class:`Drawing` is the *Draw* folder without its widgets: every method checks
its input, then edits the :class:`~funicular.session.Session` through its public
methods, so each edit is undoable and a refused one (a
:class:`~funicular.errors.ModelError` naming the offending item) changes nothing.

*Create* replaces the whole model by a generated net (:mod:`funicular.examples.nets`)
as one undo step (:meth:`Session.replace_model`).

>>> from funicular.examples.nets import empty_model
>>> from funicular.session import Session
>>> d = Drawing(Session(empty_model()))
>>> d.create("grid", nx=3, ny=2, spacing=1.0)
>>> d.session.flush(); d.session.model.n_particles, d.session.model.n_springs
(6, 7)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validate import is_number
from ..errors import ModelError
from ..examples.nets import net
from ..model import Model

__all__ = [
    "Drawing",
    "particles_in_rect",
    "plane_point",
    "screen_points",
    "selected",
    "springs_between",
]


def _count(value: Any, low: int, what: str) -> int:
    if isinstance(value, bool) or not is_number(value) or value != int(value) or value < low:
        raise ModelError(f"{what} must be an integer >= {low}, got {value!r}")
    return int(value)


def _positive(value: Any, what: str, zero: bool = False) -> float:
    ok = not isinstance(value, bool) and is_number(value) and math.isfinite(value)
    if not ok or not (value >= 0 if zero else value > 0):
        raise ModelError(f"{what} must be a finite number {'>=' if zero else '>'} 0, got {value!r}")
    return float(value)


def plane_point(
    origin: Sequence[float], direction: Sequence[float], height: float = 0.0
) -> np.ndarray:
    """Where a click ray meets the drawing plane z = ``height``.

    Raises ModelError when the ray runs parallel to the plane or points away from it.

    >>> plane_point([0, 0, 5], [1, 0, -1]).tolist()
    [5.0, 0.0, 0.0]
    """
    o = np.asarray(origin, float).reshape(3)
    d = np.asarray(direction, float).reshape(3)
    if abs(d[2]) < 1e-12 * max(1.0, float(np.linalg.norm(d))):
        raise ModelError(f"the click ray runs parallel to the drawing plane z = {height:g}")
    t = (float(height) - o[2]) / d[2]
    if t < 0:
        raise ModelError(f"the click ray points away from the drawing plane z = {height:g}")
    p = o + t * d
    p[2] = float(height)
    return p


def screen_points(
    positions: np.ndarray,
    camera_position: Sequence[float],
    camera_wxyz: Sequence[float],
    fov: float,
    aspect: float,
) -> tuple[np.ndarray, np.ndarray]:
    """((n, 2) screen coordinates, (n,) in front): where a camera shows ``positions``.

    The camera is viser's: position and orientation quaternion (w, x, y, z) in
    world coordinates, looking along its +z with +y down (OpenCV), ``fov`` the
    vertical field of view in radians, ``aspect`` width / height. Screen
    coordinates run from (0, 0) at the upper left to (1, 1) at the lower right.

    >>> down = [0.0, 1.0, 0.0, 0.0]  # 180 degrees about x: looking along -z
    >>> uv, ahead = screen_points(np.array([[0.0, 0, 0]]), [0, 0, 10], down, 1.0, 1.0)
    >>> uv.tolist(), ahead.tolist()
    ([[0.5, 0.5]], [True])
    """
    x = np.asarray(positions, float).reshape(-1, 3)
    w, qx, qy, qz = (float(v) for v in camera_wxyz)
    rotation = np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)],
            [2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)],
            [2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )  # camera to world
    local = (x - np.asarray(camera_position, float)) @ rotation  # world to camera
    depth = local[:, 2]
    ahead = depth > 1e-9
    half = np.tan(0.5 * float(fov))
    with np.errstate(divide="ignore", invalid="ignore"):
        u = 0.5 + local[:, 0] / np.where(ahead, depth, 1.0) / (2 * half * float(aspect))
        v = 0.5 + local[:, 1] / np.where(ahead, depth, 1.0) / (2 * half)
    return np.stack([u, v], axis=1), ahead


def particles_in_rect(
    positions: np.ndarray,
    camera_position: Sequence[float],
    camera_wxyz: Sequence[float],
    fov: float,
    aspect: float,
    screen_min: Sequence[float],
    screen_max: Sequence[float],
) -> list[int]:
    """The particles a camera shows inside a screen rectangle (a box selection).

    The camera and the screen coordinates are those of :func:`screen_points`.
    Only particles in front of the camera count.

    >>> import numpy as np
    >>> down = [0.0, 1.0, 0.0, 0.0]  # 180 degrees about x: looking along -z
    >>> pts = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 0.0, 20.0]])
    >>> particles_in_rect(pts, [0, 0, 10], down, 1.0, 1.0, (0.4, 0.4), (0.6, 0.6))
    [0]
    """
    uv, ahead = screen_points(positions, camera_position, camera_wxyz, fov, aspect)
    u, v = uv[:, 0], uv[:, 1]
    (u0, v0), (u1, v1) = screen_min, screen_max
    inside = (
        ahead & (u >= min(u0, u1)) & (u <= max(u0, u1)) & (v >= min(v0, v1)) & (v <= max(v0, v1))
    )
    return np.flatnonzero(inside).tolist()


def springs_between(model: Model, particles: Sequence[int]) -> list[int]:
    """The springs whose two ends are both among ``particles``."""
    chosen = np.zeros(model.n_particles, bool)
    idx = np.asarray(list(particles), np.int64)
    chosen[idx[(idx >= 0) & (idx < model.n_particles)]] = True
    return np.flatnonzero(chosen[model.springs_ends].all(axis=1)).tolist()


class Drawing:
    """Drawing edits of one session (the *Draw* folder, without its widgets).

    Parameters
    ----------
    session : Session
        Every edit goes through its public methods (and so through its queue and
        its undo history).
    """

    def __init__(self, session: Any) -> None:
        self.session = session

    # ---------------------------------------------------------------- nets
    def create(self, kind: str, **parameters: Any) -> None:
        """Replace the model by the net ``kind`` (:func:`net`); one undo step brings it back."""
        self.session.replace_model(net(kind, **parameters))

    # --------------------------------------------------------- particles
    def add_particle(
        self,
        position: Sequence[float],
        *,
        mass: float = 1.0,
        fixed: bool | str = False,
        from_particle: int | None = None,
        stiffness: float = 1e3,
    ) -> int:
        """Add a particle at ``position``; from a particle, a spring joins them too.

        The new spring (from ``from_particle``) is unstressed: its rest length is the
        distance. Returns the new particle's index. One undo takes both back.
        """
        if from_particle is not None:
            self._particle(from_particle)
            _positive(stiffness, "new spring: stiffness")
        with self.session.undo_step():  # the particle and its spring: one undo step
            i = self.session.add_particle(position, mass=mass, fixed=fixed)
            if from_particle is not None:
                self.session.add_spring(int(from_particle), i, stiffness=float(stiffness))
        return i

    def draw_chain(
        self,
        i: int,
        j: int,
        n: int,
        *,
        mass: float = 1.0,
        stiffness: float = 1e3,
        rest_scale: float = 1.0,
    ) -> list[int]:
        """Join particles ``i`` and ``j`` by a chain of ``n`` springs; return its new particles.

        The ``n - 1`` new particles (of ``mass`` each) start evenly on the straight
        line; every link has stiffness ``stiffness`` and rest length ``rest_scale``
        times its drawn length. One undo takes the whole chain back.
        """
        a, b = self._pair(i, j, "draw chain")
        n = _count(n, 1, "draw chain: n")
        mass = _positive(mass, "draw chain: mass", zero=True)
        k = _positive(stiffness, "draw chain: stiffness")
        scale = _positive(rest_scale, "draw chain: rest length scale")
        x = self._positions()
        span = float(np.linalg.norm(x[b] - x[a]))
        if span == 0:
            raise ModelError(f"draw chain: particles {a} and {b} are at the same place")
        # n pieces in series of one spring get n times its stiffness and 1/n of its length
        with self.session.undo_step():  # the spring and its subdivision: one undo step
            s = self.session.add_spring(a, b, stiffness=k / n, rest_length=span * scale)
            if n == 1:
                return []
            first = self.session.subdivide_spring(s, mass, n=n)
        return list(range(first, first + n - 1))

    def connect(self, i: int, j: int, *, stiffness: float = 1e3, rest_scale: float = 1.0) -> int:
        """Join ``i`` and ``j`` by one spring (rest length ``rest_scale`` × their distance)."""
        a, b = self._pair(i, j, "connect")
        k = _positive(stiffness, "connect: stiffness")
        scale = _positive(rest_scale, "connect: rest length scale")
        x = self._positions()
        span = float(np.linalg.norm(x[b] - x[a]))
        if span == 0:
            raise ModelError(f"connect: particles {a} and {b} are at the same place")
        return self.session.add_spring(a, b, stiffness=k, rest_length=span * scale)

    def subdivide(self, s: int, n: int, *, mass: float = 0.0) -> list[int]:
        """Cut spring ``s`` into ``n`` (``n - 1`` new particles of ``mass``); return them."""
        first = self.session.subdivide_spring(s, mass, n=n)
        return list(range(first, first + _count(n, 2, "subdivide: n") - 1))

    def delete_particles(self, particles: Sequence[int]) -> None:
        """Delete particles (their springs go with them), highest index first."""
        chosen = self._particles(particles, "delete")
        for i in sorted(chosen, reverse=True):  # lower indices stay valid as we go
            self.session.remove_particle(i)

    def delete_springs(self, springs: Sequence[int]) -> None:
        """Delete springs, highest index first."""
        chosen = self._springs(springs, "delete")
        for s in sorted(chosen, reverse=True):
            self.session.remove_spring(s)

    # --------------------------------------------------------- selections
    def fix(self, particles: Sequence[int], axes: str = "xyz") -> None:
        """Restrain the particles where they are on ``axes`` (one undo step)."""
        self.session.fix(self._particles(particles, "fix"), _axes(axes, "fix"))

    def release(self, particles: Sequence[int], axes: str = "xyz") -> None:
        """Free the particles on ``axes`` (one undo step)."""
        self.session.release(self._particles(particles, "release"), _axes(axes, "release"))

    def set_mass(self, particles: Sequence[int], mass: float) -> None:
        """Give each particle ``mass`` (one undo step)."""
        self.session.set_mass(self._particles(particles, "set mass"), mass)

    def set_load(self, particles: Sequence[int], force: Sequence[float]) -> None:
        """Set the point load on each particle to ``force`` (one undo step)."""
        self.session.set_load(self._particles(particles, "set load"), force)

    def set_stiffness(self, springs: Sequence[int], k: float) -> None:
        """Set the stiffness of the springs to ``k`` (one undo step)."""
        k = _positive(k, "set stiffness: k")
        self.session.set_stiffness(k, springs=self._springs(springs, "set stiffness"))

    def set_rest_length(self, springs: Sequence[int], length: float) -> None:
        """Set the rest length of the springs (one undo step)."""
        length = _positive(length, "set rest length", zero=True)
        self.session.set_rest_lengths(length, springs=self._springs(springs, "set rest length"))

    def set_group(self, springs: Sequence[int], name: str) -> None:
        """Put the springs in the group ``name`` ("" takes them out of any)."""
        if not isinstance(name, str) or not name.isprintable():
            raise ModelError(f"group: a name must be printable text, got {name!r}")
        self.session.set_group(self._springs(springs, "group"), name.strip())

    # -------------------------------------------------------------- checks
    def _model(self) -> Model:
        self.session.flush()  # indices refer to the model once the queued edits apply
        return self.session.model

    def _positions(self) -> np.ndarray:
        return np.asarray(self.session.state.positions)

    def _particle(self, i: Any) -> int:
        n = self._model().n_particles
        if isinstance(i, bool) or not is_number(i) or i != int(i) or not 0 <= i < n:
            raise ModelError(f"particle {i!r} does not exist (the model has {n} particles)")
        return int(i)

    def _pair(self, i: Any, j: Any, what: str) -> tuple[int, int]:
        a, b = self._particle(i), self._particle(j)
        if a == b:
            raise ModelError(f"{what}: pick two different particles (both are {a})")
        return a, b

    def _particles(self, items: Any, what: str) -> list[int]:
        chosen = selected(items, f"{what}: no particles selected")
        return [self._particle(i) for i in chosen]

    def _springs(self, items: Any, what: str) -> list[int]:
        chosen = selected(items, f"{what}: no springs selected")
        m = self._model().n_springs
        for s in chosen:
            if isinstance(s, bool) or not is_number(s) or s != int(s) or not 0 <= s < m:
                raise ModelError(f"spring {s!r} does not exist (the model has {m} springs)")
        return [int(s) for s in chosen]


def selected(items: Any, empty: str) -> list:
    """The distinct items of a selection (one item, a sequence or an array), in order;
    ModelError(``empty``) when there are none."""
    if isinstance(items, np.ndarray):
        items = items.ravel().tolist()
    if items is None or isinstance(items, (str, bytes)) or not isinstance(items, Sequence):
        items = [] if items is None else [items]
    out = list(dict.fromkeys(items))
    if not out:
        raise ModelError(empty)
    return out


def _axes(axes: Any, what: str) -> str:
    if not isinstance(axes, str) or not axes or set(axes) - set("xyz"):
        raise ModelError(f"{what}: axes must be letters among 'xyz', got {axes!r}")
    return axes
