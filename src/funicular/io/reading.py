"""The one reader of every input file: a regular file, read up to a stated size.

Model, result, goals and drawing files (and the files a goals file names)
are all read through :func:`read_bytes` or :func:`read_text`, so that every
input is refused the same way when it is not something to read:

- an empty name (``''`` would open the current folder);
- anything that is not a regular file: a folder, a FIFO, a device such as
  ``/dev/zero`` (an endless stream), a socket. The file is opened without
  blocking (a FIFO with no writer would wait for one) and checked with
  ``fstat`` on the open descriptor, so what is checked is what is read;
- a file larger than the limit of its kind (:data:`MODEL_LIMIT`,
  :data:`GOALS_LIMIT`): refused from its size before any byte is read, and,
  for a file whose size says nothing (those of ``/proc``) or that grows while
  it is read, after reading at most one byte more than the limit.

Every refusal is an :class:`Unreadable` (a :class:`~funicular.errors.ModelError`)
naming the file.

>>> read_bytes("", "model")
Traceback (most recent call last):
...
funicular.io.reading.Unreadable: cannot read model file '': the name is empty
"""

from __future__ import annotations

import os
import stat

from ..errors import ModelError, quote

__all__ = ["GOALS_LIMIT", "MODEL_LIMIT", "Unreadable", "read_bytes", "read_text", "size_text"]

#: The largest model, result or drawing file read (1 GiB): larger ones are refused.
MODEL_LIMIT = 1 << 30
#: The largest goals file (or target file a goals file names) read (64 MiB).
GOALS_LIMIT = 64 << 20


class Unreadable(ModelError):
    """The file could not be read at all; the message names it already."""


PATH_QUOTE = 200  # characters of a file's name a message quotes
_CHUNK = 1 << 24  # bytes asked of one read() call
_KINDS = (
    (stat.S_ISDIR, "it is a folder"),
    (stat.S_ISFIFO, "it is a FIFO (a pipe), not a regular file"),
    (stat.S_ISCHR, "it is a character device, not a regular file"),
    (stat.S_ISBLK, "it is a block device, not a regular file"),
    (stat.S_ISSOCK, "it is a socket, not a regular file"),
)


def size_text(size: int) -> str:
    """``size`` bytes in words, in the largest binary unit that keeps it >= 1.

    >>> size_text(1 << 30), size_text(1536), size_text(12)
    ('1 GiB', '1.5 KiB', '12 bytes')
    """
    for shift, unit in ((30, "GiB"), (20, "MiB"), (10, "KiB")):
        if size >= 1 << shift:
            return f"{size / (1 << shift):.4g} {unit}"
    return f"{size} bytes"


def _kind(mode: int) -> str:
    for test, words in _KINDS:
        if test(mode):
            return words
    return "it is not a regular file"


def read_bytes(path: str | os.PathLike, what: str, limit: int = MODEL_LIMIT) -> bytes:
    """The content of the regular file ``path``, at most ``limit`` bytes; else a ModelError.

    ``what`` names the kind of file in messages (``"model"``: ``cannot read model
    file 'x.json': ...``). The file is opened non-blocking and checked before any
    byte is read: a folder, a FIFO, a device or a file over ``limit`` bytes is
    refused; a file that turns out longer than ``limit`` while read is refused
    after ``limit + 1`` bytes.
    """
    name = os.fspath(path)
    label = f"cannot read {what} file {quote(str(name), PATH_QUOTE)}"
    if not name:
        raise Unreadable(f"{label}: the name is empty")
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(name, flags)
    except OSError as exc:
        raise Unreadable(f"{label}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise Unreadable(f"{label}: {_kind(info.st_mode)}")
        if info.st_size > limit:
            raise Unreadable(
                f"{label}: it holds {info.st_size:,} bytes, more than the "
                f"{size_text(limit)} a {what} file may hold"
            )
        chunks, total = [], 0
        while total <= limit:  # each pass reads >= 1 byte or ends: at most limit + 1 passes
            chunk = os.read(fd, min(_CHUNK, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise Unreadable(f"{label}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if total > limit:
        raise Unreadable(
            f"{label}: it holds more than the {size_text(limit)} a {what} file may hold"
        )
    return b"".join(chunks)


def read_text(path: str | os.PathLike, what: str, limit: int = MODEL_LIMIT) -> str:
    """:func:`read_bytes` decoded as UTF-8."""
    data = read_bytes(path, what, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise Unreadable(
            f"cannot read {what} file {quote(str(os.fspath(path)), PATH_QUOTE)}: it is not "
            f"UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
