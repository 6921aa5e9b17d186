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
one queue and apply between steps, in order, keeping the positions and
velocities of every particle that stays. When nothing is stepping, edits
apply at the next step or at :meth:`Session.flush`.

Edits that change topology or supports (add / remove particles and springs,
subdivide, fix / release) rebuild the structure; value edits (loads, masses,
gravity, rest lengths, stiffness, damping, support positions) keep it.
Every applied edit increments ``model_version``.

Edits never modify an array of the model in place: each replaces the arrays
it changes, so the undo history shares the unchanged ones.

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

import copy
import math
import threading
import time as _time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .errors import FunicularError, ModelError
from .model import (
    BEHAVIORS,
    SPRING_ARRAYS,
    Model,
    _axes_mask,
    _index_value,
    _number_value,
    _vec3_value,
)
from .solvers.dynamics import (
    Integrator,
    Simulation,
    StepInfo,
    StopRules,
    check_drag,
    check_dt,
    check_integrator,
    run_steps,
)
from .state import State

__all__ = ["Session", "Frame", "Subscription"]

_WHOLE = ("reset", "solve_static")


class Frame(NamedTuple):
    """What subscribers receive.

    Attributes
    ----------
    state : State
    time : float
    step : int
        Steps taken by the session so far.
    kinetic_energy : float
    relative_residual : float
        Largest out-of-balance force over the total applied load.
    max_speed : float
    forces : (m,) float
        Axial spring forces (+ tension) of the current model at ``state``.
    settled : bool
        Relative residual and largest speed (over the model's extent per
        second) both below the session's ``settle_tolerance``.
    model_version : int
        Number of edits applied so far.
    """

    state: State
    time: float
    step: int
    kinetic_energy: float
    relative_residual: float
    max_speed: float
    forces: np.ndarray
    settled: bool
    model_version: int


class Subscription:
    """A frame callback of a :class:`Session`; :meth:`remove` ends it.

    A callback that raises is removed; the exception is kept in ``error``.
    """

    def __init__(self, session: Session, callback: Callable[[Frame], Any], rate: float) -> None:
        self._session = session
        self.callback = callback
        self.rate = rate
        self.error: BaseException | None = None
        self._last = -math.inf
        self.active = True

    def remove(self) -> None:
        """Stop receiving frames."""
        self.active = False
        self._session._unsubscribe(self)

    def _due(self, now: float, force: bool) -> bool:
        return self.active and (force or now - self._last >= 1.0 / self.rate)


@dataclass
class _World:
    """Everything an edit may change; copied shallowly (arrays are replaced, never mutated)."""

    model: Model
    positions: np.ndarray
    velocities: np.ndarray
    integrator: str
    dt: float
    drag: float
    motions: dict = field(default_factory=dict)  # particle -> (velocity (3,), end time, target)

    def copy(self) -> _World:
        return _World(
            copy.copy(self.model),
            self.positions,
            self.velocities,
            self.integrator,
            self.dt,
            self.drag,
            dict(self.motions),
        )


class _Edit(NamedTuple):
    name: str
    kind: str  # "value" | "topology" | "undo" | "reset"
    apply: Callable[[_World, float], np.ndarray | None]  # returns old index of each new particle
    check: Callable[[_World, float], np.ndarray | None] | None = None  # shadow version
    merge: Any = None  # consecutive edits with the same key share one undo step (a drag)


class _Snapshot(NamedTuple):
    world: _World
    mapping: np.ndarray | None  # for each particle after the edit: its index before (-1: new)
    whole: bool = False  # undo brings the whole world back (reset, solve_static)


def _replace_rows(array: np.ndarray, rows: Any, values: Any) -> np.ndarray:
    out = array.copy()
    out[rows] = values
    return out


class Session:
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
    blas_threads : int or None
        BLAS threads during implicit steps (default 1; see
        :class:`~funicular.solvers.dynamics.Integrator`).
    factor_threads : int or None
        Threads of the sparse factorisation and of PARDISO's solves (default: every
        core; 1 when the session shares the machine with busy threads, as the live
        viewer does).
    settle_tolerance : float
        Threshold of ``Frame.settled`` (default 1e-6).
    undo_depth : int
        Edits kept for :meth:`undo` (default 100).

    Attributes
    ----------
    model_version : int
        Edits applied so far.
    steps : int
        Steps taken so far (sub-steps not counted).
    log : deque of (step, time, edit name)
        The last 1000 applied edits, in the order they applied.
    errors : list of str
        What went wrong without raising: a frame callback that failed, a run
        stopped by a non-finite value, a background run that raised.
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
    :meth:`solve_static` the whole state before them comes back). Time is
    never rewound except by :meth:`reset`. Consecutive :meth:`move_support`
    calls on the same support (the moves of one drag) are one undo step, so a
    long drag neither floods the history nor needs many undos.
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
    ) -> None:
        if not isinstance(model, Model):
            raise ModelError(f"a session needs a Model, got {type(model).__name__}")
        model.validate()
        self._initial = model.copy()
        world = _World(
            model=model.copy(),
            positions=_frozen(model.positions),
            velocities=_frozen(np.zeros_like(model.positions)),
            integrator=check_integrator(integrator),
            dt=check_dt(dt),
            drag=check_drag(drag),
        )
        self._world = world
        self._stepper = Integrator(
            world.model,
            world.integrator,
            drag=world.drag,
            backend=backend,
            blas_threads=blas_threads,
            factor_threads=factor_threads,
        )
        self._state = State(world.positions, world.velocities, 0.0)
        self.kinetic_damping = bool(kinetic_damping)
        self.settle_tolerance = float(settle_tolerance)
        self.undo_depth = int(undo_depth)
        self._undo: list[_Snapshot] = []
        self._merge_open: Any = None  # merge key of the edit that made the top undo snapshot
        # validation mirror: the world once every queued edit has applied
        self._shadow = world.copy()
        self._shadow_undo: list[_Snapshot] = []
        self._shadow_merge_open: Any = None
        self._queue: deque[_Edit] = deque()
        self._edit_lock = threading.Lock()  # guards the queue and the shadow
        self._in_flight = False  # an edit is popped from the queue and being applied
        self._lock = threading.RLock()  # the right to step or apply edits
        self._wake = threading.Condition(threading.Lock())
        self._drained = threading.Condition(threading.Lock())
        self.model_version = 0
        self.steps = 0
        self.errors: list[str] = []
        self.log: deque[tuple[int, float, str]] = deque(maxlen=1000)  # (step, time, edit) applied
        self.last_equilibrium = None
        self.last_report: Simulation | None = None
        self._info: StepInfo = self._stepper.measure(world.positions, world.velocities)
        self._frame: Frame | None = None
        self._subscriptions: list[Subscription] = []
        self._thread: threading.Thread | None = None
        self._stop_flag = False
        self._paused = False
        self._idle = False  # the background thread is waiting, paused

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
    def running(self) -> bool:
        """True while the background thread steps (not paused)."""
        return self._thread is not None and self._thread.is_alive() and not self._paused

    @property
    def paused(self) -> bool:
        """True while the background thread is paused."""
        return self._thread is not None and self._thread.is_alive() and self._paused

    @property
    def pending(self) -> int:
        """Edits queued but not applied yet."""
        return len(self._queue)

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
        """A :class:`Frame` of the newest state."""
        frame = self._frame
        if frame is None or frame.state is not self._state:
            frame = self._make_frame()
        return frame

    # --------------------------------------------------------------- advance
    def step(self, n: int = 1) -> State:
        """Apply pending edits and take ``n`` steps (edits queued meanwhile apply between them)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ModelError(f"step count must be an integer >= 0, got {n!r}")
        self._refuse_if_running("step")
        with self._lock:
            if n == 0:
                self._apply_pending()
                return self._state
            self._run(StopRules(max_steps=int(n)))
        return self._state

    def run(self, stop: StopRules | None = None) -> Simulation:
        """Step until ``stop`` holds (default :class:`StopRules` bounds); return the report."""
        stop = StopRules() if stop is None else stop
        if not isinstance(stop, StopRules):
            raise ModelError(f"stop must be a StopRules, got {type(stop).__name__}")
        self._refuse_if_running("run")
        with self._lock:
            return self._run(stop)

    def start(self, stop: StopRules | None = None, *, realtime: bool = True) -> None:
        """Step in a background thread until :meth:`stop` (or ``stop`` rules hold).

        With ``realtime`` the thread waits so that simulated time keeps pace
        with the clock (one ``dt`` per ``dt`` seconds) when it can.
        """
        if stop is not None and not isinstance(stop, StopRules):
            raise ModelError(f"stop must be a StopRules, got {type(stop).__name__}")
        if self._thread is not None and self._thread.is_alive():
            raise FunicularError("the session is already running; stop() it first")
        self._stop_flag = False
        self._paused = False
        rules = stop if stop is not None else StopRules(max_steps=2**62)
        self._thread = threading.Thread(
            target=self._background, args=(rules, bool(realtime)), name="funicular-session"
        )
        self._thread.daemon = True
        self._thread.start()

    def pause(self, timeout: float = 5.0) -> None:
        """Pause the background thread after its current step (edits still apply as they come).

        Waits up to ``timeout`` seconds for the step in progress to end.
        """
        self._paused = True
        thread = self._thread
        if thread is None or thread is threading.current_thread():
            return
        deadline = _time.monotonic() + timeout
        while thread.is_alive() and not self._idle and _time.monotonic() < deadline:
            _time.sleep(0.001)

    def resume(self) -> None:
        """Resume a paused background thread."""
        self._paused = False
        self._notify()

    def stop(self, timeout: float | None = None) -> Simulation | None:
        """Stop the background thread and wait for it; return its report."""
        thread = self._thread
        self._stop_flag = True
        self._notify()
        if thread is not None:
            thread.join(timeout)
        if thread is None or not thread.is_alive():
            self._thread = None
            self._stop_flag = False
        return self.last_report

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the background thread to end by itself; True when it has."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True

    def flush(self, timeout: float | None = 10.0) -> None:
        """Apply pending edits now (or wait, up to ``timeout``, for the running thread to)."""
        thread = self._thread
        if thread is not None and thread.is_alive() and thread is not threading.current_thread():
            self._notify()
            deadline = None if timeout is None else _time.monotonic() + timeout
            with self._drained:
                while self._queue and thread.is_alive():
                    left = None if deadline is None else deadline - _time.monotonic()
                    if left is not None and left <= 0:
                        break
                    self._drained.wait(0.05 if left is None else min(left, 0.05))
            if not self._queue or not thread.is_alive():
                if self._queue:
                    with self._lock:
                        self._apply_pending()
            return
        with self._lock:
            self._apply_pending()
            self._publish(force=True)

    # --------------------------------------------------------------- frames
    def subscribe(self, callback: Callable[[Frame], Any], rate: float = 30.0) -> Subscription:
        """Call ``callback(frame)`` after steps and edits, at most ``rate`` times a second."""
        if not callable(callback):
            raise ModelError(f"callback must be callable, got {callback!r}")
        if isinstance(rate, bool) or not (isinstance(rate, (int, float)) and rate > 0):
            raise ModelError(f"rate must be a number of frames per second > 0, got {rate!r}")
        sub = Subscription(self, callback, float(rate))
        with self._edit_lock:
            self._subscriptions = [*self._subscriptions, sub]
        return sub

    def _unsubscribe(self, sub: Subscription) -> None:
        with self._edit_lock:
            self._subscriptions = [s for s in self._subscriptions if s is not sub]

    # ---------------------------------------------------------------- edits
    def move_support(self, i: int, position: Sequence[float]) -> None:
        """Set the restrained coordinates of support ``i`` to ``position`` (free ones move on)."""
        p = _vec3_value(position, f"support {i}: position")

        def apply(w: _World, t: float) -> None:
            i_ = _support(w.model, i)
            mask = w.model.fixed[i_]
            w.model.positions = _replace_rows(
                w.model.positions, i_, np.where(mask, p, w.model.positions[i_])
            )
            w.positions = _frozen(
                _replace_rows(w.positions, i_, np.where(mask, p, w.positions[i_]))
            )
            w.velocities = _frozen(
                _replace_rows(w.velocities, i_, np.where(mask, 0.0, w.velocities[i_]))
            )
            w.motions.pop(i_, None)

        # the moves of one drag (the same support, one after another) are one undo step
        self._submit(_Edit("move_support", "value", apply, merge=("move_support", int(i))))

    def drag_support(self, i: int, target: Sequence[float], duration: float) -> None:
        """Move support ``i`` to ``target`` at constant speed over ``duration`` seconds."""
        p = _vec3_value(target, f"support {i}: target")
        d = _number_value(duration, f"support {i}: duration")
        if d <= 0:
            raise ModelError(f"support {i}: duration must be > 0 s, got {duration!r}")

        def apply(w: _World, t: float) -> None:
            i_ = _support(w.model, i)
            mask = w.model.fixed[i_]
            velocity = np.where(mask, (p - w.positions[i_]) / d, 0.0)
            w.velocities = _frozen(
                _replace_rows(w.velocities, i_, np.where(mask, velocity, w.velocities[i_]))
            )
            w.motions[i_] = (velocity, t + d, p)

        self._submit(_Edit("drag_support", "value", apply))

    def fix(self, i: int, axes: bool | str | Sequence[bool] = True) -> None:
        """Restrain particle ``i`` where it is now, on ``axes`` (True, "xz" or 3 booleans)."""
        mask = _axes_mask(axes, f"particle {i}")

        def apply(w: _World, t: float) -> None:
            i_ = _particle(w.model, i)
            fixed = _replace_rows(w.model.fixed, i_, w.model.fixed[i_] | mask)
            w.model.fixed = fixed
            w.model.positions = _replace_rows(
                w.model.positions, i_, np.where(mask, w.positions[i_], w.model.positions[i_])
            )
            w.velocities = _frozen(
                _replace_rows(w.velocities, i_, np.where(mask, 0.0, w.velocities[i_]))
            )

        self._submit(_Edit("fix", "topology", apply))

    def release(self, i: int, axes: bool | str | Sequence[bool] = True) -> None:
        """Free particle ``i`` on ``axes``; it keeps its current velocity."""
        mask = _axes_mask(axes, f"particle {i}")

        def apply(w: _World, t: float) -> None:
            i_ = _particle(w.model, i)
            w.model.fixed = _replace_rows(w.model.fixed, i_, w.model.fixed[i_] & ~mask)
            if i_ in w.motions and not w.model.fixed[i_].any():
                w.motions.pop(i_)

        self._submit(_Edit("release", "topology", apply))

    def set_gravity(self, vector: Sequence[float]) -> None:
        """Set the gravitational acceleration (3 numbers)."""
        g = _vec3_value(vector, "gravity")

        def apply(w: _World, t: float) -> None:
            w.model.gravity = g.copy()

        self._submit(_Edit("set_gravity", "value", apply))

    def set_load(self, i: int, force: Sequence[float]) -> None:
        """Set (replace) the point load on particle ``i``."""
        f = _vec3_value(force, f"load on particle {i}: force")

        def apply(w: _World, t: float) -> None:
            w.model.loads = _replace_rows(w.model.loads, _particle(w.model, i), f)

        self._submit(_Edit("set_load", "value", apply))

    def set_mass(self, i: int, mass: float) -> None:
        """Set the mass of particle ``i`` (>= 0)."""
        m = _number_value(mass, f"particle {i}: mass")
        if m < 0:
            raise ModelError(f"particle {i}: mass must be a finite number >= 0, got {mass!r}")

        def apply(w: _World, t: float) -> None:
            w.model.masses = _replace_rows(w.model.masses, _particle(w.model, i), m)

        self._submit(_Edit("set_mass", "value", apply))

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

    def set_drag(self, c: float) -> None:
        """Set the viscous drag on every particle."""
        c = check_drag(c)

        def apply(w: _World, t: float) -> None:
            w.drag = c

        self._submit(_Edit("set_drag", "value", apply))

    def set_integrator(self, name: str, dt: float | None = None) -> None:
        """Switch integrator (and optionally the time step); the structure is kept."""
        name = check_integrator(name)
        step = None if dt is None else check_dt(dt)

        def apply(w: _World, t: float) -> None:
            w.integrator = name
            if step is not None:
                w.dt = step

        self._submit(_Edit("set_integrator", "value", apply))

    def add_particle(
        self,
        position: Sequence[float],
        mass: float = 1.0,
        fixed: bool | str | Sequence[bool] = False,
    ) -> int:
        """Add a particle at rest at ``position``; return its index."""
        p = _vec3_value(position, "new particle: position")
        m = _number_value(mass, "new particle: mass")
        if m < 0:
            raise ModelError(f"new particle: mass must be a finite number >= 0, got {mass!r}")
        mask = _axes_mask(fixed, "new particle")

        def apply(w: _World, t: float) -> np.ndarray:
            model = w.model
            n = model.n_particles
            model.positions = np.vstack([model.positions, p[None]])
            model.masses = np.append(model.masses, m)
            model.fixed = np.vstack([model.fixed, mask[None]])
            model.loads = np.vstack([model.loads, np.zeros((1, 3))])
            w.positions = _frozen(np.vstack([w.positions, p[None]]))
            w.velocities = _frozen(np.vstack([w.velocities, np.zeros((1, 3))]))
            return np.append(np.arange(n), -1)

        return self._submit(
            _Edit("add_particle", "topology", apply), lambda w: w.model.n_particles - 1
        )

    def remove_particle(self, i: int) -> None:
        """Remove particle ``i`` and its springs; higher indices shift down by one."""

        def apply(w: _World, t: float) -> np.ndarray:
            model = w.model
            i_ = _particle(model, i)
            n = model.n_particles
            keep = np.arange(n) != i_
            springs_keep = ~(model.springs_ends == i_).any(axis=1)
            _take_springs(model, springs_keep)
            ends = model.springs_ends
            model.springs_ends = ends - (ends > i_)
            for name in ("positions", "masses", "fixed", "loads"):
                setattr(model, name, getattr(model, name)[keep])
            model.faces = [tuple(v - (v > i_) for v in f) for f in model.faces if i_ not in f]
            w.positions = _frozen(w.positions[keep])
            w.velocities = _frozen(w.velocities[keep])
            w.motions = {(k - (k > i_)): v for k, v in w.motions.items() if k != i_}
            return np.flatnonzero(keep)

        self._submit(_Edit("remove_particle", "topology", apply))

    def add_spring(
        self,
        i: int,
        j: int,
        *,
        stiffness: float | None = None,
        EA: float | None = None,
        rest_length: float | None = None,
        damping: float = 0.0,
        behavior: str = "elastic",
        group: str = "",
    ) -> int:
        """Add a spring from ``i`` to ``j``; return its index.

        ``rest_length`` defaults to the particles' current distance.
        """
        if behavior not in BEHAVIORS:
            raise ModelError(
                f"new spring: unknown behavior {behavior!r}; expected one of "
                + ", ".join(repr(b) for b in BEHAVIORS)
            )
        fallback: list[float] = []

        def apply(w: _World, t: float) -> None:
            model = w.model
            rest = rest_length
            if rest is None:
                a, b = _index_value(i, "spring end"), _index_value(j, "spring end")
                n = model.n_particles
                if 0 <= a < n and 0 <= b < n:
                    distance = float(np.linalg.norm(w.positions[b] - w.positions[a]))
                    if distance > 0 or not fallback:
                        rest = distance
                    else:
                        rest = fallback[0]  # the ends met since the edit was checked
                    if not fallback:
                        fallback.append(distance)
            candidate = copy.copy(model)
            candidate.add_spring(
                i,
                j,
                stiffness=stiffness,
                EA=EA,
                rest_length=rest,
                damping=damping,
                behavior=behavior,
                group=group,
            )
            w.model = candidate

        return self._submit(_Edit("add_spring", "topology", apply), lambda w: w.model.n_springs - 1)

    def remove_spring(self, s: int) -> None:
        """Remove spring ``s``; higher indices shift down by one."""

        def apply(w: _World, t: float) -> None:
            model = w.model
            s_ = _spring(model, s)
            keep = np.arange(model.n_springs) != s_
            _take_springs(model, keep)

        self._submit(_Edit("remove_spring", "topology", apply))

    def subdivide_spring(self, s: int, mass: float = 0.0) -> int:
        """Split spring ``s`` at its current midpoint with a new particle; return its index.

        The halves keep the behaviour, group and EA, with half the rest
        length and twice the stiffness and damping (the same spring in
        series). Spring ``s`` becomes the first half; the second is appended.
        """
        m = _number_value(mass, f"spring {s}: mass of the new particle")
        if m < 0:
            raise ModelError(f"spring {s}: the new particle's mass must be >= 0, got {mass!r}")

        def apply(w: _World, t: float) -> np.ndarray:
            model = w.model
            s_ = _spring(model, s)
            a, b = (int(e) for e in model.springs_ends[s_])
            n = model.n_particles
            mid = 0.5 * (w.positions[a] + w.positions[b])
            model.positions = np.vstack([model.positions, mid[None]])
            model.masses = np.append(model.masses, m)
            model.fixed = np.vstack([model.fixed, np.zeros((1, 3), bool)])
            model.loads = np.vstack([model.loads, np.zeros((1, 3))])
            velocity = 0.5 * (w.velocities[a] + w.velocities[b])
            w.positions = _frozen(np.vstack([w.positions, mid[None]]))
            w.velocities = _frozen(np.vstack([w.velocities, velocity[None]]))
            k, ea = model.springs_stiffness, model.springs_EA
            new_k = np.append(k, k[s_] * 2 if not np.isnan(k[s_]) else np.nan)
            new_k[s_] = new_k[-1]
            model.springs_stiffness = new_k
            model.springs_EA = np.append(ea, ea[s_])
            q = np.append(model.springs_force_density, 2 * model.springs_force_density[s_])
            q[s_] = q[-1]  # each half carries the whole force q·l: 2q times half the length
            model.springs_force_density = q
            rest = np.append(model.springs_rest_lengths, model.springs_rest_lengths[s_] / 2)
            rest[s_] = rest[-1]
            model.springs_rest_lengths = rest
            damping = np.append(model.springs_damping, model.springs_damping[s_] * 2)
            damping[s_] = damping[-1]
            model.springs_damping = damping
            model.springs_behavior = np.append(model.springs_behavior, model.springs_behavior[s_])
            model.springs_groups = np.append(
                model.springs_groups, model.springs_groups[s_ : s_ + 1]
            )
            ends = np.vstack([model.springs_ends, [[n, b]]])
            ends[s_] = (a, n)
            model.springs_ends = ends
            return np.append(np.arange(n), -1)

        return self._submit(
            _Edit("subdivide_spring", "topology", apply), lambda w: w.model.n_particles - 1
        )

    def reset(self) -> None:
        """Back to the initial model, at rest in its drawn positions, at t = 0."""

        def apply(w: _World, t: float) -> np.ndarray | None:
            fresh = self._initial.copy()
            w.model = fresh
            w.positions = _frozen(fresh.positions)
            w.velocities = _frozen(np.zeros_like(fresh.positions))
            w.motions = {}
            return None

        self._submit(_Edit("reset", "reset", apply))

    def undo(self) -> None:
        """Undo the last applied (or queued) edit; particles that stay keep their motion."""
        with self._edit_lock:
            if not self._queue and not self._in_flight:
                self._resync_shadow()
            if not self._shadow_undo:
                raise ModelError("nothing to undo")
            snapshot = self._shadow_undo.pop()
            self._shadow = _undone(self._shadow, snapshot)
            self._shadow_merge_open = None
            self._queue.append(_Edit("undo", "undo", _no_change))
        self._notify()

    def solve_static(self, **options: Any) -> None:
        """Jump to the static equilibrium from the current state (``funicular.solve``).

        The result (an :class:`~funicular.Equilibrium`) is kept in
        ``last_equilibrium``; the velocities become zero. Options go to
        :func:`funicular.solve`.
        """
        from .solvers.static import solve

        def apply(w: _World, t: float) -> None:
            result = solve(w.model, positions=np.array(w.positions), **options)
            self.last_equilibrium = result
            if np.isfinite(result.positions).all():
                w.positions = _frozen(result.positions)
                w.velocities = _frozen(np.zeros_like(result.positions))
                w.motions = {}

        self._submit(_Edit("solve_static", "value", apply, _no_change))

    # ------------------------------------------------------------- internals
    def _spring_values(self, what, attribute, value, scale, springs, group) -> None:
        if (value is None) == (scale is None):
            raise ModelError(f"{what}: give exactly one of a value and scale")
        if scale is not None:
            factor = _number_value(scale, f"{what}: scale")
            if factor <= 0:
                raise ModelError(f"{what}: scale must be > 0, got {scale!r}")
        if springs is not None and group is not None:
            raise ModelError(f"{what}: give springs or group, not both")
        minimum_ok = (lambda a: a >= 0) if attribute == "springs_damping" else (lambda a: a > 0)
        bound = ">= 0" if attribute == "springs_damping" else "> 0"

        def apply(w: _World, t: float) -> None:
            model = w.model
            index = _selection(model, springs, group, what)
            if attribute == "springs_stiffness" and scale is not None:
                k = model.springs_stiffness.copy()
                ea = model.springs_EA.copy()
                k[index] *= factor
                ea[index] *= factor
                model.springs_stiffness, model.springs_EA = k, ea
                return
            current = getattr(model, attribute)
            if scale is not None:
                new = current[index] * factor
            else:
                new = np.asarray(value, float)
                if new.ndim == 1 and len(new) != len(current[index]):
                    raise ModelError(f"{what}: {len(new)} values for {len(current[index])} springs")
                if new.ndim > 1:
                    raise ModelError(f"{what}: give a number or one number per spring")
                new = np.broadcast_to(new, current[index].shape)
            bad = ~(np.isfinite(new) & minimum_ok(new))
            if bad.any():
                s = int(np.arange(len(current))[index][int(np.argmax(bad))])
                raise ModelError(
                    f"spring {s}: {what} must be finite and {bound}, got {float(new[bad][0])}"
                )
            out = current.copy()
            out[index] = new
            setattr(model, attribute, out)
            if attribute == "springs_stiffness":
                ea = model.springs_EA.copy()
                ea[index] = np.nan  # a stiffness given replaces EA
                model.springs_EA = ea

        self._submit(_Edit(f"set {what}", "value", apply))

    def _submit(self, edit: _Edit, result: Callable[[_World], int] | None = None) -> Any:
        """Validate ``edit`` on the shadow world, then queue it. Returns ``result(shadow)``."""
        with self._edit_lock:
            if not self._queue and not self._in_flight:
                self._resync_shadow()
            trial = self._shadow.copy()
            check = edit.check or edit.apply
            try:
                mapping = check(trial, self._state.time)
            except FunicularError:
                raise
            except (ValueError, TypeError, IndexError) as exc:
                raise ModelError(f"{edit.name}: {exc}") from None
            if edit.kind == "topology":
                trial.model.validate()
            whole = edit.name in _WHOLE
            if edit.merge is None or edit.merge != self._shadow_merge_open:
                self._shadow_undo.append(_Snapshot(self._shadow, mapping, whole))
                del self._shadow_undo[: -self.undo_depth]
            self._shadow_merge_open = edit.merge
            self._shadow = trial
            self._queue.append(edit)
            value = result(trial) if result is not None else None
        self._notify()
        return value

    def _resync_shadow(self) -> None:
        # nothing pending: the shadow is the current world (caller holds _edit_lock)
        self._shadow = self._world.copy()
        self._shadow_undo = list(self._undo)
        self._shadow_merge_open = self._merge_open

    def _notify(self) -> None:
        with self._wake:
            self._wake.notify_all()

    def _refuse_if_running(self, what: str) -> None:
        thread = self._thread
        if thread is not None and thread.is_alive() and thread is not threading.current_thread():
            if not self._paused:
                raise FunicularError(
                    f"cannot {what}: the session is running in the background; pause() or stop() it"
                )

    def _apply_pending(self) -> bool:
        """Apply queued edits in order (caller holds ``_lock``); True when any applied."""
        applied = False
        self._deferred: bool | None = False  # topology flag of the edits applied in this batch
        while True:
            with self._edit_lock:
                if not self._queue:
                    break
                edit = self._queue.popleft()
                self._in_flight = True
            try:
                self._apply(edit)
            finally:
                with self._edit_lock:
                    self._in_flight = False
            applied = True
        if applied:
            world = self._world
            self._stepper.update(world.model, topology=self._deferred)
            self._stepper.set_integrator(world.integrator)
            self._stepper.set_drag(world.drag)
            self._info = self._stepper.measure(world.positions, world.velocities)
            with self._drained:
                self._drained.notify_all()
        return applied

    def _apply(self, edit: _Edit) -> None:
        old = self._world
        if edit.kind == "undo":
            if not self._undo:  # cannot happen: the shadow refused it
                return
            snapshot = self._undo.pop()
            world = _undone(old, snapshot)
            topology = None
            self._merge_open = None
        else:
            world = old.copy()
            try:
                mapping = edit.apply(world, self._state.time)
            except FunicularError as exc:  # checked on the shadow; report, never crash the loop
                self.errors.append(f"{edit.name}: {exc}")
                return
            if edit.merge is None or edit.merge != self._merge_open:
                self._undo.append(_Snapshot(old, mapping, edit.name in _WHOLE))
                del self._undo[: -self.undo_depth]
            self._merge_open = edit.merge
            topology = {"topology": True, "value": False}.get(edit.kind)
        self._world = world
        # one structure update per batch of edits: True wins, then None (check), then False
        if topology is True or self._deferred is True:
            self._deferred = True
        elif topology is None or self._deferred is None:
            self._deferred = None
        time = 0.0 if edit.kind == "reset" else self._state.time
        self._state = State(world.positions, world.velocities, time)
        self.model_version += 1
        self.log.append((self.steps, time, edit.name))

    def _run(self, stop: StopRules, background: bool = False) -> Simulation:
        report = run_steps(
            self._stepper,
            self._state,
            dt=self._world.dt,
            stop=stop,
            kinetic_damping=self.kinetic_damping,
            before_step=self._background_before_step if background else self._before_step,
            progress=self._after_step,
            get_stepper=lambda: (self._stepper, self._state, self._world.dt),
            should_stop=(lambda: self._stop_flag) if background else None,
        )
        self.last_report = report
        if report.stopped_by == "non_finite":
            self.errors.append(report.stop_reason)
        self._publish(force=True)
        return report

    def _before_step(self) -> None:
        if self._apply_pending():
            self._publish(force=False)

    def _after_step(self, state: State, info: StepInfo) -> None:
        world = self._world
        if world.motions:
            state = self._finish_motions(world, state)
        world.positions, world.velocities = state.positions, state.velocities
        self._state = state
        self._info = info
        self.steps += 1
        self._publish()

    def _finish_motions(self, world: _World, state: State) -> State:
        done = [i for i, (_, end, _) in world.motions.items() if state.time >= end - 1e-12]
        if not done:
            return state
        x = np.array(state.positions)
        v = np.array(state.velocities)
        model_positions = world.model.positions.copy()
        for i in done:
            _, _, target = world.motions.pop(i)
            mask = world.model.fixed[i]
            x[i] = np.where(mask, target, x[i])
            v[i] = np.where(mask, 0.0, v[i])
            model_positions[i] = np.where(mask, target, model_positions[i])
        world.model.positions = model_positions
        return State.of(x, v, state.time)

    def _background(self, stop: StopRules, realtime: bool) -> None:
        self._lock.acquire()
        try:
            self._clock = (_time.monotonic(), self._state.time)
            self._realtime = realtime
            self._run(stop, background=True)
        except Exception as exc:  # report, never die silently
            self.errors.append(f"the background run stopped: {type(exc).__name__}: {exc}")
        finally:
            self._paused = False
            self._lock.release()
            with self._drained:
                self._drained.notify_all()

    def _background_before_step(self) -> None:
        if self._paused:
            self._lock.release()
            self._idle = True
            try:
                while self._paused and not self._stop_flag:
                    with self._wake:
                        if self._paused and not self._stop_flag and not self._queue:
                            self._wake.wait(0.1)
                    if self._queue:
                        with self._lock:
                            if self._apply_pending():
                                self._publish(force=True)
            finally:
                self._lock.acquire()
                self._idle = False
            self._clock = (_time.monotonic(), self._state.time)
        if self._apply_pending():
            self._publish(force=False)
        if self._realtime and not self._stop_flag:
            start_wall, start_sim = self._clock
            ahead = (self._state.time - start_sim) - (_time.monotonic() - start_wall)
            if self._state.time < start_sim:  # reset rewound time
                self._clock = (_time.monotonic(), self._state.time)
            elif ahead > 0:
                with self._wake:
                    if not self._queue and not self._stop_flag:
                        self._wake.wait(ahead)
            elif ahead < -0.5:  # fell behind: do not try to catch up
                self._clock = (_time.monotonic(), self._state.time)

    def _make_frame(self) -> Frame:
        state, info = self._state, self._info
        model = self._world.model
        extent = _extent(state.positions)
        tol = self.settle_tolerance
        frame = Frame(
            state=state,
            time=state.time,
            step=self.steps,
            kinetic_energy=info.kinetic_energy,
            relative_residual=info.relative_residual,
            max_speed=info.max_speed,
            forces=self._stepper.axial_forces(np.asarray(state.positions))
            if model.n_springs
            else np.zeros(0),
            settled=bool(
                info.relative_residual <= tol and info.max_speed <= tol * max(extent, 1e-300)
            ),
            model_version=self.model_version,
        )
        self._frame = frame
        return frame

    def _publish(self, force: bool = False) -> None:
        subs = self._subscriptions
        if not subs:
            return
        now = _time.monotonic()
        due = [s for s in subs if s._due(now, force)]
        if not due:
            return
        frame = self._make_frame()
        for sub in due:
            sub._last = now
            try:
                sub.callback(frame)
            except Exception as exc:  # a broken viewer must not stop the simulation
                sub.error = exc
                sub.remove()
                self.errors.append(f"a frame callback raised {type(exc).__name__}: {exc}; removed")


# ---------------------------------------------------------------- helpers
def _extent(positions: np.ndarray) -> float:
    """Largest side of the bounding box of ``positions`` (n, 3); 0 for none.

    Column by column: a reduction over the rows of an (n, 3) array is ten times slower.
    """
    if not len(positions):
        return 0.0
    return max(float(positions[:, k].max() - positions[:, k].min()) for k in range(3))


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def _no_change(w: _World, t: float) -> None:
    return None


def _particle(model: Model, i: Any) -> int:
    i = _index_value(i, "particle")
    if not 0 <= i < model.n_particles:
        raise ModelError(
            f"particle {i} does not exist (the model has {model.n_particles} particles)"
        )
    return i


def _support(model: Model, i: Any) -> int:
    i = _particle(model, i)
    if not model.fixed[i].any():
        raise ModelError(f"particle {i} is not a support (restrained on no axis); fix() it first")
    return i


def _spring(model: Model, s: Any) -> int:
    s = _index_value(s, "spring")
    if not 0 <= s < model.n_springs:
        raise ModelError(f"spring {s} does not exist (the model has {model.n_springs} springs)")
    return s


def _selection(model: Model, springs: Any, group: str | None, what: str) -> Any:
    if group is not None:
        mask = model.springs_groups == str(group)
        if not mask.any():
            names = sorted({g for g in model.springs_groups if g})
            known = ", ".join(repr(g) for g in names) if names else "none"
            raise ModelError(f"{what}: no spring is in group {group!r} (groups: {known})")
        return np.flatnonzero(mask)
    if springs is None:
        return slice(None)
    if isinstance(springs, (int, np.integer)) and not isinstance(springs, bool):
        return np.array([_spring(model, springs)])
    return np.array([_spring(model, s) for s in springs], dtype=np.int64)


def _take_springs(model: Model, keep: np.ndarray) -> None:
    for name in SPRING_ARRAYS:
        setattr(model, name, getattr(model, name)[keep])


def _undone(current: _World, snapshot: _Snapshot) -> _World:
    """The world before the snapshot's edit, with the current motion of particles that stayed."""
    before = snapshot.world.copy()
    mapping = snapshot.mapping
    n_before = before.model.n_particles
    if snapshot.whole:
        return before  # reset, solve_static: the state before them comes back
    if mapping is None:
        mapping = np.arange(n_before)
    x = np.array(before.positions)
    v = np.array(before.velocities)
    stayed = mapping >= 0
    x[mapping[stayed]] = current.positions[: len(mapping)][stayed]
    v[mapping[stayed]] = current.velocities[: len(mapping)][stayed]
    fixed = before.model.fixed
    x = np.where(fixed, before.model.positions, x)  # supports go back where they were
    v = np.where(fixed, 0.0, v)
    for i, (velocity, _, _) in before.motions.items():
        v[i] = np.where(fixed[i], velocity, v[i])
    before.positions, before.velocities = _frozen(x), _frozen(v)
    return before
