"""Goals in the live viewer: the goal list every tab shares, and the optimiser thread.

:class:`GoalBoard` is the *Goals* folder without its widgets: goals made from a
selection (target height, pin, target force or length, equal forces or lengths,
reaction) or from the whole model (minimise load path, the tension-only
constraint), the parameters the optimiser may change with their bounds, and the
optimiser's settings. Each is one of :mod:`funicular.design`'s objects
(:class:`~funicular.design.TargetHeight`, :class:`~funicular.design.RestLength`
...), which the board builds and compiles as a Python user would. It reads and
writes the ``funicular-goals`` v1 contract
(:mod:`funicular.design.goals_file`), so the file *Download goals JSON* writes
runs as ``funicular optimize`` and *Open goals file* loads one. Every addition
is checked against the model at once; a refused one raises
:class:`~funicular.errors.ModelError` naming the item and changes nothing.

:class:`Optimiser` runs :func:`funicular.design.optimize` in a background
thread from the session's current form. The session's stepping is paused while
it runs; every few frames a second the form of the newest iteration replaces the
session's model (one undo step for the whole run, so *Undo* brings the form
before it back) and the listeners hear the goals' errors. *Stop* keeps the best
form so far. It belongs to the server, not to a tab: a tab that closes leaves
it running.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np

from .._validate import is_number
from ..analysis import particles_reactions, springs_forces, springs_lengths
from ..design.constraints import Constraint, ForceConstraint
from ..design.goals import (
    EqualForce,
    EqualLength,
    Goal,
    LoadPath,
    Quantities,
    TargetForce,
    TargetHeight,
    TargetLength,
    TargetPosition,
    TargetReaction,
)
from ..design.goals_file import (
    GOALS_FORMAT,
    GOALS_VERSION,
    METHODS,
    Design,
    constraint_type,
    design_from_dict,
    design_of,
    goal_type,
    parameter_type,
)
from ..design.parameters import (
    PARAMETER_KINDS,
    Parameter,
    SupportPosition,
    model_with,
    values_of,
)
from ..errors import FunicularError, ModelError
from ..model import Model
from .drawing import selected

__all__ = ["GoalBoard", "GoalRow", "Optimiser", "Progress"]

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class GoalRow:
    """One goal as the list shows it.

    Attributes
    ----------
    id : int
        Stable while the goal exists (re-weight and remove name it).
    label : str
        What it asks, in words.
    entry : dict
        Its ``funicular-goals`` entry.
    goal : Goal
        The goal object (not bound to a model).
    """

    id: int
    label: str
    entry: dict
    goal: Goal


def _number(value: Any, what: str, low: float | None = None) -> float:
    if isinstance(value, bool) or not is_number(value) or not math.isfinite(value):
        raise ModelError(f"{what} must be a finite number, got {value!r}")
    if low is not None and value < low:
        raise ModelError(f"{what} must be >= {low:g}, got {value!r}")
    return float(value)


def _indices(items: Any, what: str) -> list[int]:
    kind = "springs" if "spring" in what else "particles"
    out = selected(items, f"{what}: select one or more {kind} first")
    for i in out:
        if isinstance(i, bool) or not is_number(i) or i != int(i):
            raise ModelError(f"{what}: {i!r} is not an index")
    return [int(i) for i in out]


def quantities(model: Model, positions: np.ndarray) -> Quantities:
    """What goals read, at ``positions`` of ``model`` (not necessarily an equilibrium)."""
    x = np.asarray(positions, float)
    return Quantities(
        x, springs_forces(model, x), springs_lengths(model, x), particles_reactions(model, x)
    )


class GoalBoard:
    """The goals, parameters and optimiser settings of a design, shared by every tab.

    Parameters
    ----------
    tolerance : float
        A goal whose worst error (model units) is at most this is shown as met.

    Attributes
    ----------
    version : int
        Incremented by every change (a tab redraws when it moves).
    """

    def __init__(self, tolerance: float = 1e-3) -> None:
        self.tolerance = _number(tolerance, "tolerance", 0.0)
        self._lock = threading.RLock()
        self._ids = itertools.count(1)
        self._goals: list[GoalRow] = []
        self._parameters: list[tuple[dict, Parameter]] = []  # (entry, object)
        self._constraints: list[tuple[dict, Constraint]] = []
        self._optimizer: dict = {"max_iterations": 1000}  # the goals file's default
        self._listeners: list[Callable[[GoalBoard], Any]] = []
        self.version = 0

    # ------------------------------------------------------------------ read
    @property
    def goals(self) -> list[GoalRow]:
        with self._lock:
            return list(self._goals)

    @property
    def parameters(self) -> list[dict]:
        with self._lock:
            return [dict(p) for p, _ in self._parameters]

    @property
    def tension_only(self) -> bool:
        with self._lock:
            return any(_is_tension_only(c) for c, _ in self._constraints)

    def subscribe(self, callback: Callable[[GoalBoard], Any]) -> Callable[[], None]:
        """Call ``callback(board)`` after every change; returns the function that unsubscribes."""
        with self._lock:
            self._listeners.append(callback)

        def remove() -> None:
            with self._lock:
                if callback in self._listeners:
                    self._listeners.remove(callback)

        return remove

    def document(self) -> dict[str, Any]:
        """The design as a ``funicular-goals`` v1 document (what *Download goals JSON* writes)."""
        with self._lock:
            doc: dict[str, Any] = {"format": GOALS_FORMAT, "version": GOALS_VERSION}
            doc["parameters"] = [dict(p) for p, _ in self._parameters]
            doc["goals"] = [dict(g.entry) for g in self._goals]
            if self._constraints:
                doc["constraints"] = [dict(c) for c, _ in self._constraints]
            doc["optimizer"] = dict(self._optimizer)
            return doc

    def design(self, model: Model) -> Design:
        """The design compiled against ``model``; a ModelError says what no longer fits."""
        with self._lock:
            if not self._goals:
                raise ModelError("optimise: add a goal first")
            if not self._parameters:
                raise ModelError("optimise: choose what the optimiser may change first")
            return design_of(
                model,
                [row.goal for row in self._goals],
                [p for _, p in self._parameters],
                [c for _, c in self._constraints],
                options=self._optimizer,
                document=self.document(),
            )

    def errors(self, model: Model, positions: np.ndarray) -> list[tuple[GoalRow, float]]:
        """Each goal with its worst error at ``positions`` (NaN where it no longer fits)."""
        q = quantities(model, positions)
        out = []
        for row in self.goals:
            try:
                worst = row.goal.bind(model, row.id).worst(q)
            except (FunicularError, ValueError, IndexError):
                worst = math.nan
            out.append((row, worst))
        return out

    # ----------------------------------------------------- goals of a selection
    def target_height(
        self, model: Model, positions: np.ndarray, particles: Any, height: float | str = "here"
    ) -> GoalRow:
        """The particles at ``height`` (z), or where they are now with ``"here"``."""
        chosen = _indices(particles, "target height")
        if height == "here":
            z = np.asarray(positions, float)[self._particles(model, chosen, "target height"), 2]
            target = [[float(v)] for v in z]
            words = "where it is"
        else:
            h = _number(height, "target height")
            target = [[h] for _ in chosen]
            words = f"z = {h:g}"
        goal = TargetHeight(particles=chosen, target=target)
        return self._add(model, goal, f"height of {_list('particle', chosen)}: {words}")

    def pin(self, model: Model, positions: np.ndarray, particles: Any) -> GoalRow:
        """The particles stay where they are now (all three coordinates)."""
        chosen = _indices(particles, "pin position")
        x = np.asarray(positions, float)[self._particles(model, chosen, "pin position")]
        goal = TargetPosition(particles=chosen, target=x.tolist())
        return self._add(model, goal, f"pin {_list('particle', chosen)} where they are")

    def target_force(self, model: Model, springs: Any, force: float) -> GoalRow:
        """The axial force of each spring is ``force`` (+ tension)."""
        chosen = _indices(springs, "target force: springs")
        f = _number(force, "target force")
        goal = TargetForce(springs=chosen, target=f)
        return self._add(model, goal, f"force of {_list('spring', chosen)}: {f:g}")

    def target_length(self, model: Model, springs: Any, length: float) -> GoalRow:
        """The length of each spring is ``length``."""
        chosen = _indices(springs, "target length: springs")
        v = _number(length, "target length", 0.0)
        goal = TargetLength(springs=chosen, target=v)
        return self._add(model, goal, f"length of {_list('spring', chosen)}: {v:g}")

    def equal_forces(self, model: Model, springs: Any) -> GoalRow:
        """The springs carry one force (each its offset from their mean)."""
        chosen = _indices(springs, "equal forces: springs")
        goal = EqualForce(springs=chosen)
        return self._add(model, goal, f"equal forces in {_list('spring', chosen)}")

    def equal_lengths(self, model: Model, positions: np.ndarray, springs: Any) -> GoalRow:
        """The springs reach one length, whichever it is (each its offset from their mean)."""
        chosen = _indices(springs, "equal lengths: springs")
        if len(chosen) < 2:
            raise ModelError("equal lengths: select two or more springs")
        self._springs(model, chosen, "equal lengths")
        goal = EqualLength(springs=chosen)
        return self._add(model, goal, f"equal lengths in {_list('spring', chosen)}")

    def reaction(self, model: Model, particles: Any, value: float, axes: str = "z") -> GoalRow:
        """The supports' reaction along ``axes`` is ``value`` (each axis)."""
        chosen = _indices(particles, "reaction")
        v = _number(value, "reaction")
        if not isinstance(axes, str) or not axes or set(axes) - set("xyz"):
            raise ModelError(f"reaction: axes must be letters among 'xyz', got {axes!r}")
        goal = TargetReaction(particles=chosen, axes=axes, target=v)
        return self._add(model, goal, f"reaction {axes} at {_list('particle', chosen)}: {v:g}")

    # ------------------------------------------------------- whole model
    def minimise_load_path(self, model: Model, weight: float = 1e-3) -> GoalRow:
        """Add weight × Σ |N| l over every spring to the loss."""
        w = _number(weight, "load path: weight", 0.0)
        return self._add(model, LoadPath(weight=w), "minimise the load path")

    def set_tension_only(self, on: bool) -> None:
        """With ``on``, every spring's force must end >= 0 (a constraint: SLSQP runs)."""
        if not isinstance(on, bool):
            raise ModelError(f"tension only: give true or false, got {on!r}")
        tension = ForceConstraint(springs="all", min=0.0)
        with self._lock:
            kept = [c for c in self._constraints if not _is_tension_only(c[0])]
            self._constraints = kept + ([(tension.entry(), tension)] if on else [])
        self._changed()

    # -------------------------------------------------------------- edit
    def reweight(self, goal: int, weight: float) -> None:
        """Give goal ``goal`` (its id) the weight ``weight`` (>= 0)."""
        w = _number(weight, f"goal {goal}: weight", 0.0)
        with self._lock:
            i = self._find(goal)
            row = self._goals[i]
            goal = replace(row.goal, weight=w)
            self._goals[i] = GoalRow(row.id, row.label, {**row.entry, "weight": w}, goal)
        self._changed()

    def remove(self, goal: int) -> None:
        """Remove goal ``goal`` (its id)."""
        with self._lock:
            del self._goals[self._find(goal)]
        self._changed()

    def clear(self) -> None:
        """Remove every goal and the tension-only constraint (parameters stay)."""
        with self._lock:
            self._goals, self._constraints = [], []
        self._changed()

    def set_parameter(
        self,
        model: Model,
        kind: str,
        selection: Any = "all",
        *,
        low: float | None = None,
        high: float | None = None,
        axes: str = "z",
    ) -> dict:
        """Let the optimiser change ``kind`` values of ``selection`` within [low, high].

        ``kind``: rest_length, stiffness, force_density (springs; ``selection``
        "all" or indices), support (the restrained ``axes`` of supports: "all" takes
        every support restrained there) or load (``axes`` of particles; "all" takes
        the free ones). Replaces an earlier entry of the same kind.
        """
        if kind not in PARAMETER_KINDS:
            raise ModelError(
                f"parameter: unknown kind {kind!r}; expected one of "
                + ", ".join(repr(k) for k in PARAMETER_KINDS)
            )
        cls = parameter_type(kind)
        spring_kind = cls.rank == 1  # a value per spring, not per particle axis
        key = "springs" if spring_kind else "particles"
        given: dict[str, Any] = {}
        if selection == "all":
            if cls is SupportPosition:
                a = [_AXES.get(c, -1) for c in axes] if isinstance(axes, str) else []
                held = model.fixed[:, [x for x in a if x >= 0]].all(axis=1) if a else None
                chosen = [] if held is None else np.flatnonzero(held).tolist()
                if not chosen and held is not None:
                    raise ModelError(f"parameter (support): no support is restrained along {axes}")
                given[key] = chosen
            else:
                given[key] = "all" if spring_kind else "free"
        else:
            given[key] = _indices(selection, f"parameter ({kind})")
        if not spring_kind:
            given["axes"] = axes
        for name, v in (("min", low), ("max", high)):
            if v is not None:
                given[name] = _number(v, f"parameter ({kind}): {name}")
        parameter = cls(**given)
        entry = parameter.entry()
        with self._lock:
            kept = [p for p in self._parameters if p[0]["kind"] != kind]
        parameter.bind(model, len(kept) + 1)  # refuse what does not fit, changing nothing
        with self._lock:
            self._parameters = kept + [(entry, parameter)]
        self._changed()
        return dict(entry)

    def clear_parameter(self, kind: str) -> None:
        """The optimiser no longer changes ``kind`` values."""
        with self._lock:
            self._parameters = [p for p in self._parameters if p[0]["kind"] != kind]
        self._changed()

    def set_optimizer(self, method: str | None = None, max_iterations: int | None = None) -> None:
        """Choose the SciPy method (None: the default) and the iteration budget."""
        options = dict(self._optimizer)
        if method is not None:
            if method not in METHODS:
                raise ModelError(
                    f"optimiser: unknown method {method!r}; expected one of "
                    + ", ".join(repr(m) for m in METHODS)
                )
            options["method"] = method
        else:
            options.pop("method", None)
        if max_iterations is not None:
            n = _number(max_iterations, "optimiser: max iterations", 1)
            if n != int(n):
                raise ModelError(
                    f"optimiser: max iterations must be an integer, got {max_iterations!r}"
                )
            options["max_iterations"] = int(n)
        with self._lock:
            self._optimizer = options
        self._changed()

    def load(self, doc: Any, model: Model) -> None:
        """Replace the whole design by a ``funicular-goals`` document (*Open goals file*).

        The document is compiled against ``model`` first: a bad one changes nothing.
        """
        design_from_dict(doc, model)  # raises ModelError naming the item
        rows = [
            GoalRow(next(self._ids), _label_of(g), dict(g), goal_type(g["kind"]).spec(g))
            for g in doc["goals"]
        ]
        parameters = [(dict(p), parameter_type(p["kind"]).spec(p)) for p in doc["parameters"]]
        constraints = [
            (dict(c), constraint_type(c["kind"]).spec(c)) for c in doc.get("constraints", [])
        ]
        with self._lock:
            self._goals = rows
            self._parameters = parameters
            self._constraints = constraints
            self._optimizer = dict(doc.get("optimizer", {}))
        self._changed()

    # ------------------------------------------------------------ inside
    def _add(self, model: Model, goal: Goal, label: str) -> GoalRow:
        goal.bind(model, len(self._goals) + 1)  # refuse what does not fit, changing nothing
        with self._lock:
            row = GoalRow(next(self._ids), label, goal.entry(), goal)
            self._goals.append(row)
        self._changed()
        return row

    def _find(self, goal: Any) -> int:
        for i, row in enumerate(self._goals):
            if row.id == goal:
                return i
        raise ModelError(f"goal {goal!r} does not exist")

    @staticmethod
    def _particles(model: Model, chosen: list[int], what: str) -> list[int]:
        n = model.n_particles
        for i in chosen:
            if not 0 <= i < n:
                raise ModelError(
                    f"{what}: particle {i} does not exist (the model has {n} particles)"
                )
        return chosen

    @staticmethod
    def _springs(model: Model, chosen: list[int], what: str) -> list[int]:
        m = model.n_springs
        for s in chosen:
            if not 0 <= s < m:
                raise ModelError(f"{what}: spring {s} does not exist (the model has {m} springs)")
        return chosen

    def _changed(self) -> None:
        with self._lock:
            self.version += 1
            listeners = list(self._listeners)
        for callback in listeners:
            callback(self)


def _is_tension_only(c: dict) -> bool:
    return (
        c.get("kind") == "force"
        and c.get("springs") == "all"
        and c.get("min") == 0.0
        and "max" not in c
    )


def _list(what: str, items: list[int]) -> str:
    shown = ", ".join(str(i) for i in items[:6]) + (", …" if len(items) > 6 else "")
    return f"{what}{'s' if len(items) > 1 else ''} {shown}"


def _label_of(entry: dict) -> str:
    """How the list names a goal read from a file."""
    kind = entry.get("kind")
    items = entry.get("particles", entry.get("springs", entry.get("group", "")))
    if isinstance(items, str):
        shown = items
    elif isinstance(items, dict):
        shown = f"group {items.get('group')!r}"
    else:
        shown = _list("", list(items)).strip()
    if kind == "load_path":
        return "minimise the load path"
    return f"{str(kind).replace('_', ' ')} of {shown}".strip()


class Progress(NamedTuple):
    """What the optimiser has reached, as the page shows it.

    Attributes
    ----------
    iteration : int
    loss : float
    worst : float
        The largest goal error (model units).
    seconds : float
    running : bool
    reason : str
        Why it stopped ("" while it runs).
    """

    iteration: int
    loss: float
    worst: float
    seconds: float
    running: bool
    reason: str = ""


class Optimiser:
    """Run :func:`funicular.design.optimize` on a session's current form, in the background.

    Parameters
    ----------
    session : Session or callable
        The session, or a function returning the one to optimise when a run starts
        (a viewer opens a new session per model).
    board : GoalBoard
    rate : float
        Most forms per second written into the session while it runs (default 5).

    Attributes
    ----------
    session : Session or None
        The session of the current (or last) run.
    progress : Progress or None
    result : Optimization or None
        What the last finished run returned.
    error : str or None
        Why the last run failed (its form was undone then).
    frames : int
        Forms the last run wrote into the session.
    """

    def __init__(self, session: Any, board: GoalBoard, rate: float = 5.0) -> None:
        self._session = session
        self.session = None if callable(session) else session
        self.board = board
        self.rate = _number(rate, "rate", 1e-3)
        self.progress: Progress | None = None
        self.result: Any = None
        self.error: str | None = None
        self.frames = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._listeners: list[Callable[[Progress], Any]] = []
        self._lock = threading.Lock()

    @property
    def running(self) -> bool:
        """True while an optimisation thread is alive."""
        t = self._thread
        return t is not None and t.is_alive()

    @property
    def stop_requested(self) -> bool:
        """True once :meth:`stop` was called for the current run."""
        return self._stop.is_set()

    def subscribe(self, callback: Callable[[Progress], Any]) -> None:
        """Call ``callback(progress)`` at every published frame and when the run ends.

        Callbacks run in the optimiser's thread, between its iterations."""
        self._listeners.append(callback)

    def start(self) -> None:
        """Start optimising from the session's current form.

        Raises ModelError (nothing started) when one runs already or the goals do
        not fit the model.
        """
        with self._lock:
            if self.running:
                raise ModelError("optimise: an optimisation is running; stop it first")
            session = self._session() if callable(self._session) else self._session
            session.flush()
            model = session.model.replace(
                validate=False, positions=np.array(session.state.positions, float)
            )
            design = self.board.design(model)
            warm = self._warm_start(session, model, design)
            self.session = session
            self._stop.clear()
            self.result, self.error, self.frames = None, None, 0
            self.progress = Progress(0, math.nan, math.nan, 0.0, True)
            was_running = session.running and not session.paused
            if was_running:
                session.pause()  # no physics while the optimiser owns the form
            self._thread = threading.Thread(
                target=self._work,
                args=(session, model, design, was_running, warm),
                name="funicular-optimise",
                daemon=True,
            )
            self._thread.start()

    def stop(self, timeout: float = 30.0) -> Any:
        """Stop (the best form so far stays); return the Optimization once it has ended."""
        self._stop.set()
        self.wait(timeout)
        return self.result

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the run to end; True if it has."""
        t = self._thread
        if t is not None:
            t.join(timeout)
        return not self.running

    def _warm_start(self, session: Any, model: Model, design: Design) -> Any:
        """The last run's result, where this run goes on from it: same session, same
        parameter values, supports and loads. Its scales and its equilibrium carry
        over, so that the first loss of *Optimise again* is the last one shown."""
        last = self.result
        if last is None or session is not self.session or last.design is None:
            return None
        p = design.parameters.initial(model)
        if p.shape != last.parameters.shape or not np.allclose(
            p, last.parameters, rtol=1e-12, atol=0.0
        ):
            return None
        before = last.model
        same = (
            model.n_particles == before.n_particles
            and np.array_equal(model.fixed, before.fixed)
            and np.array_equal(model.positions[model.fixed], before.positions[before.fixed])
            and np.array_equal(model.external_forces, before.external_forces)
        )
        return last if same else None

    # ------------------------------------------------------------ thread
    def _work(
        self, session: Any, model: Model, design: Design, was_running: bool, warm: Any = None
    ) -> None:
        from ..design import optimize

        token = ("optimise", id(self), time.monotonic())
        base = values_of(model)
        last = [-math.inf]

        def publish(p: np.ndarray, positions: np.ndarray) -> None:
            values = design.parameters.written(model, design.parameters.apply(base, p))
            session.replace_model(model_with(model, values, positions), token=token)
            if not session.running or session.paused:
                session.flush()
            self.frames += 1

        def callback(step: Any) -> None:
            now = time.monotonic()
            if now - last[0] < 1.0 / self.rate:
                return
            last[0] = now
            publish(step.parameters, step.positions)
            self._tell(Progress(step.iteration, step.loss, step.worst, step.seconds, True))

        try:
            result = optimize(model, design, callback=callback, stop=self._stop, warm_start=warm)
            publish(result.parameters, result.model.positions)
            self.result = result
            lines = zip(result.goals, design.goals, strict=True)
            worst = max((line["worst"] for line, g in lines if g.measures_error), default=0.0)
            done = Progress(
                result.iterations, result.loss, worst, result.seconds, False, result.reason
            )
        except Exception as exc:  # shown in the page; the form before the run comes back
            self.error = f"optimise: {exc}"
            if self.frames:
                session.undo()
                if not session.running or session.paused:
                    session.flush()
            p = self.progress
            done = Progress(p.iteration if p else 0, math.nan, math.nan, 0.0, False, self.error)
        finally:
            if was_running:
                session.resume()
        self._tell(done)

    def _tell(self, progress: Progress) -> None:
        self.progress = progress
        for callback in list(self._listeners):
            try:
                callback(progress)
            except Exception as exc:  # a listener that fails must not end the run
                self.error = f"optimise: a listener failed: {type(exc).__name__}: {exc}"
