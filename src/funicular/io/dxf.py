"""AutoCAD DXF through ezdxf (the ``cad`` extra).

Written (DXF R2010): every spring a LINE on layer ``tension``, ``compression``
or ``slack`` (or ``buckling`` when its buckling utilisation, if checked, is
over 1), carrying extended data (application ``FUNICULAR``): index, force,
length, rest length, stiffness or EA, behaviour, buckling utilisation, group. Supports are
POINTs on layer ``supports`` with their reaction and restrained axes; a faced
net adds 3DFACEs on layer ``faces`` (faces of more than 4 corners as fan
triangles). ``$INSUNITS`` follows the model's length unit.

Read: LINE, LWPOLYLINE and POLYLINE (open or closed; 3D polylines and 2D ones
in their coordinate system) as lines, 3DFACE as faces (a triangle when its
last two corners coincide), POINT as support marks with their layer. The
funicular extended data, when present, gives rest lengths, stiffness,
behaviours and restrained axes back.
"""

from __future__ import annotations

import codecs
import io
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelError, quote
from .escape import one_line
from .exporters import (
    ExportData,
    atomic_paths,
    buckled,
    polyline_layer,
    provenance,
    require,
    spring_law,
)
from .importers import Drawing, vertex_coordinates
from .reading import read_bytes

__all__ = ["write", "read", "INSUNITS", "APPID"]

APPID = "FUNICULAR"
# $INSUNITS codes of the DXF reference
INSUNITS = {
    "": 0, "in": 1, "ft": 2, "mi": 3, "mm": 4, "cm": 5, "m": 6, "km": 7,
    "yd": 10, "dm": 14,
}  # fmt: skip
# ACI colours: tension red, compression blue (as every figure), buckling magenta
_LAYERS = {"tension": 1, "compression": 5, "slack": 8, "buckling": 6, "supports": 3, "faces": 9}


def _pairs(items: list[tuple[str, Any]]) -> list[tuple[int, Any]]:
    out: list[tuple[int, Any]] = []
    for key, value in items:
        out.append((1000, key))
        if isinstance(value, str):  # one line (a newline would end the DXF tag), 255 bytes
            out.append((1000, one_line(value, limit=255)))
        elif isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            out.append((1071, int(value)))
        else:
            out.append((1040, float(value)))
    return out


def write(path: Path, data: ExportData) -> list[Path]:
    """Write ``data`` as a DXF file at ``path``."""
    ezdxf = require("ezdxf", "DXF", "cad")
    doc = ezdxf.new("R2010", setup=False)
    length_unit = data.units.get("length", "")
    doc.header["$INSUNITS"] = INSUNITS.get(length_unit.lower(), 0)
    doc.header["$MEASUREMENT"] = 0 if length_unit.lower() in ("in", "ft", "mi", "yd") else 1
    doc.appids.add(APPID)
    for name, color in _LAYERS.items():
        doc.layers.add(name, color=color)
    msp = doc.modelspace()
    msp.add_text(
        one_line(provenance(data), limit=250), dxfattribs={"layer": "0", "height": 0.01 * data.span}
    )
    x = data.positions
    over = buckled(data)
    for s, (i, j) in enumerate(data.ends.tolist()):
        layer = "buckling" if over[s] else str(data.states[s])
        line = msp.add_line(tuple(x[i]), tuple(x[j]), dxfattribs={"layer": layer})
        items: list[tuple[str, Any]] = [
            ("index", s),
            ("force", data.forces[s]),
            ("length", data.lengths[s]),
            *spring_law(data, s),
        ]
        items.append(("behavior", str(data.behaviors[s])))
        if np.isfinite(data.utilisation[s]):
            items.append(("buckling_utilisation", data.utilisation[s]))
        if data.groups[s]:
            items.append(("group", str(data.groups[s])))
        line.set_xdata(APPID, _pairs(items))
    for line in data.polylines:
        layer = polyline_layer(line.kind)
        if layer not in doc.layers:
            doc.layers.add(layer, color=4)  # cyan: elements beyond the springs
        drawn = msp.add_polyline3d([tuple(x[i]) for i in line.particles.tolist()])
        drawn.dxf.layer = layer
        drawn.set_xdata(
            APPID,
            _pairs(
                [
                    ("kind", line.kind),
                    ("index", int(line.element)),
                    ("force", line.force),
                    *line.attributes,
                ]
            ),
        )
    for i in np.flatnonzero(data.supports).tolist():
        point = msp.add_point(tuple(x[i]), dxfattribs={"layer": "supports"})
        axes = "".join(a for a, f in zip("xyz", data.fixed[i], strict=True) if f)
        rx, ry, rz = data.reactions[i].tolist()
        point.set_xdata(
            APPID,
            _pairs(
                [
                    ("index", i),
                    ("fixed", axes),
                    ("reaction_x", rx),
                    ("reaction_y", ry),
                    ("reaction_z", rz),
                ]
            ),
        )
    for face in data.faces:
        corners = [tuple(x[v]) for v in face]
        if len(corners) <= 4:
            msp.add_3dface(
                corners if len(corners) == 4 else corners + [corners[-1]],
                dxfattribs={"layer": "faces"},
            )
        else:
            for t in range(1, len(corners) - 1):
                tri = [corners[0], corners[t], corners[t + 1]]
                msp.add_3dface(tri + [tri[-1]], dxfattribs={"layer": "faces"})
    with atomic_paths(path) as (tmp,):
        doc.saveas(tmp)
    return [path]


def xdata_dict(entity: Any) -> dict[str, Any]:
    """The funicular extended data of ``entity`` as a dict (empty when it has none)."""
    if not entity.has_xdata(APPID):
        return {}
    tags = list(entity.get_xdata(APPID))
    out: dict[str, Any] = {}
    for t in range(0, len(tags) - 1, 2):
        key, value = tags[t], tags[t + 1]
        if key.code == 1000:
            out[str(key.value)] = value.value
    return out


_BINARY = b"AutoCAD Binary DXF\r\n\x1a\x00"


def _parse(data: bytes) -> Any:
    """The ezdxf document of a DXF file's bytes (binary or text, in its encoding)."""
    from ezdxf.document import Drawing as Document
    from ezdxf.filemanagement import dxf_stream_info, read
    from ezdxf.lldxf.tagger import binary_tags_loader
    from ezdxf.lldxf.validator import is_dxf_stream

    if data.startswith(_BINARY):
        return Document.load(binary_tags_loader(data, errors="surrogateescape"))
    text = data.decode("utf-8", errors="surrogateescape")  # the header is ASCII
    if not is_dxf_stream(io.StringIO(text)):
        raise ModelError("not a readable DXF file: it has no DXF section")
    encoding = dxf_stream_info(io.StringIO(text)).encoding
    if codecs.lookup(encoding).name != "utf-8":
        text = data.decode(encoding, errors="surrogateescape")
    return read(io.StringIO(text))


def read(path: Path) -> Drawing:
    """Read a DXF file into a :class:`~funicular.io.importers.Drawing`.

    The file is read by :func:`~funicular.io.reading.read_bytes` (a regular file of
    bounded size) and parsed from memory.
    """
    require("ezdxf", "DXF", "cad")
    data = read_bytes(path, "DXF")
    try:
        doc = _parse(data)
    except ModelError:
        raise
    except Exception as exc:  # ezdxf's parser raises many kinds on a corrupt file
        raise ModelError(
            f"not a readable DXF file ({type(exc).__name__}: {quote(str(exc), 80)})"
        ) from None
    vertices: list[list[float]] = []
    drawing = Drawing(vertices=np.zeros((0, 3)))
    found: dict[str, int] = {}

    def vertex(p: Any, where: str) -> int:
        vertices.append(vertex_coordinates((p[0], p[1], p[2]), where))
        return len(vertices) - 1

    def add_line(a: Any, b: Any, layer: str, label: str, attributes: dict[str, Any]) -> None:
        drawing.lines.append((vertex(a, label), vertex(b, label)))
        drawing.lines_layers.append(layer)
        drawing.lines_labels.append(label)
        drawing.lines_attributes.append(attributes)

    for entity in doc.modelspace():
        kind = entity.dxftype()
        found[kind] = found.get(kind, 0) + 1
        layer = entity.dxf.get("layer", "0")
        handle = str(entity.dxf.handle)[:16]  # a handle is at most 16 hex digits
        label = f"{kind} #{handle} on layer {quote(layer)}"
        if kind == "LINE":
            attrs = {}
            xd = xdata_dict(entity)
            for key in ("rest_length", "stiffness", "EA", "force_density", "behavior", "group"):
                if key in xd:
                    attrs[key] = xd[key]
            add_line(entity.dxf.start, entity.dxf.end, layer, label, attrs)
        elif kind in ("LWPOLYLINE", "POLYLINE"):
            if kind == "POLYLINE" and (entity.is_polygon_mesh or entity.is_poly_face_mesh):
                continue
            points = (
                list(entity.vertices_in_wcs())
                if kind == "LWPOLYLINE"
                else list(entity.points_in_wcs())
            )
            if entity.is_closed and len(points) > 2:
                points.append(points[0])
            if len(points) < 2:
                raise ModelError(f"{label} has fewer than 2 vertices")
            for t, (a, b) in enumerate(zip(points[:-1], points[1:], strict=True)):
                add_line(a, b, layer, f"segment {t} of {label}", {})
        elif kind == "3DFACE":
            corners = list(entity.wcs_vertices())
            if len(corners) == 4 and np.allclose(corners[3], corners[2], rtol=0, atol=0):
                corners = corners[:3]
            drawing.faces.append(tuple(vertex(c, label) for c in corners))
        elif kind == "POINT":
            v = vertex(entity.dxf.location, label)
            drawing.support_marks.append(v)
            drawing.marks_layers.append(layer)
            xd = xdata_dict(entity)
            if "fixed" in xd:
                axes = str(xd["fixed"])
                drawing.vertices_attributes[v] = {"fixed": [a in axes for a in "xyz"]}
    drawing.vertices = np.array(vertices, float).reshape(-1, 3)
    if not drawing.lines and not drawing.faces:
        kinds = ", ".join(f"{k} ×{c}" for k, c in sorted(found.items())) or "no entities at all"
        raise ModelError(
            f"nothing to import in the model space ({kinds}); the import reads LINE, LWPOLYLINE, "
            "POLYLINE and 3DFACE (and POINTs as supports)"
        )
    code = doc.header.get("$INSUNITS", 0)
    names = {v: k for k, v in INSUNITS.items() if k}
    if isinstance(code, int) and code in names:
        drawing.units = {"length": names[code]}
    return drawing
