"""Session edits: pure operations on a :class:`World` (a model and the state moving with it).

Each edit is a small frozen object holding its (already validated) arguments.
``apply(world, t)`` changes a *copy* of the world by replacing the arrays it
changes, never writing into one, so the worlds an undo history keeps share
the unchanged arrays; topology edits go through the model's own operations
(:meth:`~funicular.model.Model.without_particle`, :meth:`~funicular.model.Model.with_spring`,
:meth:`~funicular.model.Model.subdivided`, :meth:`~funicular.model.Model.select_springs`).
``apply`` returns a :class:`Change`: which particle each new one was before
(for undo) and the edit *as applied*, with whatever it read from the moving
state written in, so that replaying the applied edits on the initial model
gives the same model without stepping.

Edits with a ``key`` set one value of one set of items (a support's position,
a load, a rest length): consecutive ones with the same key are one undo step
(a drag, a slider), and one still waiting is superseded by the next.
"""

from __future__ import annotations

import copy
import threading
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .._validate import index as _index
from ..errors import FunicularError, ModelError
from ..model import Model
from .items import frozen, particle, particles, replace_rows, selection, spring, support

ALL = "*"  # the target set of an edit on every item
_INTERRUPTED = "solve_static: interrupted because the session is stopping"


@dataclass
class World:
    """Everything an edit may change; :meth:`copy` is shallow (arrays are replaced, not written)."""

    model: Model
    positions: np.ndarray  # (n, 3), read-only
    velocities: np.ndarray  # (n, 3), read-only
    integrator: str
    dt: float
    drag: float
    motions: dict = field(default_factory=dict)  # particle -> (velocity (3,), end time, target)

    @classmethod
    def at_rest(cls, model: Model, integrator: str, dt: float, drag: float) -> World:
        """``model`` at rest in its drawn positions."""
        return cls(
            model,
            frozen(model.positions),
            frozen(np.zeros_like(model.positions)),
            integrator,
            dt,
            drag,
        )

    def copy(self) -> World:
        return World(
            copy.copy(self.model),
            self.positions,
            self.velocities,
            self.integrator,
            self.dt,
            self.drag,
            dict(self.motions),
        )


class Change(NamedTuple):
    """What applying an edit did."""

    mapping: np.ndarray | None  # each particle after: its index before (-1: new); None: the same
    record: Edit  # the edit as applied (what it read from the state written in)


class Interrupted(FunicularError):
    """An edit gave up because the session is stopping."""


@dataclass(frozen=True, eq=False)
class Edit:
    """One change to a :class:`World`. Subclasses set ``name`` and ``kind``."""

    name: ClassVar[str] = "edit"
    kind: ClassVar[str] = "value"  # "value" | "topology" | "reset" | "undo"
    whole: ClassVar[bool] = False  # undo brings the whole world before it back
    undoable: ClassVar[bool] = True
    #: Edits submitted with the same ``step`` (see :meth:`Session.undo_step`) are one
    #: undo step, whatever their kinds.
    step: Hashable | None = field(default=None, kw_only=True)

    @property
    def key(self) -> tuple[str, Any] | None:
        """(what, targets): a later edit with an equal key supersedes this one; None: never."""
        return None

    @property
    def merge(self) -> Hashable | None:
        """Consecutive edits with the same merge key are one undo step (default: the key,
        or the step they were submitted in)."""
        return self.key if self.step is None else ("step", self.step)

    def apply(self, w: World, t: float) -> Change:
        """Apply the edit to ``w`` at time ``t``; what changed (for undo and the journal).

        Every edit that changes the world defines it; undo and redo are carried out
        by the history instead, which never calls this.
        """
        raise TypeError(f"{type(self).__name__} is not applied to a world on its own")

    def check(self, w: World, t: float) -> Change:
        """Apply to the validation mirror (the same as :meth:`apply` unless costly)."""
        return self.apply(w, t)

    def checked(self, change: Change) -> Edit:
        """The edit to queue once :meth:`check` passed (may note what the check saw)."""
        return self


# ------------------------------------------------------------------ values
@dataclass(frozen=True, eq=False)
class MoveSupport(Edit):
    i: int
    position: np.ndarray
    name: ClassVar[str] = "move_support"

    @property
    def key(self):
        return ("support", frozenset([self.i]))

    def apply(self, w: World, t: float) -> Change:
        i = support(w.model, self.i)
        mask = w.model.fixed[i]
        p = self.position
        w.model.positions = replace_rows(
            w.model.positions, i, np.where(mask, p, w.model.positions[i])
        )
        w.positions = frozen(replace_rows(w.positions, i, np.where(mask, p, w.positions[i])))
        w.velocities = frozen(replace_rows(w.velocities, i, np.where(mask, 0.0, w.velocities[i])))
        w.motions.pop(i, None)
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class DragSupport(Edit):
    i: int
    target: np.ndarray
    duration: float
    name: ClassVar[str] = "drag_support"

    def apply(self, w: World, t: float) -> Change:
        i = support(w.model, self.i)
        mask = w.model.fixed[i]
        velocity = np.where(mask, (self.target - w.positions[i]) / self.duration, 0.0)
        w.velocities = frozen(
            replace_rows(w.velocities, i, np.where(mask, velocity, w.velocities[i]))
        )
        w.motions[i] = (velocity, t + self.duration, self.target)
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class Arrive(Edit):
    """A dragged support reached its target: it stops there, and the model's support follows."""

    i: int
    target: np.ndarray
    name: ClassVar[str] = "arrive"
    undoable: ClassVar[bool] = False

    def apply(self, w: World, t: float) -> Change:
        i, mask = self.i, w.model.fixed[self.i]
        w.motions.pop(i, None)
        w.model.positions = replace_rows(
            w.model.positions, i, np.where(mask, self.target, w.model.positions[i])
        )
        w.positions = frozen(
            replace_rows(w.positions, i, np.where(mask, self.target, w.positions[i]))
        )
        w.velocities = frozen(replace_rows(w.velocities, i, np.where(mask, 0.0, w.velocities[i])))
        return Change(None, self)


def arrivals(world: World, state: Any) -> tuple[World, list[Arrive]]:
    """The supports whose drag has ended by ``state.time`` land on their targets.

    Returns a new world holding ``state`` with them landed, and their :class:`Arrive`
    edits (for the journal); ``world`` itself and none are returned when none has.
    """
    t = state.time
    landed = [
        Arrive(i, target) for i, (_, end, target) in world.motions.items() if t >= end - 1e-12
    ]
    if not landed:
        return world, []
    new = world.copy()
    new.positions, new.velocities = state.positions, state.velocities
    for arrival in landed:
        arrival.apply(new, t)
    return new, landed


@dataclass(frozen=True, eq=False)
class SetGravity(Edit):
    vector: np.ndarray
    name: ClassVar[str] = "set_gravity"

    @property
    def key(self):
        return ("gravity", ALL)

    def apply(self, w: World, t: float) -> Change:
        w.model.gravity = self.vector.copy()
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class SetParticles(Edit):
    """Set ``attribute`` ("loads" or "masses") of ``particles`` (one index or several)."""

    attribute: str
    particles: int | tuple[int, ...]
    value: Any
    label: str  # the public edit name

    @property
    def name(self) -> str:  # type: ignore[override]
        return self.label

    @property
    def key(self):
        return (self.attribute, frozenset(np.atleast_1d(self.particles).tolist()))

    def apply(self, w: World, t: float) -> Change:
        rows = particles(w.model, self.particles)
        setattr(
            w.model,
            self.attribute,
            replace_rows(getattr(w.model, self.attribute), rows, self.value),
        )
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class SetDrag(Edit):
    c: float
    name: ClassVar[str] = "set_drag"

    @property
    def key(self):
        return ("drag", ALL)

    def apply(self, w: World, t: float) -> Change:
        w.drag = self.c
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class SetIntegrator(Edit):
    integrator: str
    dt: float | None
    name: ClassVar[str] = "set_integrator"

    def apply(self, w: World, t: float) -> Change:
        w.integrator = self.integrator
        if self.dt is not None:
            w.dt = self.dt
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class SpringValues(Edit):
    """Set (``value``) or scale (``scale``) one spring property of a selection.

    ``springs`` (indices) or ``group`` (a name) select; neither means every spring.
    """

    what: str  # "rest length" | "stiffness" | "damping"
    attribute: str  # the model array
    value: Any
    scale: float | None
    springs: int | tuple[int, ...] | None
    group: str | None

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"set {self.what}"

    @property
    def key(self):
        if self.scale is not None or self.group is not None:
            return None  # a scale compounds; a group's members are known only when applied
        targets = ALL if self.springs is None else frozenset(np.atleast_1d(self.springs).tolist())
        return (self.attribute, targets)

    def apply(self, w: World, t: float) -> Change:
        model = w.model
        index = selection(model, self.springs, self.group, self.what)
        if self.attribute in ("springs_stiffness", "springs_rest_lengths"):
            fd = model.springs_is_force_density[index]
            if fd.any():  # its force is q·l: a stiffness or rest length would break that
                s = int(np.arange(model.n_springs)[index][int(np.argmax(fd))])
                raise ModelError(
                    f"spring {s} is a force-density spring: it has no {self.what} "
                    "(its force is q·l; change its force density, or select elastic springs)"
                )
        if self.attribute == "springs_stiffness" and self.scale is not None:
            k = model.springs_stiffness.copy()
            ea = model.springs_EA.copy()
            k[index] *= self.scale
            ea[index] *= self.scale
            model.springs_stiffness, model.springs_EA = k, ea
            return Change(None, self)
        current = getattr(model, self.attribute)
        if self.scale is not None:
            new = current[index] * self.scale
        else:
            new = np.asarray(self.value, float)
            if new.ndim == 1 and len(new) != len(current[index]):
                raise ModelError(
                    f"{self.what}: {len(new)} values for {len(current[index])} springs"
                )
            if new.ndim > 1:
                raise ModelError(f"{self.what}: give a number or one number per spring")
            new = np.broadcast_to(new, current[index].shape)
        damping = self.attribute == "springs_damping"
        bad = ~(np.isfinite(new) & ((new >= 0) if damping else (new > 0)))
        if bad.any():
            s = int(np.arange(len(current))[index][int(np.argmax(bad))])
            bound = ">= 0" if damping else "> 0"
            raise ModelError(
                f"spring {s}: {self.what} must be finite and {bound}, got {float(new[bad][0])}"
            )
        setattr(model, self.attribute, replace_rows(current, index, new))
        if self.attribute == "springs_stiffness":
            model.springs_EA = replace_rows(model.springs_EA, index, np.nan)  # k replaces EA
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class SetGroup(Edit):
    springs: tuple[int, ...]
    group: str
    name: ClassVar[str] = "set_group"

    @property
    def key(self):
        return ("springs_groups", frozenset(self.springs))

    def apply(self, w: World, t: float) -> Change:
        rows = np.array([spring(w.model, s) for s in self.springs], np.int64)
        w.model.springs_groups = replace_rows(w.model.springs_groups, rows, self.group)
        return Change(None, self)


# ---------------------------------------------------------------- topology
@dataclass(frozen=True, eq=False)
class Fix(Edit):
    """Restrain ``particles`` on ``mask`` where they are (``at``: their positions, once applied)."""

    particles: int | tuple[int, ...]
    mask: np.ndarray
    at: np.ndarray | None = None
    name: ClassVar[str] = "fix"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        rows = particles(w.model, self.particles)
        at = w.positions[rows] if self.at is None else self.at
        model = w.model
        model.fixed = replace_rows(model.fixed, rows, model.fixed[rows] | self.mask)
        model.positions = replace_rows(
            model.positions, rows, np.where(self.mask, at, model.positions[rows])
        )
        w.velocities = frozen(
            replace_rows(w.velocities, rows, np.where(self.mask, 0.0, w.velocities[rows]))
        )
        return Change(None, replace(self, at=np.array(at)))


@dataclass(frozen=True, eq=False)
class Release(Edit):
    particles: int | tuple[int, ...]
    mask: np.ndarray
    name: ClassVar[str] = "release"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        rows = particles(w.model, self.particles)
        w.model.fixed = replace_rows(w.model.fixed, rows, w.model.fixed[rows] & ~self.mask)
        for i in np.atleast_1d(rows).tolist():
            if i in w.motions and not w.model.fixed[i].any():
                w.motions.pop(i)
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class AddParticle(Edit):
    position: np.ndarray
    mass: float
    mask: np.ndarray
    name: ClassVar[str] = "add_particle"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        n = w.model.n_particles
        w.model = w.model.with_particle(self.position, mass=self.mass, fixed=self.mask.tolist())
        w.positions = frozen(np.vstack([w.positions, self.position[None]]))
        w.velocities = frozen(np.vstack([w.velocities, np.zeros((1, 3))]))
        return Change(np.append(np.arange(n), -1), self)


@dataclass(frozen=True, eq=False)
class RemoveParticle(Edit):
    i: int
    name: ClassVar[str] = "remove_particle"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        i = particle(w.model, self.i)
        keep = np.arange(w.model.n_particles) != i
        w.model = w.model.without_particle(i)
        w.positions = frozen(w.positions[keep])
        w.velocities = frozen(w.velocities[keep])
        w.motions = {(k - (k > i)): v for k, v in w.motions.items() if k != i}
        return Change(np.flatnonzero(keep), self)


@dataclass(frozen=True, eq=False)
class AddSpring(Edit):
    """A new spring; without ``rest_length`` the particles' distance when it applies.

    ``fallback`` is the distance the check saw, used if the ends meet meanwhile.
    """

    i: int
    j: int
    options: dict
    rest_length: float | None = None
    fallback: float | None = None
    name: ClassVar[str] = "add_spring"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        rest = self.rest_length
        if rest is None:
            a, b = _index(self.i, "spring end"), _index(self.j, "spring end")
            n = w.model.n_particles
            if 0 <= a < n and 0 <= b < n:
                rest = float(np.linalg.norm(w.positions[b] - w.positions[a]))
                if rest == 0 and self.fallback is not None:
                    rest = self.fallback  # the ends met since the edit was checked
        w.model = w.model.with_spring(self.i, self.j, rest_length=rest, **self.options)
        return Change(None, replace(self, rest_length=float(w.model.springs_rest_lengths[-1])))

    def checked(self, change: Change) -> Edit:
        return replace(self, fallback=change.record.rest_length)  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class RemoveSpring(Edit):
    s: int
    name: ClassVar[str] = "remove_spring"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        s = spring(w.model, self.s)
        w.model = w.model.select_springs(np.arange(w.model.n_springs) != s)
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class Subdivide(Edit):
    """Spring ``s`` as ``n`` in series (:meth:`Model.subdivided`), the new particles placed
    evenly between its ends' current positions and moving with them."""

    s: int
    n: int
    mass: float
    points: np.ndarray | None = None
    speeds: np.ndarray | None = None
    name: ClassVar[str] = "subdivide_spring"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        s = spring(w.model, self.s)
        a, b = (int(e) for e in w.model.springs_ends[s])
        f = np.arange(1, self.n)[:, None] / self.n
        points = (
            (1 - f) * w.positions[a] + f * w.positions[b] if self.points is None else self.points
        )
        speeds = (
            (1 - f) * w.velocities[a] + f * w.velocities[b] if self.speeds is None else self.speeds
        )
        n = w.model.n_particles
        w.model = w.model.subdivided(s, self.n, mass=self.mass, points=points)
        w.positions = frozen(np.vstack([w.positions, points]))
        w.velocities = frozen(np.vstack([w.velocities, speeds]))
        mapping = np.concatenate([np.arange(n), np.full(self.n - 1, -1)])
        return Change(mapping, replace(self, points=np.array(points), speeds=np.array(speeds)))


# ------------------------------------------------------------------- whole
@dataclass(frozen=True, eq=False)
class Reset(Edit):
    initial: Model
    name: ClassVar[str] = "reset"
    kind: ClassVar[str] = "reset"
    whole: ClassVar[bool] = True

    def apply(self, w: World, t: float) -> Change:
        _at_rest(w, self.initial)
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class ReplaceModel(Edit):
    """The whole model replaced by ``model``, at rest in its positions (the time goes on).

    Edits sharing a ``token`` (the frames of one optimisation) supersede each other
    while they wait and are one undo step: undo brings the world before the first back.
    """

    model: Model
    token: Hashable | None = None
    name: ClassVar[str] = "replace_model"
    kind: ClassVar[str] = "topology"
    whole: ClassVar[bool] = True

    @property
    def key(self):
        return None if self.token is None else ("replace_model", self.token)

    def apply(self, w: World, t: float) -> Change:
        _at_rest(w, self.model)
        return Change(None, self)


def _at_rest(w: World, model: Model) -> None:
    """``w`` holds a copy of ``model``, at rest in its drawn positions."""
    fresh = model.copy()
    w.model = fresh
    w.positions = frozen(fresh.positions)
    w.velocities = frozen(np.zeros_like(fresh.positions))
    w.motions = {}


@dataclass(frozen=True, eq=False)
class SolveStatic(Edit):
    """Jump to the static equilibrium (``funicular.solve``) from the current positions.

    ``interrupt`` is polled while it solves: when it returns True the edit gives up
    (:class:`Interrupted`) and the world stays as it was. Once applied,
    ``result`` holds the :class:`~funicular.Equilibrium`.
    """

    options: dict
    interrupt: Callable[[], bool] | None = None
    result: Any = None
    name: ClassVar[str] = "solve_static"
    whole: ClassVar[bool] = True

    def apply(self, w: World, t: float) -> Change:
        result = self.result if self.result is not None else self._solve(w)
        if np.isfinite(result.positions).all():
            w.positions = frozen(result.positions)
            w.velocities = frozen(np.zeros_like(result.positions))
            w.motions = {}
        return Change(None, replace(self, interrupt=None, result=result))

    def check(self, w: World, t: float) -> Change:
        return Change(None, self)  # the solve runs once, when it applies

    def _solve(self, w: World) -> Any:
        """Solve in a helper thread, polling ``interrupt``: a stop never waits for the solve.

        Newton's iterations end at the next one; a step that cannot be cut short
        (the stability check's eigen-solve) is left to finish in its thread, unused.
        """
        from ..solvers.static import solve

        given = self.options.get("progress")
        outcome: dict[str, Any] = {}

        def progress(iteration: int, residual: float) -> None:
            if self._stopping():
                raise Interrupted(_INTERRUPTED)
            if given is not None:
                given(iteration, residual)

        def work() -> None:
            try:
                outcome["result"] = solve(
                    w.model,
                    positions=np.array(w.positions),
                    **{**self.options, "progress": progress},
                )
            except BaseException as exc:  # handed to the session's thread below
                outcome["error"] = exc

        worker = threading.Thread(target=work, name="funicular-solve", daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(0.05)
            if worker.is_alive() and self._stopping():
                raise Interrupted(_INTERRUPTED)
        if "error" in outcome:
            raise outcome["error"]
        return outcome["result"]

    def _stopping(self) -> bool:
        return self.interrupt is not None and bool(self.interrupt())


@dataclass(frozen=True, eq=False)
class Undo(Edit):
    name: ClassVar[str] = "undo"
    kind: ClassVar[str] = "undo"


@dataclass(frozen=True, eq=False)
class Redo(Edit):
    name: ClassVar[str] = "redo"
    kind: ClassVar[str] = "undo"
