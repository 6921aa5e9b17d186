"""Session edits: pure operations on a :class:`World` (a model and the state moving with it).

Each edit is a small frozen object holding its arguments; the model's
operations check them when the edit is first applied, to the queue's shadow
(:mod:`funicular.session.queue`), so a session's edit raises what the builder
raises. ``apply(world, t)`` changes a *copy* of the world by replacing the
arrays it changes, never writing into one, so the worlds an undo history keeps
share the unchanged arrays; edits of the supports, loads and topology go
through the model's own copying operations (``with_fixed``, ``with_load``,
``with_particle``, ``with_spring``, ``without_particle``, ``subdivided``,
``select_springs``).
``apply`` returns a :class:`Change`: which particle each new one was before
(for undo) and the edit *as applied*, with whatever it read from the moving
state written in, so that replaying the applied edits on the initial model
gives the same model without stepping.

Edits with a ``key`` set one value of one set of items (a support's position,
a load, a rest length): consecutive ones with the same key are one undo step
(a drag, a slider), and one still waiting is superseded by the next. The edits
of the whole world (reset, a new model, a jump to equilibrium) are in
:mod:`funicular.session.whole`.
"""

from __future__ import annotations

import copy
from collections.abc import Hashable
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .. import operations as _ops
from .._validate import index as _index
from .._validate import norms
from ..elements import springs_without
from ..errors import ModelError
from ..model import Model
from .items import frozen, particle, particles, replace_rows, selection, spring, support

ALL = "*"  # the target set of an edit on every item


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
        w.model = w.model._assigned(
            positions=replace_rows(w.model.positions, i, np.where(mask, p, w.model.positions[i]))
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
        w.model = w.model._assigned(
            positions=replace_rows(
                w.model.positions, i, np.where(mask, self.target, w.model.positions[i])
            )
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
        w.model = w.model._assigned(gravity=self.vector.copy())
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
        value = replace_rows(getattr(w.model, self.attribute), rows, self.value)
        w.model = w.model._assigned(**{self.attribute: value})
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class Load(Edit):
    """Set (or with ``add``, add to) the point load on ``particles`` (one index or several)."""

    particles: int | tuple[int, ...]
    force: Any
    add: bool = False

    @property
    def name(self) -> str:  # type: ignore[override]
        return "add_load" if self.add else "set_load"

    @property
    def key(self):
        if self.add:
            return None  # additions compound: none supersedes another
        return ("loads", frozenset(np.atleast_1d(self.particles).tolist()))

    def apply(self, w: World, t: float) -> Change:
        edit = w.model.with_added_load if self.add else w.model.with_load
        w.model = edit(self.particles, self.force)
        return Change(None, replace(self, force=_ops.load_vector(self.particles, self.force)))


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
            law = "stiffness" if self.attribute == "springs_stiffness" else "rest_length"
            fd = springs_without(model, law)[index]  # a kind without it: force q·l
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
            w.model = model._assigned(springs_stiffness=k, springs_EA=ea)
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
        values = {self.attribute: replace_rows(current, index, new)}
        if self.attribute == "springs_stiffness":
            values["springs_EA"] = replace_rows(model.springs_EA, index, np.nan)  # k replaces EA
        w.model = model._assigned(**values)
        return Change(None, self)


@dataclass(frozen=True, eq=False)
class SetBehavior(Edit):
    """Make the selected springs elastic, tension only (cables) or compression only.

    ``behavior`` is one behaviour (name or code) for all of them, or one per spring.
    """

    behavior: Any
    springs: int | tuple[int, ...] | None
    group: str | None
    name: ClassVar[str] = "set_behavior"

    @property
    def key(self):
        if self.group is not None:
            return None
        targets = ALL if self.springs is None else frozenset(np.atleast_1d(self.springs).tolist())
        return ("springs_behavior", targets)

    def apply(self, w: World, t: float) -> Change:
        from .._validate import behaviors

        model = w.model
        index = selection(model, self.springs, self.group, "behavior")
        current = model.springs_behavior
        count = len(current[index])
        given = self.behavior
        many = isinstance(given, (list, tuple))
        if many and len(given) != count:
            raise ModelError(f"behavior: {len(given)} values for {count} springs")
        new = behaviors(list(given) if many else [given] * count, count)
        w.model = model._assigned(springs_behavior=replace_rows(current, index, new))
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
        w.model = w.model._assigned(
            springs_groups=replace_rows(w.model.springs_groups, rows, self.group)
        )
        return Change(None, self)


# ---------------------------------------------------------------- topology
@dataclass(frozen=True, eq=False)
class Fix(Edit):
    """Restrain ``particles`` on ``axes`` where they are (``at``: their positions, once applied)."""

    particles: int | tuple[int, ...]
    axes: Any
    at: np.ndarray | None = None
    name: ClassVar[str] = "fix"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        w.model = model = w.model.with_fixed(self.particles, self.axes)
        rows = _ops.rows(model.n_particles, self.particles)
        mask = _ops.axes(self.particles, self.axes)
        at = w.positions[rows] if self.at is None else self.at
        w.model = model._assigned(
            positions=replace_rows(model.positions, rows, np.where(mask, at, model.positions[rows]))
        )
        w.velocities = frozen(
            replace_rows(w.velocities, rows, np.where(mask, 0.0, w.velocities[rows]))
        )
        return Change(None, replace(self, axes=mask, at=np.array(at)))


@dataclass(frozen=True, eq=False)
class Release(Edit):
    particles: int | tuple[int, ...]
    axes: Any
    name: ClassVar[str] = "release"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        w.model = w.model.with_released(self.particles, self.axes)
        rows = _ops.rows(w.model.n_particles, self.particles)
        mask = _ops.axes(self.particles, self.axes)
        for i in np.atleast_1d(rows).tolist():
            if i in w.motions and not w.model.fixed[i].any():
                w.motions.pop(i)
        return Change(None, replace(self, axes=mask))


@dataclass(frozen=True, eq=False)
class AddParticle(Edit):
    """A new particle at rest at ``position``; ``options``: ``add_particle``'s keywords."""

    position: Any
    options: dict
    name: ClassVar[str] = "add_particle"
    kind: ClassVar[str] = "topology"

    def apply(self, w: World, t: float) -> Change:
        n = w.model.n_particles
        w.model = w.model.with_particle(self.position, **self.options)
        p = w.model.positions[-1]
        w.positions = frozen(np.vstack([w.positions, p[None]]))
        w.velocities = frozen(np.vstack([w.velocities, np.zeros((1, 3))]))
        model = w.model
        options = {"mass": float(model.masses[-1]), "fixed": model.fixed[-1].tolist()}
        options["load"] = model.loads[-1].tolist()
        return Change(
            np.append(np.arange(n), -1), replace(self, position=p.tolist(), options=options)
        )

    def checked(self, change: Change) -> Edit:
        return change.record  # the values as checked: the caller's lists may change later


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
        by_distance = rest is None and self.options.get("force_density") is None
        if by_distance:  # the distance in the moving state, not in the drawing
            try:
                a, b = _index(self.i, "spring end"), _index(self.j, "spring end")
            except ModelError:
                a = b = -1  # with_spring names the bad end
            n = w.model.n_particles
            if 0 <= a < n and 0 <= b < n:
                rest = float(norms((w.positions[b] - w.positions[a])[None])[0])
                if rest == 0:  # the ends met since the edit was checked, or coincide
                    rest = self.fallback
        w.model = w.model.with_spring(self.i, self.j, rest_length=rest, **self.options)
        applied = float(w.model.springs_rest_lengths[-1]) if by_distance else self.rest_length
        return Change(None, replace(self, rest_length=applied))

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


@dataclass(frozen=True, eq=False)
class Undo(Edit):
    name: ClassVar[str] = "undo"
    kind: ClassVar[str] = "undo"


@dataclass(frozen=True, eq=False)
class Redo(Edit):
    name: ClassVar[str] = "redo"
    kind: ClassVar[str] = "undo"
