"""Runs of many steps: the stop rules, the recorder, the bounded loop and :func:`simulate`.

Every run is bounded (a time or a step limit). A run settles when every settle limit of
its :class:`StopRules` holds after a step *and* the state is in equilibrium (its
relative residual is small): a net momentarily still at the turning point of a swing,
or crawling under heavy damping, has not settled. A run that ends on its limit says why
it did not settle: still but out of balance, free-falling particles, or nothing that
damps its swinging. A step that produces a non-finite value is rejected and the run
stops at once, naming the step and the particles: the state never holds a NaN.
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ... import _validate
from ...errors import ModelError
from ...model import Model
from ...options import DEFAULT, DynamicsOptions, options_from
from ...results import DynamicsReport, FormState, Result, _from, form_state
from ...state import State
from .schemes import make_integrator
from .system import NonFinite, StepInfo, check_count, check_dt

__all__ = [
    "DEFAULT_MAX_STEPS",
    "EQUILIBRIUM_RESIDUAL",
    "StopRules",
    "Frames",
    "Simulation",
    "Recorder",
    "run_steps",
    "simulate",
    "check_state",
]

DEFAULT_MAX_STEPS = 100_000
"""Step limit applied when a :class:`StopRules` gives neither a time nor a step limit."""
EQUILIBRIUM_RESIDUAL = 1e-3
"""Relative residual below which a still state counts as in equilibrium (by default)."""

_SETTLE_LIMITS = ("max_speed", "max_displacement", "relative_residual")


def _positive_or_none(value: float | int | None, name: str) -> float | None:
    if value is None:
        return None
    if not _validate.is_number(value):
        raise ModelError(f"stop rule {name} must be a number, got {value!r}")
    if not (math.isfinite(float(value)) and float(value) > 0):
        raise ModelError(f"stop rule {name} must be a finite number > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class StopRules:
    """When a run stops.

    Settle limits (all that are given must hold at once, checked after each
    step): ``max_speed`` (largest particle speed), ``max_displacement``
    (largest particle movement in the last step), ``relative_residual``
    (largest out-of-balance force over the total applied load).

    ``equilibrium_residual`` (default :data:`EQUILIBRIUM_RESIDUAL`): when
    ``relative_residual`` is not given, the relative residual a state must
    also be below to settle on speed or displacement, so that "settled" means
    in equilibrium; None settles on motion alone.

    Bounds: ``max_time`` (simulated seconds; the last step is shortened to
    land on it) and ``max_steps``. When neither is given, ``max_steps`` is
    :data:`DEFAULT_MAX_STEPS`, so every run ends.

    Examples
    --------
    >>> StopRules(max_speed=1e-3).bounds
    (None, 100000)
    """

    max_speed: float | None = None
    max_displacement: float | None = None
    relative_residual: float | None = None
    max_time: float | None = None
    max_steps: int | None = None
    equilibrium_residual: float | None = EQUILIBRIUM_RESIDUAL

    def __post_init__(self) -> None:
        for name in _SETTLE_LIMITS + ("max_time", "equilibrium_residual"):
            object.__setattr__(self, name, _positive_or_none(getattr(self, name), name))
        steps = self.max_steps
        if steps is not None:
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
                raise ModelError(f"stop rule max_steps must be an integer >= 1, got {steps!r}")
            object.__setattr__(self, "max_steps", int(steps))

    @property
    def bounds(self) -> tuple[float | None, int | None]:
        """(max_time, max_steps) in force: at least one is not None."""
        if self.max_time is None and self.max_steps is None:
            return None, DEFAULT_MAX_STEPS
        return self.max_time, self.max_steps

    @property
    def settle_limits(self) -> dict[str, float]:
        """The settle limits that were given, by name."""
        return {
            name: getattr(self, name) for name in _SETTLE_LIMITS if getattr(self, name) is not None
        }

    def out_of_balance(self, info: StepInfo) -> bool:
        """True when ``info``'s state meets the motion limits but is not in equilibrium."""
        return (
            self.relative_residual is None
            and self.equilibrium_residual is not None
            and not info.relative_residual <= self.equilibrium_residual
        )


class Frames(NamedTuple):
    """Recorded snapshots: ``times (k,)`` and ``positions (k, n, 3)``."""

    times: np.ndarray
    positions: np.ndarray


@dataclass(frozen=True)
class Simulation(Result):
    """What :func:`simulate` (and :meth:`funicular.session.Session.run`) return.

    ``state`` is the last (finite) state as a :class:`~funicular.results.FormState`
    (positions, velocities, time, and the spring forces and reactions there),
    ``report`` a :class:`~funicular.results.DynamicsReport`: ``converged`` is whether
    the run settled, ``reason`` why it stopped in words, ``stopped_by`` which rule
    stopped it, ``iterations`` the steps taken. Besides the fields every result reads
    straight off (:class:`~funicular.results.Result`), these do too:

    Attributes
    ----------
    frames : Frames or None
        Recorded snapshots, when recording was asked for.
    settled : bool
        True when the settle limits of the :class:`StopRules` were met in equilibrium.
    steps : int
        Steps taken (sub-steps not counted).
    time : float
        Simulated time at the end (s).
    max_speed, kinetic_energy : float
        Largest particle speed and kinetic energy at the end.
    free_falling : tuple of int
        Particles no support holds against a net load (they fall forever).
    substeps : int
        Largest number of sub-steps an explicit integrator split a step into.
    """

    state: FormState
    report: DynamicsReport
    frames: Frames | None = None

    settled = _from("report", "converged", "The run settled (the same as ``converged``).")
    steps = _from("report", "iterations", "Steps taken (the same as ``iterations``).")
    time = _from("report", "time", "Simulated time at the end (s).")
    max_speed = _from("report", "max_speed", "Largest particle speed at the end.")
    kinetic_energy = _from("report", "kinetic_energy", "Kinetic energy at the end.")
    substeps = _from("report", "substeps", "Most sub-steps of one step.")
    free_falling = _from("report", "free_falling", "Particles that fall forever.")

    def to_state(self) -> State:
        """The last state as a :class:`~funicular.state.State` (to go on from)."""
        return State.of(self.state.positions, self.state.velocities, self.state.time)


class Recorder:
    """Keeps frames every ``every`` steps and/or at the given times."""

    def __init__(self, every: int | None, times: Sequence[float] | None) -> None:
        self.every = None if every is None else check_count(every, "record_every")
        if times is not None and (
            isinstance(times, (str, bytes)) or not isinstance(times, (Sequence, np.ndarray))
        ):
            raise ModelError(f"record_times must be a sequence of times, got {times!r}")
        wanted = (
            []
            if times is None
            else list(np.ravel(times) if isinstance(times, np.ndarray) else times)
        )
        for t in wanted:
            if not (_validate.is_number(t) and math.isfinite(float(t)) and t >= 0):
                raise ModelError(f"record_times must be finite times >= 0, got {t!r}")
        self.times = sorted({float(t) for t in wanted})
        self.enabled = self.every is not None or bool(self.times)
        self._t: list[float] = []
        self._x: list[np.ndarray] = []
        self._next = 0

    def next_time(self, after: float) -> float | None:
        """The first record time at or after ``after`` (None when none is left)."""
        while self._next < len(self.times) and self.times[self._next] < after - 1e-12:
            self._next += 1
        return self.times[self._next] if self._next < len(self.times) else None

    def offer(self, state: State, step: int, final: bool = False) -> None:
        """Keep ``state`` if it falls on the recording rule (or is the ``final`` one)."""
        if not self.enabled:
            return
        t = state.time
        keep = self.every is not None and (step % self.every == 0 or final)
        while self._next < len(self.times) and abs(self.times[self._next] - t) <= 1e-9 * max(1, t):
            keep = True
            self._next += 1
        if keep and not (self._t and self._t[-1] == t):
            self._t.append(t)
            self._x.append(np.array(state.positions))

    def frames(self) -> Frames | None:
        """The frames kept (None when recording was not asked for)."""
        if not self.enabled:
            return None
        if not self._x:
            return Frames(np.zeros(0), np.zeros((0, 0, 3)))
        return Frames(np.array(self._t), np.stack(self._x))


def _listed(items: Sequence[int]) -> str:
    return ", ".join(str(i) for i in items[:10]) + (", …" if len(items) > 10 else "")


def _non_finite_reason(step: int, t: float, particles: Sequence[int]) -> str:
    return (
        f"non-finite values (NaN or infinity) appeared at step {step} (t = {t:.6g} s) on "
        f"particle{'s' if len(particles) != 1 else ''} {_listed(particles)}; the step was "
        "rejected and the state is the last finite one (the step is too large for the "
        "stiffness, or a load or stiffness overflows)"
    )


def _shown(info: StepInfo, limits: dict[str, float]) -> str:
    return ", ".join(
        f"{name.replace('_', ' ')} {getattr(info, name):.3g} ≤ {value:.3g}"
        for name, value in limits.items()
    )


def _undamped_reason(integrator: Any, kinetic_damping: bool) -> str:
    """Why an explicit run cannot settle for want of damping ('' when something damps it)."""
    if getattr(integrator, "damps_numerically", True) or kinetic_damping:
        return ""
    drag, dampers = integrator.system.damping_sources()
    if drag:
        return ""
    if dampers:
        return (
            f"; the only damping is along the springs (axial dampers), which leaves the "
            f"swinging modes undamped under the {integrator.name} integrator: add drag or "
            "kinetic damping"
        )
    return (
        f"; nothing damps the motion (no drag, no kinetic damping, no spring damping) and "
        f"the {integrator.name} integrator does not damp it either: add drag or kinetic damping"
    )


def run_steps(
    integrator: Any,
    state: State,
    *,
    dt: float,
    stop: StopRules,
    kinetic_damping: bool = False,
    recorder: Recorder | None = None,
    progress: Callable[[State, StepInfo], None] | None = None,
    before_step: Callable[[], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    get_integrator: Callable[[], tuple[Any, State, float]] | None = None,
    get_stepper: Callable[[], tuple[Any, State, float]] | None = None,
) -> Simulation:
    """The bounded stepping loop shared by :func:`simulate` and the session.

    ``integrator`` is a :class:`~funicular.solvers.dynamics.base.TimeIntegrator` (or the
    compatibility :class:`~funicular.solvers.dynamics.Integrator`). ``before_step`` runs
    before every step (edits apply there); ``get_integrator`` then returns the integrator,
    state and dt to go on with (``get_stepper`` is its old name, kept for one release);
    ``should_stop`` stops the run from outside.
    """
    started = _time.perf_counter()
    dt = check_dt(dt)
    get_integrator = get_integrator or get_stepper
    limits = stop.settle_limits
    recorder = recorder or Recorder(None, None)
    start_time = state.time
    info = integrator.measure(np.asarray(state.positions), np.asarray(state.velocities))
    recorder.offer(state, 0)
    steps = 0
    substeps = 1
    previous_energy = info.kinetic_energy
    still: StepInfo | None = None  # the last step, when it met the limits out of balance

    while True:
        if before_step is not None:
            before_step()  # edits apply between steps
        if get_integrator is not None:
            integrator, state, dt = get_integrator()
        by, reason = _bound_reached(stop, state.time, start_time, steps, should_stop)
        if by:
            break
        target = _step_end(state.time, dt, recorder, stop, start_time)
        try:
            new, info = integrator.step(state, target - state.time)
        except NonFinite as exc:
            by, reason = "non_finite", _non_finite_reason(steps + 1, target, exc.particles)
            break
        new = new._replace(time=target)
        steps += 1
        substeps = max(substeps, info.substeps)
        reset = kinetic_damping and info.kinetic_energy < previous_energy
        if reset:  # past a peak of kinetic energy: take the motion out (dynamic relaxation)
            new = State.of(new.positions, np.where(integrator.free, 0.0, new.velocities), target)
            info = info._replace(max_speed=0.0, kinetic_energy=0.0)
        previous_energy = info.kinetic_energy
        state = new
        recorder.offer(state, steps)
        if progress is not None:
            progress(state, info)
        # a kinetic-damping reset zeroes the speed: not a sign of rest
        held = bool(limits) and not reset and _limits_hold(info, limits)
        still = info if held and stop.out_of_balance(info) else None
        if held and still is None:
            by, reason = "+".join(limits), _settled_reason(info, stop, state.time, steps)
            break

    if get_integrator is not None:
        integrator, state, dt = get_integrator()
    falling = integrator.free_falling
    if by in ("max_steps", "max_time") and limits:
        reason += _unsettled_reason(stop, still, falling, integrator, kinetic_damping)
    recorder.offer(state, steps, final=True)
    final = integrator.measure(np.asarray(state.positions), np.asarray(state.velocities))
    form = form_state(integrator.system.model, state.positions, state.velocities, state.time)
    report = DynamicsReport(
        converged=by not in ("max_steps", "max_time", "non_finite", "stopped"),
        reason=reason,
        iterations=steps,
        residual=float(np.abs(form.residuals).max(initial=0.0)),
        relative_residual=final.relative_residual,
        seconds=_time.perf_counter() - started,
        backend=getattr(integrator, "backend", None),
        stopped_by=by,
        time=float(state.time),
        max_speed=final.max_speed,
        kinetic_energy=final.kinetic_energy,
        substeps=substeps,
        free_falling=tuple(falling),
    )
    return Simulation(form, report, recorder.frames())


def _bound_reached(
    stop: StopRules, t: float, start: float, steps: int, should_stop: Callable[[], bool] | None
) -> tuple[str, str]:
    """(rule, reason) when a bound ends the run before the next step, else ("", "")."""
    max_time, max_steps = stop.bounds
    if max_steps is not None and steps >= max_steps:
        return "max_steps", f"step limit of {max_steps} steps reached at t = {t:.6g} s"
    if max_time is not None and t - start >= max_time - 1e-9 * max(1.0, max_time):
        return "max_time", f"time limit of {max_time:.6g} s reached after {steps} steps"
    if should_stop is not None and should_stop():
        return "stopped", f"stopped at t = {t:.6g} s after {steps} steps"
    return "", ""


def _step_end(t: float, dt: float, recorder: Recorder, stop: StopRules, start: float) -> float:
    """Where the next step ends: t + dt, or exactly on a record time or the time limit."""
    target = t + dt
    slack = 1e-9 * max(1.0, abs(target))
    landing = recorder.next_time(t + slack) if recorder.times else None
    if landing is not None and landing <= target + slack:
        target = landing
    max_time = stop.bounds[0]
    if max_time is not None and start + max_time <= target + slack:
        target = min(target, start + max_time)
    return target


def _limits_hold(info: StepInfo, limits: dict[str, float]) -> bool:
    return all(getattr(info, name) <= value for name, value in limits.items())


def _settled_reason(info: StepInfo, stop: StopRules, t: float, steps: int) -> str:
    shown = _shown(info, stop.settle_limits)
    if stop.relative_residual is None and stop.equilibrium_residual is not None:
        shown += f", relative residual {info.relative_residual:.3g}"
    return f"settled: {shown} at t = {t:.6g} s after {steps} steps"


def _unsettled_reason(
    stop: StopRules,
    still: StepInfo | None,
    falling: Sequence[int],
    integrator: Any,
    kinetic_damping: bool,
) -> str:
    """What a run that ended on its bound adds to its reason: why it did not settle."""
    if still is not None:
        return (
            f"; stopped moving but not in equilibrium: relative residual "
            f"{still.relative_residual:.3g} > {stop.equilibrium_residual:.3g} "
            f"({_shown(still, stop.settle_limits)})"
        )
    if falling:
        listed = _listed(falling)
        return f"; never settled; free-falling (no support holds them): particles {listed}"
    return "; never settled" + _undamped_reason(integrator, kinetic_damping)


def simulate(
    model: Model,
    *,
    integrator: str = DEFAULT,
    dt: float = DEFAULT,
    drag: float = DEFAULT,
    kinetic_damping: bool = DEFAULT,
    stop: StopRules | None = None,
    record_every: int | None = None,
    record_times: Sequence[float] | None = None,
    warm_start: State | Simulation | None = None,
    progress: Callable[[State, StepInfo], None] | None = None,
    backend: str | None = DEFAULT,
    max_substeps: int = DEFAULT,
    blas_threads: int | None = DEFAULT,
    factor_threads: int | None = DEFAULT,
    options: DynamicsOptions | None = None,
    state: State | None = None,
) -> Simulation:
    """Integrate the motion of ``model`` from rest (or ``warm_start``) until a stop rule holds.

    The settings are those of :class:`~funicular.options.DynamicsOptions` (where each
    default is defined): give them as keywords or as ``options``, not both.

    Parameters
    ----------
    model : Model
        Spring damping comes from ``model.springs_damping``.
    integrator : {"implicit", "rk4", "semi-implicit"}
        One of :data:`~funicular.solvers.dynamics.INTEGRATORS`.
    dt : float
        Time step (s); explicit integrators sub-step it when it is above their
        stable step (see :func:`~funicular.solvers.dynamics.stable_step`).
    drag : float
        Viscous drag on every particle (force per unit speed).
    kinetic_damping : bool
        Reset velocities to zero whenever the kinetic energy passes a peak.
    stop : StopRules, optional
        Default: ``StopRules()`` (only the default step limit).
    record_every : int, optional
        Keep a frame every this many steps (and the first and last).
    record_times : sequence of float, optional
        Keep frames at exactly these times (steps are shortened to land on them).
    warm_start : State or Simulation, optional
        Go on from here: a state, or the last state of an earlier run (default: the
        drawn positions at rest, t = 0).
    progress : callable(state, info), optional
        Called after every step.
    backend : str, optional
        Sparse back end for ``implicit``.
    max_substeps : int
        Bound on sub-steps of one explicit step (default 1000).
    blas_threads, factor_threads : int or None
        BLAS threads during implicit steps, and the factorisation's (see
        :class:`~funicular.solvers.dynamics.ImplicitEulerIntegrator`).
    options : DynamicsOptions, optional
        All the settings at once (instead of the keywords).
    state : State, optional
        The old name of ``warm_start`` (deprecated).

    Returns
    -------
    Simulation

    Raises
    ------
    ModelError
        A parameter is out of range (the message names it), or the model is invalid.

    Examples
    --------
    >>> from funicular.examples import chain
    >>> run = simulate(chain(6), drag=2.0, stop=StopRules(max_speed=1e-4, max_time=60))
    >>> run.settled, run.stopped_by
    (True, 'max_speed')
    """
    stop = StopRules() if stop is None else stop
    if not isinstance(stop, StopRules):
        raise ModelError(f"stop must be a StopRules, got {type(stop).__name__}")
    settings = options_from(DynamicsOptions, options, locals())
    warm_start = _renamed(warm_start, state)
    if progress is not None and not callable(progress):
        raise ModelError(f"progress must be callable, got {type(progress).__name__}")
    if not isinstance(model, Model):
        raise ModelError(f"model must be a Model, got {type(model).__name__}")
    model.validate()
    recorder = Recorder(record_every, record_times)
    scheme = make_integrator(model, options=settings)
    if warm_start is None:
        state = State.of(model.positions)
    else:
        state = check_state(warm_start, model, "warm_start")
    return run_steps(
        scheme,
        state,
        dt=settings.dt,
        stop=stop,
        kinetic_damping=settings.kinetic_damping,
        recorder=recorder,
        progress=progress,
    )


def _renamed(warm_start: Any, state: Any) -> Any:
    """``warm_start``, or ``state`` (its old name) with a deprecation warning."""
    if state is None:
        return warm_start
    if warm_start is not None:
        raise ModelError("warm_start and state are one setting: give warm_start only")
    warnings.warn(
        "simulate(state=...) is now simulate(warm_start=...)", DeprecationWarning, stacklevel=3
    )
    return state


def check_state(state: State | Simulation | FormState, model: Model, name: str = "state") -> State:
    """``state`` as a read-only State of ``model``'s shape, or :class:`ModelError`.

    A :class:`Simulation` gives its last state; a :class:`~funicular.results.FormState`
    with velocities and a time is one as well. Messages name the setting ``name``.
    """
    if isinstance(state, Simulation):
        state = state.state
    if isinstance(state, FormState) and state.velocities is not None and state.time is not None:
        state = State(state.positions, state.velocities, state.time)
    if not isinstance(state, State):
        raise ModelError(f"{name} must be a State or a Simulation, got {type(state).__name__}")
    x = np.asarray(state.positions, float)
    v = np.asarray(state.velocities, float)
    shape = (model.n_particles, 3)
    if x.shape != shape or v.shape != shape:
        raise ModelError(
            f"{name} must hold positions and velocities of shape {shape}, "
            f"got {x.shape} and {v.shape}"
        )
    bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
    if bad.any():
        i = int(np.argmax(bad))
        raise ModelError(f"{name}: particle {i} has a non-finite position or velocity")
    if not _validate.is_number(state.time) or not math.isfinite(float(state.time)):
        raise ModelError(f"{name}: time must be finite, got {state.time!r}")
    return State.of(x, v, float(state.time))
