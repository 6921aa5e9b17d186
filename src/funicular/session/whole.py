"""Session edits of the whole world: back to the start, a new model, a jump to equilibrium.

Each replaces what a world holds at once (:attr:`~funicular.session.edits.Edit.whole`):
undo brings the whole world before it back. :class:`SolveStatic` solves in a
helper thread that a stopping session interrupts.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from ..errors import FunicularError
from ..model import Model
from .edits import Change, Edit, World
from .items import frozen

__all__ = ["Interrupted", "ReplaceModel", "Reset", "SolveStatic"]

_INTERRUPTED = "solve_static: interrupted because the session is stopping"


class Interrupted(FunicularError):
    """An edit gave up because the session is stopping."""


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
    """The whole model replaced by ``model``, at rest in its positions.

    The time goes on, or with ``restart`` starts again from 0 (a new model). Edits
    sharing a ``token`` (the frames of one optimisation) supersede each other while
    they wait and are one undo step: undo brings the world before the first back.
    """

    model: Model
    token: Hashable | None = None
    restart: bool = False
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
        from ..solvers.convex import applies as convex_applies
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
                options = {**self.options, "progress": progress}
                if convex_applies(w.model) and not {"method", "options"} & set(options):
                    options["method"] = "auto"  # a tension-only net: the convex route
                outcome["result"] = solve(
                    w.model,
                    # a force-density model is linear: it takes no start
                    warm_start=None if w.model.is_force_density else np.array(w.positions),
                    **options,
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
