"""What a session shows: immutable frames and the callbacks that receive them.

The stepping thread publishes a :class:`Moment` (state, step report, model,
counters) by one assignment after every step and every batch of edits; a
:class:`Frame` is computed from one moment only, so a reader in any thread
always sees a state and a model of the same topology.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ..analysis import springs_forces
from ..model import Model
from ..solvers.dynamics import StepInfo
from ..state import State

__all__ = ["Frame", "Moment", "Subscription", "Subscribers", "frame_of"]


class Frame(NamedTuple):
    """What subscribers receive: one consistent snapshot.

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
        Axial spring forces (+ tension) of ``model`` at ``state``.
    settled : bool
        Relative residual and largest speed (over the model's extent per
        second) both below the session's ``settle_tolerance``.
    model_version : int
        Number of edits applied so far.
    model : Model
        The model ``state`` belongs to (read-only; a session always gives it,
        a frame built by hand may leave it None).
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
    model: Model | None = None


class Moment(NamedTuple):
    """What the stepping thread publishes at once: a state and everything it belongs to."""

    state: State
    info: StepInfo
    model: Model
    step: int
    model_version: int


def frame_of(moment: Moment, settle_tolerance: float) -> Frame:
    """The :class:`Frame` of ``moment`` (forces computed from its own model and state)."""
    state, info, model = moment.state, moment.info, moment.model
    positions = np.asarray(state.positions)
    forces = springs_forces(model, positions) if model.n_springs else np.zeros(0)
    extent = _extent(positions)
    tol = settle_tolerance
    return Frame(
        state=state,
        time=state.time,
        step=moment.step,
        kinetic_energy=info.kinetic_energy,
        relative_residual=info.relative_residual,
        max_speed=info.max_speed,
        forces=forces,
        settled=bool(info.relative_residual <= tol and info.max_speed <= tol * max(extent, 1e-300)),
        model_version=moment.model_version,
        model=model,
    )


class Subscription:
    """A frame callback of a session; :meth:`remove` ends it.

    A callback that raises is removed; the exception is kept in ``error``.
    """

    def __init__(self, owner: Subscribers, callback: Callable[[Frame], Any], rate: float) -> None:
        self._owner = owner
        self.callback = callback
        self.rate = rate
        self.error: BaseException | None = None
        self.active = True
        self._last = -math.inf

    def remove(self) -> None:
        """Stop receiving frames."""
        self.active = False
        self._owner.discard(self)

    def _due(self, now: float, force: bool) -> bool:
        return self.active and (force or now - self._last >= 1.0 / self.rate)


class Subscribers:
    """The callbacks of a session, each called at most at its rate.

    Parameters
    ----------
    errors : list of str
        Where a failing callback is reported.
    """

    def __init__(self, errors: list[str]) -> None:
        self._errors = errors
        self._lock = threading.Lock()
        self._subscriptions: tuple[Subscription, ...] = ()

    def add(self, callback: Callable[[Frame], Any], rate: float) -> Subscription:
        sub = Subscription(self, callback, rate)
        with self._lock:
            self._subscriptions = (*self._subscriptions, sub)
        return sub

    def discard(self, sub: Subscription) -> None:
        with self._lock:
            self._subscriptions = tuple(s for s in self._subscriptions if s is not sub)

    def publish(self, frame: Callable[[], Frame], force: bool = False) -> None:
        """Call every callback that is due with ``frame()`` (made once, only if one is due)."""
        subs = self._subscriptions
        if not subs:
            return
        now = time.monotonic()
        due = [s for s in subs if s._due(now, force)]
        if not due:
            return
        made = frame()
        for sub in due:
            sub._last = now
            try:
                sub.callback(made)
            except Exception as exc:  # a broken viewer must not stop the simulation
                sub.error = exc
                sub.remove()
                self._errors.append(f"a frame callback raised {type(exc).__name__}: {exc}; removed")


def _extent(positions: np.ndarray) -> float:
    """Largest side of the bounding box of ``positions`` (n, 3); 0 for none.

    Column by column: a reduction over the rows of an (n, 3) array is ten times slower.
    """
    if not len(positions):
        return 0.0
    return max(float(positions[:, k].max() - positions[:, k].min()) for k in range(3))
