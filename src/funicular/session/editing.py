"""The edits a session offers: each checks its arguments in the caller's thread and submits
one pure edit (:mod:`funicular.session.edits`) to the session's queue.

An :class:`Editor` is what :attr:`Session.edits <funicular.session.Session.edits>`
holds (the session forwards its edit methods to it, and adds the queue, the
stepping and the thread); it is kept apart so that what a user can change reads
in one place. The model's operations check the arguments of each edit
(:mod:`funicular.operations`: the same words as the builder's), against the model
as it will be once the edits queued before it have applied.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .._validate import index as _index
from .._validate import number as _number
from .._validate import vec3 as _vec3
from ..errors import ModelError
from ..model import Model
from ..operations import Axes, Behavior, label
from ..solvers.dynamics import check_drag, check_dt, check_integrator
from . import edits as E
from . import whole as W

__all__ = ["EDITS", "Editor"]

Particles = int | Sequence[int]

#: The edit methods a :class:`~funicular.session.Session` forwards to its editor.
EDITS = (
    "move_support",
    "drag_support",
    "fix",
    "release",
    "set_gravity",
    "set_load",
    "add_load",
    "set_mass",
    "set_rest_lengths",
    "set_stiffness",
    "set_damping",
    "set_behavior",
    "set_group",
    "set_drag",
    "set_integrator",
    "add_particle",
    "remove_particle",
    "add_spring",
    "remove_spring",
    "subdivide_spring",
    "replace_model",
    "reset",
    "undo",
    "redo",
    "solve_static",
)


class Editor:
    """The edit methods of a session.

    Every method raises :class:`~funicular.errors.ModelError` at once for a bad
    argument or an item that will not exist when the edit applies, and changes
    nothing then; otherwise the edit is queued and applies between steps.

    Parameters
    ----------
    submit : callable
        Queues an edit; returns the world as it will be once it has applied.
    initial : callable
        The model the session started from (what :meth:`reset` goes back to).
    stopping : callable
        True while the session is being stopped (a long edit then gives up).
    """

    def __init__(
        self,
        submit: Callable[[E.Edit], E.World],
        initial: Callable[[], Model],
        stopping: Callable[[], bool],
    ) -> None:
        self._submit = submit
        self._initial_model = initial
        self._stopping = stopping

    def move_support(self, i: int, position: Sequence[float]) -> None:
        """Set the restrained coordinates of support ``i`` to ``position`` (free ones move on)."""
        self._submit(E.MoveSupport(i, _vec3(position, f"support {i}: position")))

    def drag_support(self, i: int, target: Sequence[float], duration: float) -> None:
        """Move support ``i`` to ``target`` at constant speed over ``duration`` seconds."""
        p = _vec3(target, f"support {i}: target")
        d = _number(duration, f"support {i}: duration")
        if d <= 0:
            raise ModelError(f"support {i}: duration must be > 0 s, got {duration!r}")
        self._submit(E.DragSupport(i, p, d))

    def fix(self, i: Particles, axes: Axes = True) -> None:
        """Restrain particle ``i`` (or each of several) where it is now, on ``axes``.

        ``axes``: True (all), a string such as "xz", or 3 booleans.
        """
        self._submit(E.Fix(_which(i), _copied(axes)))

    def release(self, i: Particles, axes: Axes = True) -> None:
        """Free particle ``i`` (or each of several) on ``axes``; it keeps its current velocity."""
        self._submit(E.Release(_which(i), _copied(axes)))

    def set_gravity(self, vector: Sequence[float]) -> None:
        """Set the gravitational acceleration (3 numbers)."""
        self._submit(E.SetGravity(_vec3(vector, "gravity")))

    def set_load(self, i: Particles, force: Sequence[float]) -> None:
        """Set (replace) the point load on particle ``i`` (or on each of several)."""
        self._submit(E.Load(_which(i), _copied(force)))

    def add_load(self, i: Particles, force: Sequence[float]) -> None:
        """Add ``force`` to the point load on particle ``i`` (or on each of several)."""
        self._submit(E.Load(_which(i), _copied(force), add=True))

    def set_mass(self, i: Particles, mass: float) -> None:
        """Set the mass of particle ``i`` (or of each of several) (>= 0)."""
        m = _number(mass, f"{label(i)}: mass")
        if m < 0:
            raise ModelError(f"{label(i)}: mass must be a finite number >= 0, got {mass!r}")
        self._submit(E.SetParticles("masses", _which(i), m, "set_mass"))

    def set_rest_lengths(
        self,
        value: float | Sequence[float] | None = None,
        *,
        scale: float | None = None,
        springs: int | Sequence[int] | None = None,
        group: str | None = None,
    ) -> None:
        """Set rest lengths to ``value`` or multiply them by ``scale``.

        Of all springs, of the indices ``springs``, or of the named ``group``.
        """
        self._spring_values("rest length", "springs_rest_lengths", value, scale, springs, group)

    def set_stiffness(
        self,
        value: float | Sequence[float] | None = None,
        *,
        scale: float | None = None,
        springs: int | Sequence[int] | None = None,
        group: str | None = None,
    ) -> None:
        """Set stiffness k to ``value`` (replacing EA there) or scale k or EA by ``scale``."""
        self._spring_values("stiffness", "springs_stiffness", value, scale, springs, group)

    def set_damping(
        self,
        c: float | Sequence[float],
        *,
        springs: int | Sequence[int] | None = None,
        group: str | None = None,
    ) -> None:
        """Set the damping coefficient along springs (all, ``springs`` or ``group``)."""
        self._spring_values("damping", "springs_damping", c, None, springs, group)

    def set_behavior(
        self,
        behavior: Behavior | str | int | Sequence[Behavior | str | int],
        *,
        springs: int | Sequence[int] | None = None,
        group: str | None = None,
    ) -> None:
        """Make springs (all, ``springs`` or ``group``) ``"elastic"``, ``"tension_only"``
        (cables: slack when shorter than their rest length) or ``"compression_only"``.

        ``behavior`` is one behaviour for all of them, or one per spring.
        """
        if springs is not None and group is not None:
            raise ModelError("behavior: give springs or group, not both")
        chosen = None if springs is None else _which(springs, "spring")
        many = isinstance(behavior, (list, tuple, np.ndarray))
        self._submit(E.SetBehavior(_copied(behavior) if many else behavior, chosen, group))

    def set_group(self, springs: int | Sequence[int], group: str) -> None:
        """Put ``springs`` in the named ``group`` ("" takes them out of any)."""
        if not isinstance(group, str):
            raise ModelError(f"group must be a string, got {group!r}")
        chosen = _which(springs, "spring")
        self._submit(E.SetGroup(chosen if isinstance(chosen, tuple) else (chosen,), group))

    def set_drag(self, c: float) -> None:
        """Set the viscous drag on every particle."""
        self._submit(E.SetDrag(check_drag(c)))

    def set_integrator(self, name: str, dt: float | None = None) -> None:
        """Switch integrator (and optionally the time step); the structure is kept."""
        name = check_integrator(name)
        self._submit(E.SetIntegrator(name, None if dt is None else check_dt(dt)))

    def add_particle(
        self,
        position: Sequence[float],
        *,
        mass: float = 1.0,
        fixed: Axes = False,
        load: Sequence[float] | None = None,
    ) -> int:
        """Add a particle at rest at ``position``; return its index.

        Arguments as :meth:`ModelBuilder.add_particle
        <funicular.builder.ModelBuilder.add_particle>`.
        """
        options = {"mass": mass, "fixed": _copied(fixed), "load": _copied(load)}
        edit = E.AddParticle(_copied(position), options)
        return self._submit(edit).model.n_particles - 1

    def remove_particle(self, i: int) -> None:
        """Remove particle ``i`` and its springs; higher indices shift down by one."""
        self._submit(E.RemoveParticle(i))

    def add_spring(
        self,
        i: int,
        j: int,
        *,
        stiffness: float | None = None,
        EA: float | None = None,
        rest_length: float | None = None,
        force_density: float | None = None,
        damping: float = 0.0,
        behavior: Behavior | str | int = "elastic",
        group: str = "",
    ) -> int:
        """Add a spring from ``i`` to ``j``; return its index.

        Arguments as :meth:`ModelBuilder.add_spring
        <funicular.builder.ModelBuilder.add_spring>`; ``rest_length`` defaults to
        the particles' distance when the edit applies.
        """
        options = {"stiffness": stiffness, "EA": EA, "force_density": force_density}
        options.update(damping=damping, behavior=behavior, group=group)
        edit = E.AddSpring(i, j, options, rest_length)
        return self._submit(edit).model.n_springs - 1

    def remove_spring(self, s: int) -> None:
        """Remove spring ``s``; higher indices shift down by one."""
        self._submit(E.RemoveSpring(s))

    def subdivide_spring(self, s: int, mass: float = 0.0, *, n: int = 2) -> int:
        """Split spring ``s`` into ``n`` in series (:meth:`Model.subdivided`); return the first
        new particle's index.

        The new particles (of ``mass`` each) start evenly between the ends' current
        positions, moving with them. The pieces keep the behaviour, group and EA,
        with 1/n of the rest length and n times the stiffness and damping, so they
        pull and damp as the spring did. Spring ``s`` becomes the first piece.
        """
        m = _number(mass, f"spring {s}: mass of the new particle")
        if m < 0:
            raise ModelError(f"spring {s}: the new particle's mass must be >= 0, got {mass!r}")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise ModelError(f"spring {s}: subdivide into an integer n >= 2 pieces, got {n!r}")
        return self._submit(E.Subdivide(s, int(n), m)).model.n_particles - (int(n) - 1)

    def replace_model(self, model: Model, *, token: Any = None, restart: bool = False) -> None:
        """Replace the whole model by ``model`` (copied), at rest in its positions.

        With ``restart`` the clock starts again from 0 (a new model), as after
        :meth:`reset`; without, the time goes on.

        One undo step brings the model and motion before it back. Consecutive
        replacements with the same hashable ``token`` (the frames of one
        optimisation) are one undo step, and one still waiting is superseded by the
        next, so a stream of forms never floods the queue or the history.
        """
        if not isinstance(model, Model):
            raise ModelError(f"replace_model: a Model is needed, got {type(model).__name__}")
        model.validate()
        try:
            hash(token)
        except TypeError:
            raise ModelError(f"replace_model: token must be hashable, got {token!r}") from None
        self._submit(W.ReplaceModel(model.copy(), token, bool(restart)))

    def reset(self) -> None:
        """Back to the initial model, at rest in its drawn positions, at t = 0."""
        self._submit(W.Reset(self._initial_model()))

    def undo(self) -> None:
        """Undo the last applied (or queued) edit; particles that stay keep their motion."""
        self._submit(E.Undo())

    def redo(self) -> None:
        """Take the last undone edit again (any other edit since forgets what was undone)."""
        self._submit(E.Redo())

    def solve_static(self, **options: Any) -> None:
        """Jump to the static equilibrium from the current state (``funicular.solve``).

        The result (an :class:`~funicular.Equilibrium`) is kept in
        ``last_equilibrium``; the velocities become zero. Options go to
        :func:`funicular.solve` (its ``max_iterations`` bounds the work; :meth:`stop`
        interrupts it).
        """
        from ..solvers.static import solve

        # it starts from the current state: positions, and so no choice of start
        names = set(inspect.signature(solve).parameters) - {
            "model",
            "positions",
            "structure",
            "start",
            "options",
            "warm_start",
        }
        for name in options:
            if name not in names:
                raise ModelError(
                    f"solve_static: unknown option {name!r}; use "
                    + ", ".join(repr(n) for n in sorted(names))
                )
        self._submit(W.SolveStatic(dict(options), self._stopping))

    def _spring_values(self, what, attribute, value, scale, springs, group) -> None:
        if (value is None) == (scale is None):
            raise ModelError(f"{what}: give exactly one of a value and scale")
        factor = None if scale is None else _number(scale, f"{what}: scale")
        if factor is not None and factor <= 0:
            raise ModelError(f"{what}: scale must be > 0, got {scale!r}")
        if springs is not None and group is not None:
            raise ModelError(f"{what}: give springs or group, not both")
        chosen = None if springs is None else _which(springs, "spring")
        self._submit(E.SpringValues(what, attribute, value, factor, chosen, group))


def _which(i: Any, what: str = "particle") -> int | tuple[int, ...]:
    """One index, or several (a tuple) when ``i`` is a sequence; not yet range-checked."""
    if isinstance(i, (list, tuple, np.ndarray)):
        chosen = tuple(_index(v, what) for v in np.asarray(i).ravel().tolist())
        if not chosen:
            raise ModelError(f"no {what} given")
        return chosen
    return _index(i, what)


def _copied(value: Any) -> Any:
    """``value`` as the edit keeps it: a list or array given is copied (the caller may reuse it)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, list):
        return list(value)
    return value
