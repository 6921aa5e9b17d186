"""A live session: advance a model in time and edit it while it moves.

A :class:`Session` owns a model, its :class:`~funicular.solvers.dynamics.Integrator`
(structure, factoriser) and the newest :class:`~funicular.state.State`. It
advances by :meth:`Session.step`, :meth:`Session.run` or a background thread
(:meth:`Session.start` / :meth:`Session.pause` / :meth:`Session.resume` /
:meth:`Session.stop`).

Edits come from any thread. Each edit method validates at once, in the
caller's thread, against the model as it will be once every edit queued
before it has applied (so indices returned by :meth:`Session.add_particle`
can be used straight away); a bad edit raises
:class:`~funicular.errors.ModelError` and changes nothing. Valid edits join
one bounded queue (:mod:`funicular.session.queue`: a drag's moves replace
each other while they wait) and apply between steps, in order, a bounded
batch at a time, keeping the positions and velocities of every particle that
stays. When nothing is stepping, edits apply at the next step or at
:meth:`Session.flush`.

Edits that change topology or supports (add / remove particles and springs,
subdivide, fix / release) rebuild the structure; value edits (loads, masses,
gravity, rest lengths, stiffness, damping, support positions) keep it.
Every applied edit increments ``model_version``. The edit methods are those
of ``session.edits`` (an :class:`~funicular.session.editing.Editor`); the edits
themselves are pure operations on a model and its state
(:mod:`funicular.session.edits`); the queue, the batches of edits and the steps
are the session's :class:`~funicular.session.loop.Loop`; undo and redo are in
:mod:`funicular.session.history`.

Supports move with the velocity the state gives their restrained axes
(zero for still supports, the drag speed during :meth:`drag_support`).
:meth:`undo` restores the model before the last edit; particles that
stay keep their current motion, removed ones come back where they were,
supports go back to where they were (after :meth:`reset` and
:meth:`solve_static` the whole state before them comes back); :meth:`redo`
takes an undone edit again. Time is never rewound except by :meth:`reset`.
Consecutive edits of the same value of the same items (the moves of one
drag, a load or a rest length set again and again) are one undo step.

Examples
--------
>>> from funicular.examples import chain
>>> s = Session(chain(6), drag=2.0)
>>> s.set_rest_lengths(scale=1.1)
>>> s.step(3).time == s.time
True
>>> s.model_version, round(float(s.model.springs_rest_lengths[0]), 3)
(1, 1.32)
"""

from __future__ import annotations

import contextlib
import functools
import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import FunicularError, ModelError
from ..model import Model
from ..options import DEFAULT, DynamicsOptions, options_from
from ..solvers.dynamics import Simulation, StopRules
from ..state import State
from . import edits as E
from .editing import EDITS, Editor
from .frames import Frame, Moment, Subscription, frame_of
from .history import replay
from .loop import Loop

__all__ = ["Session", "Frame", "Subscription"]


class _Read:
    """A read-only attribute of a session that reads ``path`` of its loop."""

    def __init__(self, path: str, doc: str) -> None:
        self.get = operator.attrgetter(path)
        self.__doc__ = doc

    def __get__(self, session: Any, owner: type | None = None) -> Any:
        return self if session is None else self.get(session._loop)


class Session:
    """Advance a model in time while edits arrive from any thread.

    Parameters
    ----------
    model : Model
        Copied; the session never changes the caller's model.
    integrator, dt, drag, kinetic_damping, backend, blas_threads, factor_threads
        The settings of :class:`~funicular.options.DynamicsOptions` (where each default
        is defined): the integrator, the time step (s), the viscous drag on every
        particle, velocity resets at peaks of kinetic energy, the sparse back end of
        ``implicit`` and its threads. Give them as keywords or as ``options``.
    options : DynamicsOptions, optional
        All those settings at once (its ``max_substeps`` is the explicit integrators').
    settle_tolerance : float
        Threshold of ``Frame.settled`` (default 1e-6).
    undo_depth : int
        Edits kept for :meth:`undo` (default 100).
    max_pending : int
        Most edits waiting to apply (default 1000); beyond it an edit waits for room.
    edit_timeout : float
        Seconds an edit waits for room before it is refused (default 10).
    batch : int
        Most edits applied between two steps (default 32), so steps go on while
        edits keep coming.
    journal : bool
        Keep every applied edit in ``journal`` (for :meth:`replay`; default False).
    """

    def __init__(
        self,
        model: Model,
        *,
        integrator: str = DEFAULT,
        dt: float = DEFAULT,
        drag: float = DEFAULT,
        kinetic_damping: bool = DEFAULT,
        backend: str | None = DEFAULT,
        blas_threads: int | None = DEFAULT,
        factor_threads: int | None = DEFAULT,
        options: DynamicsOptions | None = None,
        settle_tolerance: float = 1e-6,
        undo_depth: int = 100,
        max_pending: int = 1000,
        edit_timeout: float = 10.0,
        batch: int = 32,
        journal: bool = False,
    ) -> None:
        if not isinstance(model, Model):
            raise ModelError(f"a session needs a Model, got {type(model).__name__}")
        model.validate()
        settings = options_from(DynamicsOptions, options, locals())
        #: The dynamics settings the session was made with (edits may change dt and drag).
        self.options = settings
        self._initial = model.copy()
        world = E.World.at_rest(model.copy(), settings.integrator, settings.dt, settings.drag)
        stepper = {
            "backend": settings.backend,
            "blas_threads": settings.blas_threads,
            "factor_threads": settings.factor_threads,
            "max_substeps": settings.max_substeps,
        }
        self._loop = Loop(
            world,
            dict(backend=backend, blas_threads=blas_threads, factor_threads=factor_threads),
            undo_depth=undo_depth,
            max_pending=max_pending,
            edit_timeout=edit_timeout,
            batch=batch,
            journal=bool(journal),
            kinetic_damping=settings.kinetic_damping,
            frame=lambda: self.last_frame,
        )
        self.settle_tolerance = float(settle_tolerance)
        self.undo_depth = self._loop.history.depth
        self._frame: tuple[Moment, Frame] | None = None
        #: The edits (an :class:`~funicular.session.editing.Editor`); the session's edit
        #: methods (``add_spring``, ``fix``, ``undo`` ...) are these.
        self.edits = Editor(self._loop.submit, lambda: self._initial, self._loop.stopping)

    # ------------------------------------------------------------------ read
    model = _Read("world.model", "The current model (frozen: edit through the session).")
    state = _Read("state", "The newest state.")
    time = _Read("state.time", "Simulated time of the newest state (s).")
    integrator = _Read("world.integrator", "Name of the integrator in use.")
    dt = _Read("world.dt", "Time step in use (s).")
    drag = _Read("world.drag", "Particle drag coefficient in use.")

    @property
    def moving_supports(self) -> tuple[int, ...]:
        """Supports being dragged now (:meth:`drag_support`): they sit on their way to the
        target, not where the model puts them, until their drag ends."""
        return tuple(sorted(self._loop.world.motions))

    @property
    def running(self) -> bool:
        """True while the background thread steps (not paused)."""
        return self._loop.runner.alive and not self._loop.runner.paused

    @property
    def paused(self) -> bool:
        """True while the background thread is paused."""
        return self._loop.runner.alive and self._loop.runner.paused

    @property
    def resting(self) -> bool:
        """True while a background thread started with ``rest`` waits, settled, for an edit."""
        runner = self._loop.runner
        return runner.alive and not runner.paused and runner.resting

    @property
    def pending(self) -> int:
        """Edits queued but not applied yet."""
        return len(self._loop.queue)

    undo_steps = _Read(
        "queue.undo_steps", "How many times :meth:`undo` can be called now (queued edits counted)."
    )
    redo_steps = _Read(
        "queue.redo_steps", "How many times :meth:`redo` can be called now (queued edits counted)."
    )
    structure = _Read("stepper.structure", "The :class:`~funicular.structure.Structure` in use.")
    structure_builds = _Read(
        "stepper.structure_builds",
        "How many times the structure was built (topology / support edits rebuild it).",
    )
    model_version = _Read("model_version", "Edits applied so far.")
    steps = _Read("steps", "Steps taken so far (sub-steps not counted).")
    errors = _Read("errors", "What went wrong without raising (see the class).")
    log = _Read(
        "log", "The last 1000 applied edits as (step, time, edit name), in the order they applied."
    )
    journal = _Read("journal", "With ``journal=True``: every applied edit as applied, in order.")
    last_report = _Read(
        "last_report", "The report of the last :meth:`run`, :meth:`step` or background run."
    )
    last_equilibrium = _Read(
        "last_equilibrium",
        "The :class:`~funicular.Equilibrium` of the last :meth:`solve_static`, or None.",
    )

    @property
    def last_frame(self) -> Frame:
        """A :class:`Frame` of the newest published state: consistent, safe from any thread."""
        moment, cached = self._loop.moment, self._frame
        if cached is not None and cached[0] is moment:
            return cached[1]
        frame = frame_of(moment, self.settle_tolerance)
        self._frame = (moment, frame)
        return frame

    def replay(self) -> Model:
        """The initial model with the journal's edits applied in order (needs ``journal=True``)."""
        if self._loop.journal is None:
            raise FunicularError("replay needs a session made with journal=True")
        return replay(self._initial, list(self._loop.journal), undo_depth=self.undo_depth)

    # --------------------------------------------------------------- advance
    def step(self, n: int = 1) -> State:
        """Apply pending edits and take ``n`` steps (edits queued meanwhile apply between them)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ModelError(f"step count must be an integer >= 0, got {n!r}")
        self._loop.runner.refuse("step")
        with self._loop.lock:
            if n == 0:
                self._loop.apply_all()
                return self._loop.state
            self._loop.run(StopRules(max_steps=int(n)))
        return self._loop.state

    def run(self, stop: StopRules | None = None) -> Simulation:
        """Step until ``stop`` holds (default :class:`StopRules` bounds); return the report."""
        stop = StopRules() if stop is None else stop
        if not isinstance(stop, StopRules):
            raise ModelError(f"stop must be a StopRules, got {type(stop).__name__}")
        self._loop.runner.refuse("run")
        with self._loop.lock:
            return self._loop.run(stop)

    def start(
        self, stop: StopRules | None = None, *, realtime: bool = True, rest: bool = False
    ) -> None:
        """Step in a background thread until :meth:`stop` (or ``stop`` rules hold).

        With ``realtime`` the thread waits so that simulated time keeps pace
        with the clock (one ``dt`` per ``dt`` seconds) when it can. With ``rest``
        it stops stepping while the newest frame is settled (:attr:`resting`;
        time and the step count stand still) and steps again once an edit
        arrives; it is still running (:meth:`pause` pauses it).
        """
        if stop is not None and not isinstance(stop, StopRules):
            raise ModelError(f"stop must be a StopRules, got {type(stop).__name__}")
        rules = stop if stop is not None else StopRules(max_steps=2**62)
        self._loop.start(rules, realtime, bool(rest))

    def pause(self, timeout: float = 5.0) -> None:
        """Pause the background thread after its current step (edits still apply as they come).

        Waits up to ``timeout`` seconds for the step in progress to end.
        """
        self._loop.runner.paused = True
        self._loop.runner.notify()
        self._loop.runner.wait_idle(timeout)

    def resume(self) -> None:
        """Resume a paused background thread."""
        self._loop.runner.paused = False
        self._loop.runner.notify()

    def stop(self, timeout: float = 10.0) -> Simulation | None:
        """Stop the background thread, wait up to ``timeout`` s for it, return its report.

        The thread stops after its current step or edit (a :meth:`solve_static`
        in progress gives up); edits still waiting stay queued for the next
        step or :meth:`flush`. Raises :class:`~funicular.errors.FunicularError`
        if the thread is still running after ``timeout``.
        """
        return self._loop.stop(timeout)

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the background thread to end by itself; True when it has."""
        return self._loop.runner.join(timeout) or self._loop.runner.thread is None

    def flush(self, timeout: float | None = 10.0) -> None:
        """Apply pending edits now (or wait, up to ``timeout``, for the running thread to)."""
        self._loop.flush(timeout)

    def subscribe(self, callback: Callable[[Frame], Any], rate: float = 30.0) -> Subscription:
        """Call ``callback(frame)`` after steps and edits, at most ``rate`` times a second."""
        if not callable(callback):
            raise ModelError(f"callback must be callable, got {callback!r}")
        if isinstance(rate, bool) or not (isinstance(rate, (int, float)) and rate > 0):
            raise ModelError(f"rate must be a number of frames per second > 0, got {rate!r}")
        return self._loop.subscribers.add(callback, float(rate))

    def undo_step(self) -> contextlib.AbstractContextManager[None]:
        """Edits submitted inside the block (from this thread) are one undo step.

        For an action made of several edits, such as drawing a chain (a spring, then
        subdivided): one :meth:`undo` takes all of them back. Nested blocks belong to
        the outermost one.

        >>> from funicular.examples import chain
        >>> s = Session(chain(4))
        >>> before = s.model.n_particles
        >>> with s.undo_step():
        ...     spring = s.add_spring(0, 2, stiffness=10.0)
        ...     first = s.subdivide_spring(spring, 1.0, n=3)
        >>> s.flush()
        >>> s.model.n_particles - before, s.undo_steps
        (2, 1)
        >>> s.undo(); s.flush()
        >>> s.model.n_particles - before, s.model.n_springs
        (0, 4)
        """
        return self._loop.undo_step()


def _forward(name: str) -> Callable[..., Any]:
    """``Session.<name>``: the edit ``name`` of the session's :class:`Editor`."""
    method = getattr(Editor, name)

    @functools.wraps(method)
    def forward(self: Session, *args: Any, **kwargs: Any) -> Any:
        return getattr(self.edits, name)(*args, **kwargs)

    return forward


for _name in EDITS:
    setattr(Session, _name, _forward(_name))
