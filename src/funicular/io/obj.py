"""Wavefront OBJ: an own writer and reader (no library).

Written: comments with provenance and units (``# units: length=m force=kN
mass=t``, each name and unit percent-escaped where it holds spaces, ``=`` or
``%``), one ``v`` record per particle (17 significant digits, so the
coordinates read back exactly), ``l`` records for the springs grouped by state
(``g tension`` / ``g compression`` / ``g slack``), ``f`` records for a faced
net (``g faces``) and ``p`` records for the supports (``g supports``). Blender,
Rhino and trimesh read the ``v`` / ``l`` / ``f`` records.

Read: ``v`` (x y z, an optional w or colour ignored), ``l`` (polylines of two
or more vertices), ``f`` (``i``, ``i/t``, ``i//n``, ``i/t/n``, negative
indices counted from the end), ``p`` records in a group or object whose name
is a support layer, and ``g`` / ``o`` names as layers. Other records (``vt``,
``vn``, ``usemtl``, ``mtllib``, ``s``) are ignored.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import ModelError, quote
from .escape import one_line, token, untoken
from .exporters import ExportData, atomic_paths, polyline_layer, provenance
from .importers import Drawing, vertex_coordinates
from .reading import read_text

__all__ = ["write", "read"]

_STATES = ("tension", "compression", "slack")


def write(path: Path, data: ExportData) -> list[Path]:
    """Write ``data`` as an OBJ file at ``path``."""
    lines = [f"# {one_line(provenance(data))}"]
    units = " ".join(f"{token(k)}={token(v)}" for k, v in data.units.items())
    lines.append(f"# units: {units}")
    if data.name:
        lines.append(f"o {_safe(data.name)}")
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in data.positions.tolist()]
    for state in _STATES:
        picked = np.flatnonzero(data.states == state)
        if picked.size:
            lines.append(f"g {state}")
            lines += [f"l {i + 1} {j + 1}" for i, j in data.ends[picked].tolist()]
    for kind in sorted({p.kind for p in data.polylines}):
        lines.append(f"g {polyline_layer(kind)}")
        lines += [
            "l " + " ".join(str(i + 1) for i in p.particles.tolist())
            for p in data.polylines
            if p.kind == kind
        ]
    if data.faces:
        lines.append("g faces")
        lines += ["f " + " ".join(str(v + 1) for v in face) for face in data.faces]
    supports = np.flatnonzero(data.supports)
    if supports.size:
        lines.append("g supports")
        lines += [f"p {i + 1}" for i in supports.tolist()]
    with atomic_paths(path) as (tmp,):
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [path]


def _safe(name: str) -> str:
    return re.sub(r"\s+", "_", one_line(name).strip()) or "model"


def _index(token: str, count: int, lineno: int) -> int:
    head = token.split("/")[0]
    try:
        k = int(head)
    except ValueError:
        raise ModelError(f"line {lineno}: {quote(token)} is not a vertex index") from None
    i = k - 1 if k > 0 else count + k
    if k == 0 or not 0 <= i < count:
        raise ModelError(
            f"line {lineno}: vertex {k} does not exist ({count} vertices defined so far)"
        )
    return i


def read(path: Path) -> Drawing:
    """Read an OBJ file into a :class:`~funicular.io.importers.Drawing`.

    The file is read by :func:`~funicular.io.reading.read_text` (a regular file of
    bounded size); a message quotes at most the start of a bad line.
    """
    text = read_text(path, "OBJ")
    vertices: list[list[float]] = []
    drawing = Drawing(vertices=np.zeros((0, 3)))
    layer = ""
    units: dict[str, str] = {}
    ignored: dict[str, int] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if line.startswith("# units:"):
            for item in line[len("# units:") :].split():
                key, _, value = item.partition("=")
                if key and value:
                    units[untoken(key)] = untoken(value)
            continue
        if not line or line.startswith("#"):
            continue
        tag, *rest = line.split()
        if tag == "v":
            if len(rest) < 3:
                raise ModelError(f"line {lineno}: a vertex needs 3 coordinates, got {len(rest)}")
            try:
                xyz = [float(t) for t in rest[:3]]
            except ValueError:
                raise ModelError(
                    f"line {lineno}: vertex coordinates must be numbers: {quote(line)}"
                ) from None
            vertices.append(vertex_coordinates(xyz, f"line {lineno}"))
        elif tag == "l":
            idx = [_index(t, len(vertices), lineno) for t in rest]
            if len(idx) < 2:
                raise ModelError(f"line {lineno}: a line needs 2 or more vertices")
            for a, b in zip(idx[:-1], idx[1:], strict=True):
                drawing.lines.append((a, b))
                drawing.lines_layers.append(layer)
                drawing.lines_labels.append(f"line {lineno} (l record)")
        elif tag == "f":
            idx = [_index(t, len(vertices), lineno) for t in rest]
            if len(idx) < 3:
                raise ModelError(f"line {lineno}: a face needs 3 or more vertices")
            drawing.faces.append(tuple(idx))
        elif tag == "p":
            for t in rest:
                drawing.support_marks.append(_index(t, len(vertices), lineno))
                drawing.marks_layers.append(layer)
        elif tag in ("g", "o"):
            layer = " ".join(rest)
            if tag == "o" and not drawing.name:
                drawing.name = layer
        else:
            ignored[tag] = ignored.get(tag, 0) + 1
    if not vertices:
        raise ModelError("no vertices ('v' records) in the OBJ file")
    if not drawing.lines and not drawing.faces:
        raise ModelError(
            "no lines ('l') or faces ('f') in the OBJ file: nothing to make springs of"
        )
    drawing.vertices = np.array(vertices, float)
    drawing.units = units or None
    return drawing
