"""glTF 2.0 (``.gltf`` with an embedded buffer, or binary ``.glb``) through pygltflib.

One node (rotated so the model's z-up becomes glTF's y-up) holding one mesh:

- a ``LINES`` primitive, two vertices per spring, each spring coloured by its
  force (``COLOR_0``: red tension, blue compression, grey slack; stronger
  colour for a larger share of the largest force) and carrying the force
  itself in the application attribute ``_FORCE``;
- a ``POINTS`` primitive at the supports;
- a ``TRIANGLES`` primitive of the faces for a faced net (fan triangles).

glTF stores vertex data as 32-bit floats (a form beyond their range, ±3.4e38, is
refused before anything is written: :func:`check_float32`); the exact (64-bit) positions,
spring ends, forces, rest lengths and reactions are in the node's ``extras``
under ``funicular``, with the units and provenance.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import ModelError
from .exporters import ExportData, atomic_paths, buckled, provenance, require

__all__ = [
    "FLOAT32_MAX",
    "check_float32",
    "write_gltf",
    "write_glb",
    "force_colours",
    "Z_UP_TO_Y_UP",
]

#: The largest magnitude glTF's 32-bit floats hold (about 3.4e38).
FLOAT32_MAX = float(np.finfo(np.float32).max)

# quaternion (x, y, z, w): -90 degrees about x turns +z up into +y up
Z_UP_TO_Y_UP = [-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)]
_TENSION = np.array([0.86, 0.16, 0.16])
_COMPRESSION = np.array([0.12, 0.35, 0.86])
_SLACK = np.array([0.6, 0.6, 0.6])
_BUCKLING = np.array([0.55, 0.0, 0.65, 1.0])  # members whose buckling utilisation is over 1


def force_colours(forces: np.ndarray) -> np.ndarray:
    """(m, 4) RGBA per spring: red tension, blue compression, grey slack, shaded by |force|.

    The same convention as every figure and the live viewer.

    >>> force_colours(np.array([2.0, -1.0, 0.0]))[:, :3].round(2).tolist()
    [[0.86, 0.16, 0.16], [0.41, 0.56, 0.91], [0.6, 0.6, 0.6]]
    """
    f = np.asarray(forces, float)
    peak = float(np.max(np.abs(f), initial=0.0))
    share = np.abs(f) / peak if peak > 0 else np.zeros_like(f)
    base = np.where(f[:, None] > 0, _TENSION, np.where(f[:, None] < 0, _COMPRESSION, _SLACK))
    shade = 0.35 + 0.65 * share
    rgb = np.where(f[:, None] == 0, _SLACK, 1.0 - shade[:, None] * (1.0 - base))
    return np.column_stack([rgb, np.ones(len(f))])


def check_float32(data: ExportData) -> None:
    """Refuse a form whose coordinates or forces 32-bit floats cannot hold, naming the first.

    >>> from funicular.examples import chain
    >>> from funicular.io.exporters import prepare
    >>> model = chain(2)
    >>> positions = model.positions.copy()
    >>> positions[1, 0] = 1e150
    >>> model = model.replace(positions=positions)
    >>> check_float32(prepare(model))
    Traceback (most recent call last):
    ...
    funicular.errors.ModelError: glTF stores float32 coordinates: particle 1 at \
[1e+150, 0, 0] is beyond ±3.4e+38
    """
    for values, kind, item in (
        (data.positions, "coordinates", "particle"),
        (data.forces, "forces", "spring"),
    ):
        rows = np.asarray(values, float).reshape(len(values), -1)
        outside = ~(np.abs(rows) <= FLOAT32_MAX).all(axis=1)
        if outside.any():
            i = int(np.argmax(outside))
            shown = ", ".join(f"{v:.6g}" for v in rows[i])
            at = f"at [{shown}]" if rows.shape[1] > 1 else f"carries {shown}"
            raise ModelError(
                f"glTF stores float32 {kind}: {item} {i} {at} is beyond ±{FLOAT32_MAX:.2g}"
            )


def _document(data: ExportData):
    g = require("pygltflib", "glTF", "gltf")
    check_float32(data)
    blob = bytearray()
    views: list = []
    accessors: list = []

    def add(
        array: np.ndarray, kind: str, component: int, target: int | None, bounds: bool = False
    ) -> int:
        raw = np.ascontiguousarray(array).tobytes()
        while len(blob) % 4:
            blob.append(0)
        views.append(
            g.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(raw), target=target)
        )
        blob.extend(raw)
        flat = np.asarray(array).reshape(len(array), -1)
        acc = g.Accessor(
            bufferView=len(views) - 1, componentType=component, count=len(array), type=kind
        )
        if bounds and len(array):
            acc.min = flat.min(axis=0).astype(float).tolist()
            acc.max = flat.max(axis=0).astype(float).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    x = data.positions
    primitives = []
    if len(data.ends):
        ends = data.ends
        line_points = x[ends.ravel()].astype(np.float32)
        spring_colours = force_colours(data.forces)
        spring_colours[buckled(data)] = _BUCKLING
        colours = np.repeat(spring_colours, 2, axis=0).astype(np.float32)
        forces = np.repeat(data.forces, 2).astype(np.float32)
        attrs = g.Attributes(
            POSITION=add(line_points, g.VEC3, g.FLOAT, g.ARRAY_BUFFER, bounds=True),
            COLOR_0=add(colours, g.VEC4, g.FLOAT, g.ARRAY_BUFFER),
        )
        attrs._FORCE = add(forces, g.SCALAR, g.FLOAT, g.ARRAY_BUFFER)
        primitives.append(g.Primitive(attributes=attrs, mode=g.LINES))
    if data.polylines:  # the elements beyond the springs, one line segment per step
        pairs = np.concatenate(
            [np.column_stack([p.particles[:-1], p.particles[1:]]) for p in data.polylines]
        ).astype(np.int64)
        steps = np.concatenate([np.full(len(p.particles) - 1, p.force) for p in data.polylines])
        attrs = g.Attributes(
            POSITION=add(
                x[pairs.ravel()].astype(np.float32), g.VEC3, g.FLOAT, g.ARRAY_BUFFER, bounds=True
            ),
            COLOR_0=add(
                np.repeat(force_colours(steps), 2, axis=0).astype(np.float32),
                g.VEC4,
                g.FLOAT,
                g.ARRAY_BUFFER,
            ),
        )
        attrs._FORCE = add(
            np.repeat(steps, 2).astype(np.float32), g.SCALAR, g.FLOAT, g.ARRAY_BUFFER
        )
        primitives.append(g.Primitive(attributes=attrs, mode=g.LINES))
    supports = np.flatnonzero(data.supports)
    if supports.size:
        pts = x[supports].astype(np.float32)
        colour = np.tile([0.1, 0.6, 0.1, 1.0], (len(pts), 1)).astype(np.float32)
        primitives.append(
            g.Primitive(
                attributes=g.Attributes(
                    POSITION=add(pts, g.VEC3, g.FLOAT, g.ARRAY_BUFFER, bounds=True),
                    COLOR_0=add(colour, g.VEC4, g.FLOAT, g.ARRAY_BUFFER),
                ),
                mode=g.POINTS,
            )
        )
    if data.faces:
        triangles = [
            (face[0], face[t], face[t + 1]) for face in data.faces for t in range(1, len(face) - 1)
        ]
        used = np.unique(np.array(triangles).ravel())
        local = np.full(len(x), -1, np.int64)
        local[used] = np.arange(len(used))
        index = local[np.array(triangles, np.int64)].astype(np.uint32).ravel()
        primitives.append(
            g.Primitive(
                attributes=g.Attributes(
                    POSITION=add(
                        x[used].astype(np.float32), g.VEC3, g.FLOAT, g.ARRAY_BUFFER, bounds=True
                    )
                ),
                indices=add(index, g.SCALAR, g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER),
                mode=g.TRIANGLES,
                material=0,
            )
        )
    extras = {
        "funicular": {
            "provenance": provenance(data),
            "units": dict(data.units),
            "standing": data.standing,
            "positions": x.tolist(),
            "ends": data.ends.tolist(),
            "forces": data.forces.tolist(),
            "rest_lengths": data.rest_lengths.tolist(),
            "supports": supports.tolist(),
            "reactions": data.reactions[supports].tolist(),
            "elements": [
                {
                    "kind": p.kind,
                    "index": int(p.element),
                    "particles": p.particles.tolist(),
                    "force": float(p.force),
                    "attributes": {k: float(v) for k, v in p.attributes},
                }
                for p in data.polylines
            ],
        }
    }
    doc = g.GLTF2(
        asset=g.Asset(version="2.0", generator=provenance(data)[:80]),
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[g.Node(mesh=0, rotation=Z_UP_TO_Y_UP, name=data.name or "funicular", extras=extras)],
        meshes=[g.Mesh(primitives=primitives, name=data.name or "funicular")],
        materials=[
            g.Material(
                name="net",
                doubleSided=True,
                pbrMetallicRoughness=g.PbrMetallicRoughness(
                    baseColorFactor=[0.85, 0.85, 0.85, 0.5], metallicFactor=0.0, roughnessFactor=0.9
                ),
                alphaMode="BLEND",
            )
        ],
        accessors=accessors,
        bufferViews=views,
        buffers=[g.Buffer(byteLength=len(blob))],
    )
    doc.set_binary_blob(bytes(blob))
    return doc


def write_glb(path: Path, data: ExportData) -> list[Path]:
    """Write ``data`` as binary glTF (``.glb``) at ``path``."""
    doc = _document(data)
    with atomic_paths(path) as (tmp,):
        doc.save_binary(str(tmp))
    return [path]


def write_gltf(path: Path, data: ExportData) -> list[Path]:
    """Write ``data`` as glTF JSON with the buffer embedded as a data URI at ``path``."""
    g = require("pygltflib", "glTF", "gltf")
    doc = _document(data)
    doc.convert_buffers(g.BufferFormat.DATAURI)
    with atomic_paths(path) as (tmp,):
        doc.save_json(str(tmp))
    return [path]
