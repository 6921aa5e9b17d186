"""Helpers shared by the sub-commands: option types, planned outputs, reports.

Option types are argparse ``type=`` callables that turn a command-line string
into a checked value or raise :class:`argparse.ArgumentTypeError` with a
message that reads after the flag (``--dt must be a finite number > 0, got
0.0``). Every command writes its files through the output plan,
:class:`funicular.io.outputs.Outputs`: each output is checked before any work
and the files are written together at the end, so a command that fails or is
interrupted leaves nothing behind.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import FunicularError, ModelError, quote
from ..io.outputs import check_output_path
from ..io.result import load_target as open_target
from ..model import Model

__all__ = [
    "load_target",
    "Progress",
    "format_summary",
    "solve_and_report",
    "add_solver_options",
    "positive_float",
    "nonnegative_float",
    "positive_int",
    "output_file",
    "output_folder",
    "option_value",
    "option_message",
    "add_overwrite_option",
]

#: The suffixes matplotlib figures are written with by the commands.
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


# ---------------------------------------------------------------- option types


def _number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None


def positive_float(text: str) -> float:
    """A finite number > 0 (tolerances, time steps, limits).

    >>> positive_float("1e-9")
    1e-09
    """
    value = _number(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {value}")
    return value


def nonnegative_float(text: str) -> float:
    """A finite number >= 0 (damping, drag)."""
    value = _number(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {value}")
    return value


def positive_int(text: str) -> int:
    """A whole number >= 1 (iteration and step bounds); ``1e3`` is accepted as 1000.

    >>> positive_int("1e3")
    1000
    """
    value = _number(text)
    if not (math.isfinite(value) and value.is_integer() and value >= 1):
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text}")
    return int(value)


def output_file(*suffixes: str) -> Callable[[str], Path]:
    """An option type for a file to write, ending in one of ``suffixes`` (any when none).

    >>> output_file(".json")("")
    Traceback (most recent call last):
    funicular.io.outputs.PathRefused: must name a file, got an empty string
    """
    allowed = tuple(s.lower() for s in suffixes) or None

    def checked(text: str) -> Path:
        return check_output_path(text, suffixes=allowed)

    checked.__name__ = "output file"
    return checked


def output_folder(text: str) -> Path:
    """An option type for a folder to write into (created if its parent exists)."""
    return check_output_path(text, folder=True)


def option_message(exc: argparse.ArgumentError) -> str:
    """``--dt must be a finite number > 0, got 0.0``: an option error, worded after its flag.

    The option types above word their messages to follow the flag (``must
    ...``); argparse's own messages (an unknown choice, a missing value) follow
    a colon.
    """
    name, message = exc.argument_name, exc.message
    if not name:
        return message
    return f"{name} {message}" if message.startswith("must ") else f"{name}: {message}"


def option_value(flag: str, text: str, kind: Callable[[str], object]) -> object:
    """``kind(text)`` for options parsed by hand, with the error as :class:`ModelError`."""
    try:
        return kind(text)
    except argparse.ArgumentTypeError as exc:
        raise ModelError(f"{flag} {exc}") from None


# ---------------------------------------------------------------- planned outputs
def add_overwrite_option(p: argparse.ArgumentParser) -> None:
    """``--overwrite``: replace an existing output of another kind (every command that writes)."""
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing output file even when it is not of the kind this command "
        "writes (an input file or a read-only file is never replaced)",
    )


# ---------------------------------------------------------------- models and reports


def load_target(target: str) -> tuple[Model, np.ndarray | None]:
    """An example name or a model / result file: (model, positions of a result or None)."""
    model, positions, _ = open_target(target)
    return model, positions


def bounded_tolerance(
    meaning: str = "a relative residual above that is not an equilibrium",
) -> Callable[[str], float]:
    """An option type for a tolerance: a finite number > 0, at most 1e-2.

    ``meaning`` says, in the refusal, why a larger one means nothing.

    >>> bounded_tolerance()("1e308")
    Traceback (most recent call last):
    argparse.ArgumentTypeError: must be at most 0.01 (a relative residual above that is not an equilibrium), got 1e+308
    """  # noqa: E501
    from ..options import MAX_TOLERANCE, tolerance_bound_message

    def checked(text: str) -> float:
        value = positive_float(text)
        if value > MAX_TOLERANCE:
            raise argparse.ArgumentTypeError(tolerance_bound_message(value, meaning))
        return value

    checked.__name__ = "tolerance"
    return checked


def add_solver_options(p: argparse.ArgumentParser) -> None:
    """``--tolerance``, ``--max-iterations``, ``--backend``, ``--start``, ``--tension-only``
    (solve, run)."""
    from ..linalg import BACKENDS
    from ..options import NewtonOptions
    from ..solvers.starts import STARTS

    default = NewtonOptions()
    p.add_argument(
        "--tolerance",
        type=bounded_tolerance(),
        default=default.tolerance,
        help=f"relative residual, at most 1e-2 (default {default.tolerance:g})",
    )
    p.add_argument(
        "--max-iterations",
        type=positive_int,
        default=default.max_iterations,
        help=f"iteration bound (default {default.max_iterations})",
    )
    p.add_argument("--backend", choices=BACKENDS, help="sparse solver back end")
    p.add_argument(
        "--start",
        choices=STARTS,
        default=default.start,
        help="start from the drawn form (default) or from the drawn plan with the network's "
        "force-density sag (faster for soft nets; may end in another equilibrium where a "
        "net has several, and the report says when the answer is provably the lowest)",
    )
    p.add_argument(
        "--tension-only",
        action="store_true",
        help="every spring a cable (slack in compression); report which went slack",
    )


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


def _beyond_lines(model: Model, x: np.ndarray, units: dict) -> list[str]:
    """One line per kind of element beyond the spring table (rigid links have their own):
    how many, and the largest of what each reports (its ``reports`` attribute: ``"force"``
    unless a kind says ``"moment"``, as rods, hinges and joints do), in the model's units."""
    from ..elements import element_sets, general_sets

    found: dict[tuple[str, str], list[np.ndarray]] = {}
    for s in general_sets(element_sets(model)):
        if not getattr(s, "constraint", False):
            what = getattr(s, "reports", "force")  # what its member_forces are
            with np.errstate(invalid="ignore", divide="ignore"):
                found.setdefault((s.kind, what), []).append(np.asarray(s.member_forces(x), float))
    moment = "·".join(u for u in (units.get("force", ""), units.get("length", "")) if u)
    out = []
    for (kind, what), parts in found.items():
        values = np.abs(np.concatenate(parts))
        unit = moment if what == "moment" else units.get("force", "")
        out.append(
            f"{kind} elements: {len(values)}; largest {what} "
            f"{np.nanmax(values, initial=0.0):.6g} {unit}".rstrip()
        )
    return out


def format_summary(model: Model, result) -> str:
    """A few lines an engineer reads first."""
    from ..solvers.static import within_bound

    result = within_bound(result)  # no claim of equilibrium for a residual above the bound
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
    links = getattr(getattr(result, "report", None), "link_forces", ())
    if links:  # rigid links: their forces are the multipliers of the constrained solve
        n = np.asarray(links, float)
        lines.insert(
            -1,
            f"rigid links: {len(n)}; max tension {n.max(initial=0.0):.6g} {force_unit}, "
            f"max compression {max(0.0, -n.min(initial=0.0)):.6g} {force_unit}; lengths "
            f"held to {result.report.link_error:.1e} relative",
        )
    lines[-1:-1] = _beyond_lines(model, result.positions, model.units)
    if getattr(result, "least_energy", False):
        lines.insert(
            3,
            "least energy: proved — no spring that resists compression is shorter than its "
            "rest length, where the energy is convex: no form has less energy",
        )
    certificate = getattr(getattr(result, "report", None), "certificate", "")
    if certificate and not getattr(result, "least_energy", False):
        lines.insert(3, certificate)
    return "\n".join(lines)


def solve_and_report(model: Model, args):
    """Solve ``model`` with the command's options, print the report; return (model, result).

    Shared by ``solve`` and ``run``: ``--tension-only`` turns every spring into a
    cable first (and the report names those that went slack); the determinacy of
    the drawn network (states of self-stress, mechanisms, what will move) is
    printed before solving, the summary after. The options were checked by
    their types (:func:`add_solver_options`).
    """
    from ..options import NewtonOptions
    from ..solvers.static import solve
    from ..statics.determinacy import determinacy_summary

    tension_only = bool(getattr(args, "tension_only", False))
    if tension_only:
        from ..statics.remedies import tension_only as make_cables

        model = make_cables(model)
    line, warning = determinacy_summary(model)
    # before solving: what the network is, and what will move (fall) until tension holds it
    print(f"as drawn, {line}" + (f"\n{warning}" if warning else ""), flush=True)
    progress = Progress("solving", lines=bool(getattr(args, "progress", False)))
    try:
        options = NewtonOptions(
            tolerance=args.tolerance,
            max_iterations=args.max_iterations,
            backend=args.backend,
            start=getattr(args, "start", NewtonOptions.start),
            method=getattr(args, "method", NewtonOptions.method),
        )
        result = solve(model, options=options, progress=progress)
    finally:
        progress.close()
    print(format_summary(model, result))
    if tension_only:
        slack = [int(i) for i in (result.forces == 0).nonzero()[0]]
        shown = ", ".join(str(i) for i in slack[:30]) + (" ..." if len(slack) > 30 else "")
        print(f"tension-only: {len(slack)} member(s) slack{': ' + shown if slack else ''}")
    return model, result


def format_option(exc: FunicularError) -> FunicularError:
    """A library error that names the ``fmt`` parameter, reworded for ``--format``.

    >>> str(format_option(ModelError("cannot import 'x': give fmt obj, dxf or compas")))
    "cannot import 'x': give --format obj, dxf or compas"
    """
    return type(exc)(str(exc).replace("give fmt", "give --format"))


def add_datum_option(p: argparse.ArgumentParser, *, standing_flag: bool = False) -> None:
    """``--datum Z``: the height of the plane a standing form is mirrored about (the
    ground it stands on; default: the highest support's level)."""
    p.add_argument(
        "--datum",
        type=_finite_height,
        metavar="Z",
        help="the height of the horizontal plane the standing form is mirrored about "
        "(its ground; supports on it stay where they are; default: the highest support's)"
        + (" (with --standing)" if standing_flag else ""),
    )


def _finite_height(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {quote(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {quote(text)}")
    return value
