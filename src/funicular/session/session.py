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
Every applied edit increments ``model_version``. The edits themselves are
pure operations on a model and its state (:mod:`funicular.session.edits`);
undo and redo are in :mod:`funicular.session.history`.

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
import dataclasses
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from .._validate import index as _index
from .._validate import number as _number
from ..errors import FunicularError, ModelError
from ..linalg import check_backend
from ..linalg.threads import look_at_pools
from ..model import Model
from ..solvers.dynamics import (
    Integrator,
    Simulation,
    StepInfo,
    StopRules,
    check_drag,
    check_dt,
    check_integrator,
    run_steps,
)
from ..state import State
from . import edits as E
from .editing import Editing
from .frames import Frame, Moment, Subscribers, Subscription, frame_of
from .history import History, apply_edit, replay
from .queue import EditQueue
from .runner import Runner

__all__ = ["Session", "Frame", "Subscription"]

Axes = bool | str | Sequence[bool]
Particles = int | Sequence[int]


class Session(Editing):
    """Advance a model in time while edits arrive from any thread.

    Parameters
    ----------
    model : Model
        Copied; the session never changes the caller's model.
    integrator : {"implicit", "rk4", "semi-implicit"}
    dt : float
        Time step (s).
    drag : float
        Viscous drag on every particle (force per unit speed).
    kinetic_damping : bool
        Reset velocities at peaks of kinetic energy.
    backend : str, optional
        Sparse back end for ``implicit``.
    blas_threads, factor_threads : int or None
        Threads of NumPy's BLAS during implicit steps (default 1) and of the sparse
        factorisation (default: one thread for a small net, every core for a large one); see
        :class:`~funicular.solvers.dynamics.Integrator`.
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

    Attributes
    ----------
    model_version : int
        Edits applied so far.
    steps : int
        Steps taken so far (sub-steps not counted).
    log : deque of (step, time, edit name)
        The last 1000 applied edits, in the order they applied.
    journal : list of Edit or None
        With ``journal=True``: every applied edit as applied, in order.
    errors : list of str
        What went wrong without raising: a frame callback that failed, a run
        stopped by a non-finite value, a background run that raised, an edit
        interrupted by :meth:`stop`.
    last_report : Simulation or None
        The report of the last :meth:`run`, :meth:`step` or background run.
    last_equilibrium : Equilibrium or None
        The result of the last :meth:`solve_static`.

    Notes
    -----
    Supports move with the velocity the state gives their restrained axes
    (zero for still supports, the drag speed during :meth:`drag_support`).
    :meth:`undo` restores the model before the last edit; particles that
    stay keep their current motion, removed ones come back where they were,
    supports go back to where they were (after :meth:`reset` and
    :meth:`solve_static` the whole state before them comes back); :meth:`redo`
    takes an undone edit again. Time is never rewound except by :meth:`reset`.
    Consecutive edits of the same value of the same items (the moves of one
    drag, a load or a rest length set again and again) are one undo step.
    """

    def __init__(
        self,
        model: Model,
        *,
        integrator: str = "implicit",
        dt: float = 1 / 30,
        drag: float = 0.0,
        kinetic_damping: bool = False,
        backend: str | None = None,
        blas_threads: int | None = 1,
        factor_threads: int | None = None,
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
        for value, what in ((undo_depth, "undo_depth"), (max_pending, "max_pending")):
            if _index(value, what) < 1:
                raise ModelError(f"{what} must be an integer >= 1, got {value!r}")
        if _index(batch, "batch") < 1:
            raise ModelError(f"batch must be an integer >= 1, got {batch!r}")
        if _number(edit_timeout, "edit_timeout") < 0:
            raise ModelError(f"edit_timeout must be a number >= 0, got {edit_timeout!r}")
        self._initial = model.copy()
        self._world = E.World.at_rest(
            model.copy(), check_integrator(integrator), check_dt(dt), check_drag(drag)
        )
        self._stepper = Integrator(
            self._world.model,
            self._world.integrator,
            drag=self._world.drag,
            backend=backend,
            blas_threads=blas_threads,
            factor_threads=factor_threads,
        )
        self._state = State(self._world.positions, self._world.velocities, 0.0)
        self._history = History(undo_depth)
        self._lock = threading.RLock()  # the right to step or apply edits
        self._steps = threading.local()  # the undo step a thread's edits belong to
        self._queue = EditQueue(lambda: (self._world, self._history), max_pending, edit_timeout)
        self._runner = Runner()
        self._topology: bool | None = False  # structure update owed by the edits of a batch
        self.kinetic_damping = bool(kinetic_damping)
        self.settle_tolerance = float(settle_tolerance)
        self.undo_depth = int(undo_depth)
        self.batch = int(batch)
        self.model_version = 0
        self.steps = 0
        self.errors: list[str] = []
        self.log: deque[tuple[int, float, str]] = deque(maxlen=1000)  # (step, time, edit) applied
        self.journal: list[E.Edit] | None = [] if journal else None
        self.last_equilibrium = None
        self.last_report: Simulation | None = None
        self._subscribers = Subscribers(self.errors)
        self._info: StepInfo = self._stepper.measure(self._world.positions, self._world.velocities)
        self._moment = Moment(self._state, self._info, self._world.model, 0, 0)
        self._frame: tuple[Moment, Frame] | None = None

    # ------------------------------------------------------------------ read
    @property
    def model(self) -> Model:
        """The current model (treat as read-only: edit through the session)."""
        return self._world.model

    @property
    def state(self) -> State:
        """The newest state."""
        return self._state

    @property
    def time(self) -> float:
        """Simulated time of the newest state (s)."""
        return self._state.time

    @property
    def integrator(self) -> str:
        """Name of the integrator in use."""
        return self._world.integrator

    @property
    def dt(self) -> float:
        """Time step in use (s)."""
        return self._world.dt

    @property
    def drag(self) -> float:
        """Particle drag coefficient in use."""
        return self._world.drag

    @property
    def moving_supports(self) -> tuple[int, ...]:
        """Supports being dragged now (:meth:`drag_support`): they sit on their way to the
        target, not where the model puts them, until their drag ends."""
        return tuple(sorted(self._world.motions))

    @property
    def running(self) -> bool:
        """True while the background thread steps (not paused)."""
        return self._runner.alive and not self._runner.paused

    @property
    def paused(self) -> bool:
        """True while the background thread is paused."""
        return self._runner.alive and self._runner.paused

    @property
    def pending(self) -> int:
        """Edits queued but not applied yet."""
        return len(self._queue)

    @property
    def undo_steps(self) -> int:
        """How many times :meth:`undo` can be called now (queued edits counted)."""
        return self._queue.undo_steps

    @property
    def structure(self):
        """The :class:`~funicular.structure.Structure` in use."""
        return self._stepper.structure

    @property
    def structure_builds(self) -> int:
        """How many times the structure was built (topology / support edits rebuild it)."""
        return self._stepper.structure_builds

    @property
    def last_frame(self) -> Frame:
        """A :class:`Frame` of the newest published state: consistent, safe from any thread."""
        moment, cached = self._moment, self._frame
        if cached is not None and cached[0] is moment:
            return cached[1]
        frame = frame_of(moment, self.settle_tolerance)
        self._frame = (moment, frame)
        return frame

    def replay(self) -> Model:
        """The initial model with the journal's edits applied in order (needs ``journal=True``)."""
        if self.journal is None:
            raise FunicularError("replay needs a session made with journal=True")
        return replay(self._initial, list(self.journal), undo_depth=self.undo_depth)

    # --------------------------------------------------------------- advance
    def step(self, n: int = 1) -> State:
        """Apply pending edits and take ``n`` steps (edits queued meanwhile apply between them)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ModelError(f"step count must be an integer >= 0, got {n!r}")
        self._runner.refuse("step")
        with self._lock:
            if n == 0:
                self._apply_all()
                return self._state
            self._run(StopRules(max_steps=int(n)))
        return self._state

    def run(self, stop: StopRules | None = None) -> Simulation:
        """Step until ``stop`` holds (default :class:`StopRules` bounds); return the report."""
        stop = StopRules() if stop is None else stop
        if not isinstance(stop, StopRules):
            raise ModelError(f"stop must be a StopRules, got {type(stop).__name__}")
        self._runner.refuse("run")
        with self._lock:
            return self._run(stop)

    def start(self, stop: StopRules | None = None, *, realtime: bool = True) -> None:
        """Step in a background thread until :meth:`stop` (or ``stop`` rules hold).

        With ``realtime`` the thread waits so that simulated time keeps pace
        with the clock (one ``dt`` per ``dt`` seconds) when it can.
        """
        if stop is not None and not isinstance(stop, StopRules):
            raise ModelError(f"stop must be a StopRules, got {type(stop).__name__}")
        if self._runner.alive:
            raise FunicularError("the session is already running; stop() it first")
        rules = stop if stop is not None else StopRules(max_steps=2**62)
        # the back end's library and the thread pools, found here: the background thread
        # would otherwise search for them while editing threads crowd it out
        check_backend(self._stepper.backend)
        look_at_pools()
        self._runner.start(lambda: self._background(rules), realtime)

    def pause(self, timeout: float = 5.0) -> None:
        """Pause the background thread after its current step (edits still apply as they come).

        Waits up to ``timeout`` seconds for the step in progress to end.
        """
        self._runner.paused = True
        self._runner.notify()
        self._runner.wait_idle(timeout)

    def resume(self) -> None:
        """Resume a paused background thread."""
        self._runner.paused = False
        self._runner.notify()

    def stop(self, timeout: float = 10.0) -> Simulation | None:
        """Stop the background thread, wait up to ``timeout`` s for it, return its report.

        The thread stops after its current step or edit (a :meth:`solve_static`
        in progress gives up); edits still waiting stay queued for the next
        step or :meth:`flush`. Raises :class:`~funicular.errors.FunicularError`
        if the thread is still running after ``timeout``.
        """
        runner = self._runner
        runner.request_stop()
        if runner.here:  # from a frame callback: the thread ends after this step
            return self.last_report
        if not runner.join(timeout):
            raise FunicularError(
                f"the session's thread did not stop within {timeout:g} s "
                "(a step or a frame callback is still running); call stop() again to wait"
            )
        runner.thread = None
        runner.stop_requested = False
        return self.last_report

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the background thread to end by itself; True when it has."""
        return self._runner.join(timeout) or self._runner.thread is None

    def flush(self, timeout: float | None = 10.0) -> None:
        """Apply pending edits now (or wait, up to ``timeout``, for the running thread to)."""
        runner = self._runner
        if runner.alive and not runner.here:
            runner.notify()
            self._queue.wait_drained(1e9 if timeout is None else timeout, lambda: runner.alive)
            if not runner.alive and self.pending:
                with self._lock:
                    self._apply_all()
            return
        with self._lock:
            self._apply_all()
            self._publish(force=True)

    def subscribe(self, callback: Callable[[Frame], Any], rate: float = 30.0) -> Subscription:
        """Call ``callback(frame)`` after steps and edits, at most ``rate`` times a second."""
        if not callable(callback):
            raise ModelError(f"callback must be callable, got {callback!r}")
        if isinstance(rate, bool) or not (isinstance(rate, (int, float)) and rate > 0):
            raise ModelError(f"rate must be a number of frames per second > 0, got {rate!r}")
        return self._subscribers.add(callback, float(rate))

    @contextlib.contextmanager
    def undo_step(self) -> Iterator[None]:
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
        if getattr(self._steps, "token", None) is not None:
            yield
            return
        self._steps.token = object()
        try:
            yield
        finally:
            self._steps.token = None

    # ------------------------------------------------------------- internals
    def _initial_model(self) -> Model:
        return self._initial

    def _stopping(self) -> bool:
        return self._runner.stop_requested

    def _submit(self, edit: E.Edit) -> E.World:
        """Check ``edit`` against the queued future and queue it; return that future."""
        step = getattr(self._steps, "token", None)
        if step is not None and edit.undoable and edit.step is None:
            edit = dataclasses.replace(edit, step=step)
        shadow = self._queue.submit(edit, self._state.time, self._make_room)
        self._runner.notify()
        return shadow

    def _make_room(self) -> bool:
        """Apply waiting edits in this thread (nothing else steps); True if this thread did."""
        if self._runner.alive and not self._runner.here:
            return False
        with self._lock:
            self._apply_all()
        return True

    def _apply_all(self) -> None:
        while self._apply_batch():
            pass

    def _apply_batch(self) -> bool:
        """Apply up to ``batch`` queued edits in order (caller holds the lock); True if any."""
        applied = 0
        self._topology = False
        runner = self._runner
        while applied < self.batch and not (runner.stop_requested and runner.here):
            edit = self._queue.take()
            if edit is None:
                break
            try:
                self._apply(edit)
            finally:
                self._queue.done()
            applied += 1
        if applied:
            world = self._world
            self._stepper.update(world.model, topology=self._topology)
            self._stepper.set_integrator(world.integrator)
            self._stepper.set_drag(world.drag)
            self._info = self._stepper.measure(world.positions, world.velocities)
            self._announce()
            self._publish(force=False)
        return applied > 0

    def _apply(self, edit: E.Edit) -> None:
        t = self._state.time
        try:
            world, change = apply_edit(self._world, self._history, edit, t)
        except E.Interrupted as exc:
            self.errors.append(str(exc))
            return
        except FunicularError as exc:  # checked on the shadow; report, never crash the loop
            self.errors.append(f"{edit.name}: {exc}")
            return
        except Exception as exc:  # e.g. a solver option the solver refused: report it too
            self.errors.append(f"{edit.name}: {type(exc).__name__}: {exc}")
            return
        self._world = world
        if isinstance(change.record, E.SolveStatic):
            self.last_equilibrium = change.record.result
        # one structure update per batch: True wins, then None (check), then False
        owed = {"topology": True, "value": False}.get(edit.kind)
        if owed is True or self._topology is True:
            self._topology = True
        elif owed is None or self._topology is None:
            self._topology = None
        time = 0.0 if edit.kind == "reset" else t
        self._state = State(world.positions, world.velocities, time)
        self.model_version += 1
        self.log.append((self.steps, time, edit.name))
        if self.journal is not None:
            self.journal.append(change.record)

    def _announce(self) -> None:
        """Publish the newest state with everything it belongs to, in one assignment."""
        model = self._world.model
        self._moment = Moment(self._state, self._info, model, self.steps, self.model_version)

    def _publish(self, force: bool = False) -> None:
        self._subscribers.publish(lambda: self.last_frame, force)

    def _run(self, stop: StopRules, background: bool = False) -> Simulation:
        report = run_steps(
            self._stepper,
            self._state,
            dt=self._world.dt,
            stop=stop,
            kinetic_damping=self.kinetic_damping,
            before_step=self._before_background_step if background else self._apply_all,
            progress=self._after_step,
            get_stepper=lambda: (self._stepper, self._state, self._world.dt),
            should_stop=(lambda: self._runner.stop_requested) if background else None,
        )
        self.last_report = report
        if report.stopped_by == "non_finite":
            self.errors.append(report.stop_reason)
        self._publish(force=True)
        return report

    def _after_step(self, state: State, info: StepInfo) -> None:
        world = self._world
        world, landed = E.arrivals(world, state) if world.motions else (world, [])
        if landed:  # dragged supports reached their targets
            self._world = world
            state = State(world.positions, world.velocities, state.time)
            if self.journal is not None:
                self.journal.extend(landed)
        else:
            world.positions, world.velocities = state.positions, state.velocities
        self._state = state
        self._info = info
        self.steps += 1
        self._announce()
        self._publish()

    def _background(self, stop: StopRules) -> None:
        self._lock.acquire()
        try:
            self._runner.restart_clock(self._state.time)
            self._run(stop, background=True)
        except Exception as exc:  # report, never die silently
            self.errors.append(f"the background run stopped: {type(exc).__name__}: {exc}")
        finally:
            self._runner.paused = False
            self._runner.stop_requested = False  # the thread is done: the flag is spent
            self._lock.release()

    def _before_background_step(self) -> None:
        runner, pending = self._runner, lambda: len(self._queue) > 0
        if runner.hold_while_paused(self._lock, self._apply_batch, pending):
            runner.restart_clock(self._state.time)
        self._apply_batch()
        runner.pace(self._state.time, self._apply_batch, pending)
