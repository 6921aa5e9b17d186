"""What kind of file a path holds, as far as funicular wrote it.

Before a command replaces an existing file it asks what the file is: a
funicular model, result, goals or sweep file (their JSON carries
``"format": "funicular-..."``), a figure, a frames file, an animation, or one
of the exports (whose files carry funicular's provenance line). A file of
another kind, or one funicular did not write (a drawing, notes, a table of
one's own), is not replaced unless the user says so (``--overwrite``): see
:class:`funicular.io.outputs.Outputs`.

:func:`kind_of` reads the first :data:`HEAD` bytes of the file only, where
every writer of funicular puts its marker.

>>> import json, tempfile
>>> from pathlib import Path
>>> path = Path(tempfile.mkdtemp()) / "m.json"
>>> _ = path.write_text(json.dumps({"format": "funicular-model", "version": 1}))
>>> kind_of(path), describe(kind_of(path))
('model', 'a model file')
>>> _ = path.write_text("my notes")
>>> kind_of(path) is None
True
"""

from __future__ import annotations

import os
import re

__all__ = ["HEAD", "KINDS", "describe", "kind_of"]

#: How much of a file is read to tell its kind (every marker lies within it).
HEAD = 1 << 18

#: Every kind a command writes, and how a message names it.
KINDS = {
    "model": "a model file",
    "result": "a result file",
    "goals": "a goals file",
    "sweep": "a sweep description",
    "figure": "a figure",
    "frames": "a frames file",
    "gif": "a GIF animation",
    "mp4": "an MP4 video",
    "dxf": "a DXF export",
    "3dm": "a 3dm export",
    "obj": "an OBJ export",
    "gltf": "a glTF export",
    "glb": "a GLB export",
    "csv": "a CSV table",
    "compas": "a COMPAS JSON export",
    "opensees": "an OpenSees script",
}

_FORMAT = re.compile(rb'"format"\s*:\s*"funicular-(model|result|goals|sweep)"')
_MARK = b"funicular"


def describe(kind: str) -> str:
    """The words for ``kind`` in a message (``a result file``).

    >>> describe("figure")
    'a figure'
    """
    return KINDS[kind]


def kind_of(path: str | os.PathLike) -> str | None:
    """The kind (a key of :data:`KINDS`) of the existing file ``path``; None when not known.

    None means the file is not one funicular writes, as far as its first
    :data:`HEAD` bytes tell: a drawing of one's own, notes, an empty file.
    A file that cannot be read is not known either.
    """
    try:
        with open(path, "rb") as handle:
            head = handle.read(HEAD)
    except OSError:
        return None
    return _binary(head) or _text(head)


def _binary(head: bytes) -> str | None:
    if head.startswith((b"\x89PNG\r\n\x1a\n", b"%PDF-")):
        return "figure"
    if head.startswith((b"GIF87a", b"GIF89a")):
        return "gif"
    if head[4:8] == b"ftyp":
        return "mp4"
    if head.startswith(b"PK\x03\x04") and b".npy" in head:
        return "frames"
    if head.startswith(b"glTF"):
        return "glb" if _MARK in head else None
    if head.startswith(b"3D Geometry File Format"):
        return "3dm" if _MARK.decode().encode("utf-16-le") in head or _MARK in head else None
    return None


def _text(head: bytes) -> str | None:
    start = head.lstrip()[:1]
    if start == b"{":
        found = _FORMAT.search(head)
        if found:  # the first one: the file's own (a result's embedded model comes later)
            return found.group(1).decode()
        if b'"dtype"' in head and b"compas" in head and _MARK in head:
            return "compas"
        if b'"asset"' in head and _MARK in head:
            return "gltf"
        return None
    if b"<svg" in head[:4096]:
        return "figure"
    if head.startswith(b"# funicular "):
        return "obj"
    if head.startswith((b"index,i,j,length", b"index,x")):
        return "csv"
    if head.startswith(b'"""funicular ') and b"openseespy" in head:
        return "opensees"
    if b"SECTION" in head[:64] and _MARK in head:
        return "dxf"
    return None
