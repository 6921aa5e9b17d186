"""The output plan: what one command writes, checked before any work, written all or none.

Every command and the viewer's *Save to file* write through :class:`Outputs`. The plan
knows the command's inputs and refuses, before anything is computed, an output that is
one of them (the same file by device and inode: through symbolic and hard links, ``.``
and ``..``, or another letter case where the file system folds case), an existing file
of another kind than the one written or that funicular did not write (unless
``overwrite``), and a target the user may not write (by its mode bits too, so that a
``chmod 444`` file is refused for the superuser as well). A replaced file keeps its
permissions. The files are staged in hidden folders beside their targets and renamed
into place together (:func:`funicular.io.atomic.replace_all`) only when the work
succeeded.

One rule for output folders, in :func:`check_output_path`: a command writes into
folders that exist; it never creates missing parents (``run -o DIR`` creates ``DIR``
itself, but only inside an existing folder).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

from ..errors import ModelError
from .atomic import not_writable, replace_all
from .kinds import describe, kind_of

__all__ = ["OutputRefused", "Outputs", "PathRefused", "check_output_path"]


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
