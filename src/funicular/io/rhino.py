"""Rhino .3dm through rhino3dm (>= 8, < 9; the ``cad`` extra).

Every spring a line curve on layer ``tension``, ``compression`` or ``slack``
with user strings ``index``, ``i``, ``j``, ``force``, ``length``,
``rest_length``, ``stiffness``, ``behavior`` (17 significant digits), and the
attributes its element kind declares besides (:func:`~funicular.io.exporters.spring_law`:
a force-density spring adds ``force_density``, its rest length 0; a spring given by
EA adds ``EA``); every
support a point on layer ``supports`` with user strings ``index``, ``fixed``
and ``reaction``; a faced net adds a double-precision mesh on layer ``faces``.
The model unit system follows the model's length unit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .exporters import (
    ExportData,
    atomic_paths,
    buckled,
    polyline_layer,
    provenance,
    require,
    spring_law,
)

__all__ = ["write", "LAYERS", "UNIT_SYSTEMS"]

LAYERS = {  # tension red, compression blue (as every figure), buckling purple
    "tension": (220, 40, 40, 255),
    "compression": (30, 90, 220, 255),
    "slack": (150, 150, 150, 255),
    "buckling": (140, 0, 165, 255),
    "supports": (20, 150, 20, 255),
    "faces": (200, 200, 200, 255),
}
UNIT_SYSTEMS = {
    "mm": "Millimeters", "cm": "Centimeters", "m": "Meters", "km": "Kilometers",
    "in": "Inches", "ft": "Feet", "yd": "Yards", "mi": "Miles", "dm": "Decimeters",
}  # fmt: skip


def write(path: Path, data: ExportData) -> list[Path]:
    """Write ``data`` as a Rhino 8 .3dm file at ``path``."""
    r = require("rhino3dm", "3dm", "cad")
    f = r.File3dm()
    system = UNIT_SYSTEMS.get(data.units.get("length", "").lower())
    f.Settings.ModelUnitSystem = getattr(r.UnitSystem, system or "None")
    f.ApplicationName = "funicular"
    f.ApplicationDetails = provenance(data)
    layer = {name: f.Layers.AddLayer(name, color) for name, color in LAYERS.items()}
    x = data.positions
    over = buckled(data)

    def point(i: int):
        return r.Point3d(*x[i].tolist())

    for s, (i, j) in enumerate(data.ends.tolist()):
        attrs = r.ObjectAttributes()
        attrs.LayerIndex = layer["buckling" if over[s] else str(data.states[s])]
        attrs.Name = f"spring {s}"
        strings = {
            "index": str(s),
            "i": str(i),
            "j": str(j),
            "force": repr(float(data.forces[s])),
            "length": repr(float(data.lengths[s])),
            "rest_length": repr(float(data.rest_lengths[s])),
            "stiffness": repr(float(data.stiffness[s])),
            "behavior": str(data.behaviors[s]),
            "state": str(data.states[s]),
        }
        for name, value in spring_law(data, s):  # what the member's kind declares
            strings.setdefault(name, repr(value))
        if np.isfinite(data.utilisation[s]):
            strings["buckling_utilisation"] = repr(float(data.utilisation[s]))
        for key, value in strings.items():
            attrs.SetUserString(key, value)
        f.Objects.AddCurve(r.LineCurve(point(i), point(j)), attrs)
    for line in data.polylines:
        name = polyline_layer(line.kind)
        if name not in layer:
            layer[name] = f.Layers.AddLayer(name, (0, 160, 200, 255))
        attrs = r.ObjectAttributes()
        attrs.LayerIndex = layer[name]
        attrs.Name = f"{name} {line.element}"
        attrs.SetUserString("kind", line.kind)
        attrs.SetUserString("index", str(line.element))
        attrs.SetUserString("particles", " ".join(str(i) for i in line.particles.tolist()))
        attrs.SetUserString("force", repr(float(line.force)))
        for key, value in line.attributes:
            attrs.SetUserString(key, repr(float(value)))
        curve = r.Polyline([point(i) for i in line.particles.tolist()]).ToPolylineCurve()
        f.Objects.AddCurve(curve, attrs)
    for i in np.flatnonzero(data.supports).tolist():
        attrs = r.ObjectAttributes()
        attrs.LayerIndex = layer["supports"]
        attrs.Name = f"support {i}"
        attrs.SetUserString("index", str(i))
        attrs.SetUserString(
            "fixed", "".join(a for a, b in zip("xyz", data.fixed[i], strict=True) if b)
        )
        attrs.SetUserString("reaction", " ".join(repr(v) for v in data.reactions[i].tolist()))
        f.Objects.AddPoint(point(i), attrs)
    if data.faces:
        mesh = r.Mesh()
        mesh.Vertices.UseDoublePrecisionVertices = True
        for i in range(len(x)):
            mesh.Vertices.Add(*x[i].tolist())
        for face in data.faces:
            if len(face) in (3, 4):
                mesh.Faces.AddFace(*face)
            else:
                for t in range(1, len(face) - 1):
                    mesh.Faces.AddFace(face[0], face[t], face[t + 1])
        attrs = r.ObjectAttributes()
        attrs.LayerIndex = layer["faces"]
        attrs.Name = "net"
        f.Objects.AddMesh(mesh, attrs)
    with atomic_paths(path) as (tmp,):
        if not f.Write(str(tmp), 8):
            from ..errors import ModelError

            raise ModelError(f"rhino3dm could not write {str(path)!r}")
    return [path]
