"""Atomic writes: a file appears whole or not at all; a set of files all or none.

Every output of funicular goes through :func:`atomic_paths`: each target gets
a hidden temporary file beside it (same folder, so the final rename is atomic);
the writer fills the temporaries; only when the writer finished are they
flushed to disk (``fsync``) and renamed onto their targets, and the folder is
synced so that the renames survive a crash. Before any temporary is made,
every target is checked (its folder exists, it is not a folder itself, and the
user may write it: :func:`not_writable`), so a multi-file output never stops
half-way on a target that cannot be written; if a rename still fails, the
targets already renamed are put back as they were. A file that is replaced
keeps its permission bits (a rename would otherwise put a new file's in their
place, and go around a read-only one).

The commands plan their outputs in :class:`funicular.io.outputs.Outputs`,
which decides what may be replaced and commits through :func:`replace_all`.

On any exception, ``KeyboardInterrupt`` and ``SystemExit`` included, the
temporaries are removed. A process killed by a signal runs no ``finally``
block: its signal handler calls :func:`remove_temporaries`, which removes
every temporary file still in flight in this process (a registry kept here).

>>> import os, tempfile
>>> target = os.path.join(tempfile.mkdtemp(), "out.txt")
>>> with atomic_output(target) as tmp:
...     _ = open(tmp, "w").write("done")
>>> open(target).read()
'done'
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import ModelError

__all__ = [
    "atomic_output",
    "atomic_paths",
    "check_targets",
    "json_lines",
    "keep_mode",
    "not_writable",
    "remove_temporaries",
    "replace_all",
    "temporaries",
    "write_json_atomic",
    "write_text_atomic",
]

_UMASK = os.umask(0)  # read once (setting it is process-wide), then put back
os.umask(_UMASK)

_IN_FLIGHT: set[Path] = set()
_LOCK = threading.Lock()


def temporaries() -> list[Path]:
    """The temporary files this process is writing now (what an interruption would leave)."""
    with _LOCK:
        return sorted(_IN_FLIGHT)


def remove_temporaries() -> list[Path]:
    """Remove every temporary file still being written; return those removed.

    For a signal handler (SIGTERM, SIGHUP): safe to call at any moment, from any
    thread, more than once.
    """
    with _LOCK:
        pending = list(_IN_FLIGHT)
        _IN_FLIGHT.clear()
    removed = []
    for tmp in pending:
        with contextlib.suppress(OSError):
            tmp.unlink()
            removed.append(tmp)
    return removed


def write_json_atomic(path: str | os.PathLike, document: Any, *, indent: int | None = 1) -> None:
    """Write ``document`` as JSON to ``path`` through a temporary file and a rename.

    An error while writing never leaves half a file behind. ``indent`` only switches the
    layout: set (the default) it is :func:`json_lines`' (the number is not a width),
    ``None`` or 0 writes one line.
    """
    text = json_lines(document) if indent else json.dumps(document, allow_nan=False)
    write_text_atomic(path, text + "\n")


def json_lines(document: Any) -> str:
    """``document`` as JSON with every entry of a list of objects or lists on a line of its own.

    Objects are spread one member per line, one space of indent per level; a list
    whose items are objects or lists (a model's particles, springs, faces) has one
    compact item per line; everything else is written compact. Each line is made by
    the json module's compiled encoder (an indented dump would run its pure-Python
    encoder over every number). Non-finite numbers are refused (ValueError), as JSON
    wants.
    """
    return _lines(document, 0)


def _lines(value: Any, depth: int) -> str:
    pad, inner = " " * depth, " " * (depth + 1)
    if isinstance(value, dict) and value and all(isinstance(key, str) for key in value):
        members = (
            f"{inner}{json.dumps(key)}: {_lines(item, depth + 1)}" for key, item in value.items()
        )
        return "{\n" + ",\n".join(members) + f"\n{pad}}}"
    if isinstance(value, (list, tuple)) and value and isinstance(value[0], (dict, list, tuple)):
        return f"[\n{inner}" + f",\n{inner}".join(map(_compact, value)) + f"\n{pad}]"
    return _compact(value)


def _encoder():
    """One compact, NaN-refusing JSON encoder for all calls: json's compiled one when built.

    ``JSONEncoder.encode`` makes a new compiled encoder for every call; this one is made
    once and called for every entry.
    """
    fallback = json.JSONEncoder(allow_nan=False)
    make = getattr(json.encoder, "c_make_encoder", None)
    if make is None:  # a Python without json's C accelerator
        return fallback.encode
    chunks = make(
        None,
        fallback.default,
        json.encoder.encode_basestring_ascii,
        None,
        ": ",
        ", ",
        False,
        False,
        False,
    )  # (markers, default, encoder, indent, separators, sort_keys, skipkeys, allow_nan)
    # no markers: documents are trees here, and a markers dict shared across calls
    # could keep stale entries after an error

    def encode(value: Any) -> str:
        if isinstance(value, str):  # the compiled encoder takes containers and numbers
            return fallback.encode(value)
        return "".join(chunks(value, 0))

    return encode


_compact = _encoder()


def write_text_atomic(path: str | os.PathLike, text: str | bytes) -> None:
    """Write ``text`` (str or bytes) to ``path`` atomically (temporary file + rename)."""
    with atomic_output(path) as tmp:
        if isinstance(text, bytes):
            Path(tmp).write_bytes(text)
        else:
            Path(tmp).write_text(text, encoding="utf-8")


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, suffix: str | None = None) -> Iterator[str]:
    """A temporary path beside ``path`` that becomes ``path`` when the block succeeds.

    On any error the temporary file is removed and ``path`` is left as it was,
    so a failure never leaves half a file behind.
    """
    with atomic_paths(path, suffixes=None if suffix is None else [suffix]) as temps:
        yield str(temps[0])


def not_writable(path: str | os.PathLike) -> str | None:
    """Why the user may not write the existing file or folder ``path``; None when they may.

    The words follow the path: ``is read-only (mode 0444)``. The mode bits are
    read as they are, so that a file without any write bit is read-only for
    every user, the superuser included (for whom :func:`os.access` says yes to
    everything); a folder must also be enterable. A path that does not exist
    gives None (its folder is what counts then).

    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> not_writable(folder) is None
    True
    >>> os.chmod(folder, 0o555)
    >>> not_writable(folder)
    'is read-only (mode 0555)'
    """
    try:
        st = os.stat(path)
    except OSError:
        return None
    mode = stat.S_IMODE(st.st_mode)
    if not mode & 0o222:
        return f"is read-only (mode {mode:04o})"
    with contextlib.suppress(OSError, AttributeError):
        if os.statvfs(path).f_flag & os.ST_RDONLY:
            return "is on a read-only file system"
    need = os.W_OK | (os.X_OK if stat.S_ISDIR(st.st_mode) else 0)
    if not os.access(path, need):
        return f"is not writable by you (mode {mode:04o})"
    return None


def keep_mode(staged: str | os.PathLike, target: str | os.PathLike) -> None:
    """Give the ``staged`` file the permissions ``target`` has, before it replaces it.

    A new target gets a normal file's permissions (``0666`` less the umask):
    :func:`tempfile.mkstemp` makes its files private. The superuser also keeps
    the owner of a file it replaces.
    """
    try:
        st = os.stat(target)
    except OSError:
        os.chmod(staged, 0o666 & ~_UMASK)
        return
    os.chmod(staged, stat.S_IMODE(st.st_mode))
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        with contextlib.suppress(OSError):
            os.chown(staged, st.st_uid, st.st_gid)


def replace_all(sources: Sequence[Path], targets: Sequence[Path]) -> None:
    """Rename every finished ``sources[i]`` onto ``targets[i]``: all of them, or none.

    Each source is given its target's permissions (:func:`keep_mode`) and
    synced to disk first; if a rename fails, the targets renamed before are put
    back; the folders are synced after.
    """
    sources, targets = [Path(s) for s in sources], [Path(t) for t in targets]
    for source, target in zip(sources, targets, strict=True):
        keep_mode(source, target)
        _fsync(source)
    if sources:
        _rename_all(sources, targets)
    for folder in {t.parent for t in targets}:
        _fsync_folder(folder)


def check_targets(*paths: str | os.PathLike) -> list[Path]:
    """Raise :class:`ModelError` unless every path can become a file; return them.

    A target must be a new name or an existing file (not a folder) in an existing
    folder, the user must be allowed to write it (and its folder:
    :func:`not_writable`), and no two targets may be the same file.
    """
    targets = [Path(p) for p in paths]
    seen: set[str] = set()
    for target in targets:
        if not str(target) or target.name in ("", ".", ".."):
            raise ModelError(f"cannot write {str(target)!r}: not a file name")
        folder = target.parent if str(target.parent) else Path(".")
        if not folder.is_dir():
            raise ModelError(f"cannot write {str(target)!r}: folder {str(folder)!r} does not exist")
        if target.is_dir():
            raise ModelError(f"cannot write {str(target)!r}: it is a folder")
        why = not_writable(target)
        if why is None:
            why = not_writable(folder)
            why = why and f"its folder {str(folder)!r} {why}"
        else:
            why = f"it {why}"
        if why:
            raise ModelError(f"cannot write {str(target)!r}: {why}")
        key = os.path.normcase(os.path.abspath(target))
        if key in seen:
            raise ModelError(f"cannot write {str(target)!r} twice in one output")
        seen.add(key)
    return targets


@contextlib.contextmanager
def atomic_paths(
    *paths: str | os.PathLike, suffixes: Sequence[str] | None = None
) -> Iterator[list[Path]]:
    """Temporary paths beside ``paths``; renamed onto them when the block succeeds.

    Every target is checked first (:func:`check_targets`). On an error every
    temporary file is removed and no target is touched. A temporary file keeps
    its target's suffix (writers that look at it still work) unless ``suffixes``
    says otherwise, and gets its target's permissions (a normal file's for a new
    target).
    """
    targets = check_targets(*paths)
    temps: list[Path] = []
    try:
        for n, target in enumerate(targets):
            suffix = target.suffix if suffixes is None else suffixes[n]
            with _LOCK:  # registered before a signal could leave it behind unnamed
                fd, tmp = tempfile.mkstemp(
                    prefix=f".{target.stem}.", suffix=suffix, dir=target.parent
                )
                temps.append(Path(tmp))
                _IN_FLIGHT.add(Path(tmp))
            os.close(fd)
        yield temps
        replace_all(temps, targets)
    finally:
        with _LOCK:
            _IN_FLIGHT.difference_update(temps)
        for tmp in temps:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(folder: Path) -> None:
    """Make the renames in ``folder`` durable (where the platform can open a folder)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):
            os.fsync(fd)
    finally:
        os.close(fd)


def _rename_all(temps: list[Path], targets: list[Path]) -> None:
    """Rename every temporary onto its target; on a failure put the earlier targets back."""
    if len(targets) == 1:
        os.replace(temps[0], targets[0])
        return
    backups: list[tuple[Path, Path | None]] = []  # (target, its previous content or None)
    try:
        for tmp, target in zip(temps, targets, strict=True):
            previous = None
            if target.exists():
                fd, name = tempfile.mkstemp(prefix=f".{target.stem}.", dir=target.parent)
                os.close(fd)
                previous = Path(name)
                os.replace(target, previous)
            backups.append((target, previous))
            os.replace(tmp, target)
    except BaseException:
        for target, previous in reversed(backups):
            with contextlib.suppress(OSError):
                if previous is None:
                    target.unlink()
                else:
                    os.replace(previous, target)
        raise
    finally:
        for _, previous in backups:
            if previous is not None:
                with contextlib.suppress(FileNotFoundError):
                    previous.unlink()
