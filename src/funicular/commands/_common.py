"""Helpers shared by the sub-commands."""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from ..errors import ModelError
from ..io.result import load_target as open_target
from ..model import Model

__all__ = ["load_target", "Progress", "format_summary", "solve_and_report"]


def load_target(target: str) -> tuple[Model, np.ndarray | None]:
    """An example name or a model / result file: (model, positions of a result or None)."""
    model, positions, _ = open_target(target)
    return model, positions


class Progress:
    """Iteration / residual display on a terminal (stderr), silent when piped.

    With ``lines`` every call prints a line of its own (iteration, relative
    residual, seconds since the start), terminal or not: a log of a long solve.
    """

    def __init__(self, label: str, stream=None, interval: float = 0.1, lines: bool = False) -> None:
        self.stream = stream or sys.stderr
        self.lines = lines
        self.enabled = lines or (self.stream.isatty() and not os.environ.get("FUNICULAR_QUIET"))
        self.label = label
        self.interval = interval
        self._last = 0.0
        self._shown = False
        self._started = time.perf_counter()

    def __call__(self, iteration: int, relative_residual: float) -> None:
        if not self.enabled:
            return
        if self.lines:
            seconds = time.perf_counter() - self._started
            self.stream.write(
                f"{self.label}: iteration {iteration:5d}  residual {relative_residual:9.3e}  "
                f"time {seconds:8.2f} s\n"
            )
            self.stream.flush()
            return
        now = time.monotonic()
        if now - self._last < self.interval:
            return
        self._last = now
        self._shown = True
        self.stream.write(
            f"\r{self.label}: iteration {iteration:5d}  residual {relative_residual:9.3e}"
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._shown and not self.lines:
            self.stream.write("\r" + " " * 60 + "\r")
            self.stream.flush()


def format_summary(model: Model, result) -> str:
    """A few lines an engineer reads first."""
    f = result.forces
    force_unit = model.units.get("force", "")
    reactions = result.reactions.sum(axis=0)
    weight = model.external_forces.sum(axis=0)
    lines = [
        f"{'converged' if result.converged else 'NOT converged'}: {result.reason}",
        f"iterations {result.iterations}, relative residual {result.relative_residual:.3e} "
        f"(largest out-of-balance force {result.residual:.3e} {force_unit}), "
        f"time {result.seconds:.3f} s [{result.backend}]",
        f"stability: {result.stability}",
        f"springs: {int((f > 0).sum())} tension, {int((f < 0).sum())} compression, "
        f"{int((f == 0).sum())} slack; max tension {f.max(initial=0.0):.6g} {force_unit}, "
        f"max compression {max(0.0, -f.min(initial=0.0)):.6g} {force_unit}",
        "reactions total ["
        + ", ".join(f"{v:.6g}" for v in reactions)
        + f"] {force_unit}"
        + " vs. applied loads ["
        + ", ".join(f"{v:.6g}" for v in weight)
        + "]",
    ]
    return "\n".join(lines)


def solve_and_report(model: Model, args):
    """Solve ``model`` with the command's options, print the report; return (model, result).

    Shared by ``solve`` and ``run``: ``--tension-only`` turns every spring into a
    cable first (and the report names those that went slack); the determinacy of
    the drawn network (states of self-stress, mechanisms, what will move) is
    printed before solving, the summary after.
    """
    from ..determinacy import determinacy_summary
    from ..solvers.static import solve

    if not (math.isfinite(args.tolerance) and args.tolerance > 0):
        raise ModelError(f"--tolerance must be a number > 0, got {args.tolerance}")
    if args.max_iterations < 1:
        raise ModelError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    tension_only = bool(getattr(args, "tension_only", False))
    if tension_only:
        from ..remedies import tension_only as make_cables

        model = make_cables(model)
    line, warning = determinacy_summary(model)
    # before solving: what the network is, and what will move (fall) until tension holds it
    print(f"as drawn, {line}" + (f"\n{warning}" if warning else ""), flush=True)
    progress = Progress("solving", lines=bool(getattr(args, "progress", False)))
    try:
        result = solve(
            model,
            tolerance=args.tolerance,
            max_iterations=args.max_iterations,
            backend=args.backend,
            progress=progress,
        )
    finally:
        progress.close()
    print(format_summary(model, result))
    if tension_only:
        slack = [int(i) for i in (result.forces == 0).nonzero()[0]]
        shown = ", ".join(str(i) for i in slack[:30]) + (" ..." if len(slack) > 30 else "")
        print(f"tension-only: {len(slack)} member(s) slack{': ' + shown if slack else ''}")
    return model, result
