"""Helpers shared by the sub-commands: option types, planned outputs, reports.

Option types are argparse ``type=`` callables that turn a command-line string
into a checked value or raise :class:`argparse.ArgumentTypeError` with a
message that reads after the flag (``--dt must be a finite number > 0, got
0.0``). :class:`Outputs` is how every command writes files: each output path
is checked before any work, and the files are written together at the end
(into a hidden folder beside their targets, then renamed into place), so a
command that fails or is interrupted leaves nothing behind.

One rule for output folders, in :func:`check_output_path`: a command writes
into folders that exist; it never creates missing parents (``run -o DIR``
creates ``DIR`` itself, but only inside an existing folder).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import shutil
import stat
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import FunicularError, ModelError
from ..io.atomic import not_writable, replace_all
from ..io.kinds import describe, kind_of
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
    "check_output_path",
    "option_value",
    "option_message",
    "Outputs",
    "OutputRefused",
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


def check_output_path(
    path: str | os.PathLike, *, suffixes: Sequence[str] | None = None, folder: bool = False
) -> Path:
    """Check that ``path`` can be written, before any work; return it as a Path.

    A file path must not be empty nor name a folder, must end in one of
    ``suffixes`` (when given) and lie in an existing folder. With ``folder``
    the path is a folder to write into: it must not be a file, and its parent
    must exist (the folder itself is created by :class:`Outputs`). Missing
    parent folders are never created: a typing error in a path should fail,
    not scatter folders. The user must be allowed to write an existing target
    and the folder it is written in, by its mode bits too
    (:func:`funicular.io.atomic.not_writable`: a ``chmod 444`` file is refused
    for the superuser as well). Raises :class:`argparse.ArgumentTypeError`
    with a message that reads after the option's name.
    """
    text = os.fspath(path)
    kind = "folder" if folder else "file"
    if not text.strip():
        raise PathRefused(f"must name a {kind}, got an empty string", "it is no name")
    target = Path(text)
    if folder:
        if target.exists() and not target.is_dir():
            raise PathRefused(f"must be a folder, but {text!r} is a file", "it is a file")
    else:
        if target.is_dir() or text.endswith(("/", os.sep)):
            raise PathRefused(f"must name a file, but {text!r} is a folder", "it is a folder")
        if suffixes and target.suffix.lower() not in suffixes:
            raise PathRefused(
                f"must end in {_or(suffixes)}, got {text!r}", f"it does not end in {_or(suffixes)}"
            )
    parent = target.parent
    if not parent.is_dir():
        why = "is a file" if parent.exists() else "does not exist"
        raise PathRefused(
            f"must be in an existing folder, but {str(parent)!r} {why} "
            f"(for {text!r}; funicular does not create folders)",
            f"its folder {why}",
        )
    why = not_writable(target)
    if why:
        raise PathRefused(f"must be a {kind} you can write, but {text!r} {why}", f"it {why}")
    if not (folder and target.is_dir()):  # an existing folder's own parent is not written
        why = not_writable(parent)
        if why:
            raise PathRefused(
                f"must be in a folder you can write, but {str(parent)!r} {why} (for {text!r})",
                f"its folder {why}",
            )
    return target


class PathRefused(argparse.ArgumentTypeError):
    """:func:`check_output_path`'s refusal: the message follows the option, ``reason`` the file."""

    def __init__(self, message: str, reason: str) -> None:
        super().__init__(message)
        self.reason = reason


def _or(suffixes: Sequence[str]) -> str:
    items = list(suffixes)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def output_file(*suffixes: str) -> Callable[[str], Path]:
    """An option type for a file to write, ending in one of ``suffixes`` (any when none).

    >>> output_file(".json")("")
    Traceback (most recent call last):
    funicular.commands._common.PathRefused: must name a file, got an empty string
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


class OutputRefused(ModelError):
    """An output the plan will not write; ``reason`` says why in words about the file.

    The message names the option (``-o 'm.json' is the same file as ...``);
    ``reason`` follows the file (``it is read-only (mode 0444)``), for callers
    that word the refusal themselves (the viewer's *Save to file*).
    """

    def __init__(self, message: str, reason: str | None = None) -> None:
        super().__init__(message)
        self.reason = message if reason is None else reason


class _Planned(NamedTuple):
    flag: str
    target: Path
    shown: str  # the path as given, as a Path writes it
    folder: bool
    kind: str | None  # what a file output writes
    files: dict[str, str | None]  # a folder output: the names it may write inside -> kind


def add_overwrite_option(p: argparse.ArgumentParser) -> None:
    """``--overwrite``: replace an existing output of another kind (every command that writes)."""
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing output file even when it is not of the kind this command "
        "writes (an input file or a read-only file is never replaced)",
    )


class Outputs:
    """The files one command writes: checked before any work, written together at the end.

    Name the command's inputs (:meth:`input`) and plan every output
    (:meth:`file`, :meth:`folder`) first: a path that cannot or may not be
    written is a :class:`ModelError` naming the option, before anything is
    computed. An output is refused when

    - it is one of the inputs: the same file by any name (compared by device
      and inode, so a symbolic or hard link, ``.`` / ``..`` and another letter
      case where the file system folds case all count); for a folder output,
      when a file the command writes inside is an input;
    - it exists and is not of the kind the output writes, or is a file
      funicular did not write (:func:`funicular.io.kinds.kind_of`), unless
      ``overwrite`` (``--overwrite``) is set; a file of the same kind (a
      result over the result of an earlier run) is replaced;
    - the user may not write it or its folder (mode bits: a read-only file
      is refused for the superuser too).

    Once the work is done, write the outputs inside :meth:`writing`, which
    hands out the staged path of each target. Staged files live in a hidden
    folder beside their target and are renamed into place (after the checks
    above are made again, and an fsync; :func:`funicular.io.atomic.replace_all`)
    only when the block ends without error; on any error or interruption the
    staged files are removed and no target is touched. All or nothing, so that
    a failed ``--gif`` never leaves the ``-o`` result behind. A replaced file
    keeps its permission bits.

    Examples
    --------
    >>> import json, tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> outputs = Outputs()
    >>> target = outputs.file(folder / "r.json", "-o", suffixes=(".json",), kind="result")
    >>> with outputs.writing() as staged:
    ...     _ = staged(target).write_text('{"format": "funicular-result"}')
    >>> [p.name for p in outputs.written], sorted(p.name for p in folder.iterdir())
    (['r.json'], ['r.json'])
    >>> again = Outputs()
    >>> again.input(folder / "r.json")
    >>> try:
    ...     again.file(folder / "." / "r.json", "-o", kind="result")
    ... except OutputRefused as exc:
    ...     print(exc.reason)
    it is the result file this reads
    """

    def __init__(self, *, overwrite: bool = False) -> None:
        self.overwrite = bool(overwrite)
        self._planned: dict[Path, _Planned] = {}  # resolved -> the plan of that output
        self._inputs: list[tuple[str, str, tuple[int, int]]] = []  # (what, as given, identity)
        self.written: list[Path] = []

    # ------------------------------------------------------------ planning
    def input(self, path: str | os.PathLike | None, what: str | None = None) -> None:
        """Name a file the command reads; ``what`` it is in a message (``drawing``).

        No output may then be that file. By default the file says what it is
        (``model file``, ``result file``: :func:`funicular.io.kinds.kind_of`),
        else it is an ``input file``. A path that names no file (an example's
        name, None) is passed over.
        """
        if path is None:
            return
        try:
            st = os.stat(path)
        except (OSError, ValueError):
            return
        if not stat.S_ISREG(st.st_mode):
            return
        if what is None:
            found = kind_of(path)
            what = describe(found).partition(" ")[2] if found else "input file"
        self._inputs.append((what, os.fspath(path), (st.st_dev, st.st_ino)))
        for planned in self._planned.values():  # inputs named after an output
            self._check(planned)

    def file(
        self,
        path: str | os.PathLike | None,
        flag: str,
        *,
        suffixes: Sequence[str] | None = None,
        kind: str | None = None,
    ) -> Path | None:
        """Plan the file ``path`` given by option ``flag``, of ``kind``; None passes through.

        ``kind`` (a key of :data:`funicular.io.kinds.KINDS`) is what the file
        will hold: an existing file of another kind is refused unless
        ``overwrite``. Without it only the other checks are made.
        """
        return self._plan(path, flag, suffixes=suffixes, folder=False, kind=kind, files=None)

    def folder(
        self,
        path: str | os.PathLike | None,
        flag: str,
        *,
        files: Mapping[str, str] | None = None,
    ) -> Path | None:
        """Plan the folder ``path`` to write files into (made at the end if missing).

        ``files`` maps the names the command may write inside to their kinds;
        each is checked as a file output would be. A name written that is not
        among them is checked when the files are renamed into place.
        """
        return self._plan(path, flag, suffixes=None, folder=True, kind=None, files=files or {})

    def _plan(self, path, flag, *, suffixes, folder, kind, files) -> Path | None:
        if path is None:
            return None
        try:
            target = check_output_path(
                path, suffixes=tuple(s.lower() for s in suffixes or ()) or None, folder=folder
            )
        except PathRefused as exc:
            raise OutputRefused(f"{flag} {exc}", exc.reason) from None
        key, identity = target.resolve(), _identity(target)
        for other in self._planned.values():
            same = identity is not None and _identity(other.target) == identity
            if same or other.target.resolve() == key:
                raise ModelError(f"{other.flag} and {flag} name the same file {os.fspath(path)!r}")
        planned = _Planned(flag, target, os.fspath(target), folder, kind, dict(files or {}))
        self._check(planned)
        self._planned[key] = planned
        return target

    def _check(self, planned: _Planned, names: Sequence[str] | None = None) -> None:
        """Refuse ``planned`` if it would replace an input, a file of another kind, a
        read-only file (a folder output: the files ``names``, default all it may write)."""
        if not planned.folder:
            self._check_file(planned, planned.target, planned.kind, None)
            return
        for name in planned.files if names is None else names:
            self._check_file(planned, planned.target / name, planned.files.get(name), name)

    def _check_file(
        self, planned: _Planned, path: Path, kind: str | None, inside: str | None
    ) -> None:
        flag, given = planned.flag, planned.shown

        def refuse(what: str, reason: str) -> None:  # what: a predicate of the file
            where = f"{given!r}" if inside is None else f"{given!r} holds {inside}, which"
            raise OutputRefused(f"{flag} {where} {what}", reason)

        identity = _identity(path)
        if identity is None:
            return  # a new file: its folder was checked when planned
        for what, name, known in self._inputs:
            if identity == known:
                where = "is the same file as" if inside is None else f"would write {inside} over"
                raise OutputRefused(
                    f"{flag} {given!r} {where} the {what} {name!r}: "
                    "an output never replaces an input",
                    f"it is the {what} this reads",
                )
        if path.is_dir():
            refuse("is a folder", "it is a folder")
        why = not_writable(path)
        if why:
            refuse(why, f"it {why}")
        if kind is None or self.overwrite:
            return
        found = kind_of(path)
        if found != kind:
            which = _funicular(found) if found else "a file funicular did not write"
            refuse(
                f"is {which}, not {describe(kind)}; --overwrite replaces it",
                f"it is {which}, not {describe(kind)}",
            )

    # ------------------------------------------------------------ writing
    @contextlib.contextmanager
    def writing(self) -> Iterator[Callable[[Path], Path]]:
        """A block whose ``staged(target)`` paths become the targets when it succeeds."""
        stages: dict[Path, Path] = {}  # resolved target or parent -> hidden staging folder

        def staged(target: Path) -> Path:
            key = Path(target).resolve()
            if key not in self._planned:
                raise ModelError(f"{os.fspath(target)!r} was not planned as an output")
            if self._planned[key].folder:  # a folder: stage its files together
                if key not in stages:
                    inside = key if key.is_dir() else key.parent
                    stages[key] = Path(tempfile.mkdtemp(prefix=f".{key.name}.", dir=inside))
                return stages[key]
            if key.parent not in stages:
                stages[key.parent] = Path(tempfile.mkdtemp(prefix=".funicular-", dir=key.parent))
            return stages[key.parent] / key.name

        try:
            yield staged
            self.written = self._commit(stages)
        finally:
            for folder in stages.values():
                shutil.rmtree(folder, ignore_errors=True)

    def _commit(self, stages: dict[Path, Path]) -> list[Path]:
        """Check every target again, then rename every staged file onto it, all or none."""
        moves: list[tuple[Path, Path]] = []
        for key, planned in self._planned.items():
            if planned.folder and key in stages:
                names = sorted(f.name for f in stages[key].iterdir())
                self._check(planned, names)
                moves += [(stages[key] / name, planned.target / name) for name in names]
            elif not planned.folder and key.parent in stages:
                source = stages[key.parent] / key.name
                if source.exists():
                    self._check(planned)
                    moves.append((source, planned.target))
        made = []
        for key, planned in self._planned.items():
            if planned.folder and key in stages and not key.exists():
                os.mkdir(planned.target)  # its parent exists: checked when planned
                made.append(planned.target)
        try:
            replace_all([source for source, _ in moves], [target for _, target in moves])
        except BaseException:
            for folder in made:  # empty again: every rename into it was undone
                with contextlib.suppress(OSError):
                    os.rmdir(folder)
            raise
        return [target for _, target in moves]


def _identity(path: Path) -> tuple[int, int] | None:
    """(device, inode) of the file ``path`` names, through links; None when there is none."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def _funicular(kind: str) -> str:
    """``a funicular model file``: a found kind, said to be funicular's."""
    _, _, rest = describe(kind).partition(" ")
    return f"a funicular {rest}"


# ---------------------------------------------------------------- models and reports


def load_target(target: str) -> tuple[Model, np.ndarray | None]:
    """An example name or a model / result file: (model, positions of a result or None)."""
    model, positions, _ = open_target(target)
    return model, positions


def add_solver_options(p: argparse.ArgumentParser) -> None:
    """``--tolerance``, ``--max-iterations``, ``--backend``, ``--start``, ``--tension-only``
    (solve, run)."""
    from ..linalg import BACKENDS
    from ..options import NewtonOptions
    from ..solvers.starts import STARTS

    default = NewtonOptions()
    p.add_argument(
        "--tolerance",
        type=positive_float,
        default=default.tolerance,
        help=f"relative residual (default {default.tolerance:g})",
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
    if getattr(result, "least_energy", False):
        lines.insert(
            3,
            "least energy: proved — no spring that resists compression is shorter than its "
            "rest length, where the energy is convex: no form has less energy",
        )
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
