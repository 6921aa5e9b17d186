"""The loop of a live session: its world, state and queue, edits applied in batches, steps.

A :class:`Loop` is what a :class:`~funicular.session.Session` coordinates: it holds
the world (:mod:`funicular.session.edits`), the newest state, the integrator,
the history and the bounded queue of edits, applies waiting edits a batch at a
time between steps (one structure update a batch), counts and logs what it
applied and publishes each new moment to the subscribers. The session's public
methods call it under its lock; its background thread runs :meth:`Loop.background`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
from collections import deque
from collections.abc import Callable, Iterator
from typing import Any

from .._validate import index as _index
from .._validate import number as _number
from ..errors import FunicularError, ModelError
from ..linalg import check_backend
from ..linalg.threads import look_at_pools
from ..model import Model
from ..solvers.dynamics import Integrator, Simulation, StepInfo, StopRules, run_steps
from ..state import State
from . import edits as E
from . import whole as W
from .frames import Frame, Moment, Subscribers
from .history import History, apply_edit
from .queue import EditQueue
from .runner import Runner

__all__ = ["Loop"]


class Loop:
    """The state a session advances and the edits it applies (see the module).

    Parameters
    ----------
    world : World
        The model at rest, with its integrator, step and drag.
    stepper : dict
        Keyword arguments of the :class:`~funicular.solvers.dynamics.Integrator`.
    undo_depth, max_pending, edit_timeout, batch, journal, kinetic_damping
        As the session's.
    frame : callable
        The frame of the newest moment (what subscribers receive).
    """

    def __init__(
        self,
        world: E.World,
        stepper: dict[str, Any],
        *,
        undo_depth: int,
        max_pending: int,
        edit_timeout: float,
        batch: int,
        journal: bool,
        kinetic_damping: bool,
        frame: Callable[[], Frame],
    ) -> None:
        for value, what in ((undo_depth, "undo_depth"), (max_pending, "max_pending")):
            if _index(value, what) < 1:
                raise ModelError(f"{what} must be an integer >= 1, got {value!r}")
        if _index(batch, "batch") < 1:
            raise ModelError(f"batch must be an integer >= 1, got {batch!r}")
        if _number(edit_timeout, "edit_timeout") < 0:
            raise ModelError(f"edit_timeout must be a number >= 0, got {edit_timeout!r}")
        self.world = world
        self.stepper = Integrator(world.model, world.integrator, drag=world.drag, **stepper)
        self.state = State(world.positions, world.velocities, 0.0)
        self.history = History(int(undo_depth))
        self.lock = threading.RLock()  # the right to step or apply edits
        self.tokens = threading.local()  # the undo step a thread's edits belong to
        self.queue = EditQueue(
            lambda: (self.world, self.history), int(max_pending), float(edit_timeout)
        )
        self.runner = Runner()
        self._topology: bool | None = False  # structure update owed by the edits of a batch
        self.kinetic_damping = kinetic_damping
        self.batch = int(batch)
        self.frame = frame
        self.model_version = 0
        self.steps = 0
        self.errors: list[str] = []
        self.log: deque[tuple[int, float, str]] = deque(maxlen=1000)  # (step, time, edit) applied
        self.journal: list[E.Edit] | None = [] if journal else None
        self.last_equilibrium = None
        self.last_report: Simulation | None = None
        self.subscribers = Subscribers(self.errors)
        self.info: StepInfo = self.stepper.measure(world.positions, world.velocities)
        self.moment = Moment(self.state, self.info, world.model, 0, 0)

    @property
    def model(self) -> Model:
        return self.world.model

    # ------------------------------------------------------------ the thread
    def start(self, rules: StopRules, realtime: bool, rest: bool = False) -> None:
        """Step in a background thread until ``rules`` hold or :meth:`stop`."""
        if self.runner.alive:
            raise FunicularError("the session is already running; stop() it first")
        # the back end's library and the thread pools, found here: the background thread
        # would otherwise search for them while editing threads crowd it out
        check_backend(self.stepper.backend)
        look_at_pools()
        self.runner.start(lambda: self.background(rules), realtime, rest)

    def stop(self, timeout: float) -> Simulation | None:
        """Stop the background thread, wait up to ``timeout`` s for it, return its report."""
        runner = self.runner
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

    def flush(self, timeout: float | None) -> None:
        """Apply pending edits now (or wait, up to ``timeout``, for the running thread to)."""
        runner = self.runner
        if runner.alive and not runner.here:
            runner.notify()
            self.queue.wait_drained(1e9 if timeout is None else timeout, lambda: runner.alive)
            if not runner.alive and len(self.queue):
                with self.lock:
                    self.apply_all()
            return
        with self.lock:
            self.apply_all()
            self.publish(force=True)

    @contextlib.contextmanager
    def undo_step(self) -> Iterator[None]:
        """Edits submitted inside the block (from this thread) are one undo step."""
        if getattr(self.tokens, "token", None) is not None:
            yield
            return
        self.tokens.token = object()
        try:
            yield
        finally:
            self.tokens.token = None

    # ------------------------------------------------------------- the edits

    def stopping(self) -> bool:
        return self.runner.stop_requested

    def submit(self, edit: E.Edit) -> E.World:
        """Check ``edit`` against the queued future and queue it; return that future."""
        step = getattr(self.tokens, "token", None)
        if step is not None and edit.undoable and edit.step is None:
            edit = dataclasses.replace(edit, step=step)
        shadow = self.queue.submit(edit, self.state.time, self.make_room)
        self.runner.notify()
        return shadow

    def make_room(self) -> bool:
        """Apply waiting edits in this thread (nothing else steps); True if this thread did."""
        if self.runner.alive and not self.runner.here:
            return False
        with self.lock:
            self.apply_all()
        return True

    def apply_all(self) -> None:
        while self.apply_batch():
            pass

    def apply_batch(self) -> bool:
        """Apply up to ``batch`` queued edits in order (caller holds the lock); True if any."""
        applied = 0
        self._topology = False
        runner = self.runner
        while applied < self.batch and not (runner.stop_requested and runner.here):
            edit = self.queue.take()
            if edit is None:
                break
            try:
                self._apply(edit)
            finally:
                self.queue.done()
            applied += 1
        if applied:
            world = self.world
            self.stepper.update(world.model, topology=self._topology)
            self.stepper.set_integrator(world.integrator)
            self.stepper.set_drag(world.drag)
            self.info = self.stepper.measure(world.positions, world.velocities)
            self.announce()
            self.publish(force=False)
        return applied > 0

    def _apply(self, edit: E.Edit) -> None:
        t = self.state.time
        try:
            world, change = apply_edit(self.world, self.history, edit, t)
        except W.Interrupted as exc:
            self.errors.append(str(exc))
            return
        except FunicularError as exc:  # checked on the shadow; report, never crash the loop
            self.errors.append(f"{edit.name}: {exc}")
            return
        except Exception as exc:  # e.g. a solver option the solver refused: report it too
            self.errors.append(f"{edit.name}: {type(exc).__name__}: {exc}")
            return
        self.world = world
        if isinstance(change.record, W.SolveStatic):
            self.last_equilibrium = change.record.result
        # one structure update per batch: True wins, then None (check), then False
        owed = {"topology": True, "value": False}.get(edit.kind)
        if owed is True or self._topology is True:
            self._topology = True
        elif owed is None or self._topology is None:
            self._topology = None
        rewinds = edit.kind == "reset" or getattr(edit, "restart", False)
        time = 0.0 if rewinds else t
        self.state = State(world.positions, world.velocities, time)
        self.model_version += 1
        self.log.append((self.steps, time, edit.name))
        if self.journal is not None:
            self.journal.append(change.record)

    def announce(self) -> None:
        """Publish the newest state with everything it belongs to, in one assignment."""
        model = self.world.model
        self.moment = Moment(self.state, self.info, model, self.steps, self.model_version)

    def publish(self, force: bool = False) -> None:
        self.subscribers.publish(self.frame, force)

    def run(self, stop: StopRules, background: bool = False) -> Simulation:
        report = run_steps(
            self.stepper,
            self.state,
            dt=self.world.dt,
            stop=stop,
            kinetic_damping=self.kinetic_damping,
            before_step=self._before_background_step if background else self.apply_all,
            progress=self._after_step,
            get_stepper=lambda: (self.stepper, self.state, self.world.dt),
            should_stop=(lambda: self.runner.stop_requested) if background else None,
        )
        self.last_report = report
        if report.stopped_by == "non_finite":
            self.errors.append(report.reason)
        self.publish(force=True)
        return report

    def _after_step(self, state: State, info: StepInfo) -> None:
        world = self.world
        world, landed = E.arrivals(world, state) if world.motions else (world, [])
        if landed:  # dragged supports reached their targets
            self.world = world
            state = State(world.positions, world.velocities, state.time)
            if self.journal is not None:
                self.journal.extend(landed)
        else:
            world.positions, world.velocities = state.positions, state.velocities
        self.state = state
        self.info = info
        self.steps += 1
        self.announce()
        self.publish()

    def background(self, stop: StopRules) -> None:
        self.lock.acquire()
        try:
            self.runner.restart_clock(self.state.time)
            self.run(stop, background=True)
        except Exception as exc:  # report, never die silently
            self.errors.append(f"the background run stopped: {type(exc).__name__}: {exc}")
        finally:
            self.runner.paused = False
            self.runner.stop_requested = False  # the thread is done: the flag is spent
            self.lock.release()

    def _before_background_step(self) -> None:
        runner, pending = self.runner, lambda: len(self.queue) > 0
        while True:  # each round waits for a pause to end or an edit to arrive
            if runner.hold_while_paused(self.lock, self.apply_batch, pending):
                runner.restart_clock(self.state.time)
            resting = runner.rest and not pending() and self.frame().settled
            if not resting or runner.paused or runner.stop_requested:
                break
            runner.rest_until_edit(self.lock, self.apply_batch, pending)
            runner.restart_clock(self.state.time)
        self.apply_batch()
        runner.pace(self.state.time, self.apply_batch, pending)
