"""COMPAS data structure JSON, written and read as plain JSON (no COMPAS needed).

Written: a ``compas.datastructures/Graph`` document, or a
``compas.datastructures/Mesh`` one for a faced net whose springs are exactly
the faces' edges, that ``compas.json_load`` reads. Node (vertex) attributes:
``x``, ``y``, ``z``, ``is_support``, ``fixed`` (3 booleans), ``mass``,
``point_load``, ``load`` (weight plus point load), ``reaction``. Edge
attributes: ``index``, ``force`` (+ tension), ``length``, ``rest_length``,
``stiffness`` or ``EA``, ``behavior``, ``state`` (and ``group``). Graph
attributes: ``name``, ``units``, ``standing``, ``provenance`` (and ``faces``
for a Graph of a faced net).

Read: such documents, from funicular or from COMPAS itself; node / vertex
keys may be any integers or strings.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import axes_mask, is_number, number, text, vec3
from ..errors import QUOTE_LIMIT, ModelError, quote
from .exporters import ExportData, atomic_paths, provenance, spring_law
from .importers import Drawing, vertex_coordinates
from .model_file import read_json

__all__ = ["write", "read", "document"]

GRAPH, MESH = "compas.datastructures/Graph", "compas.datastructures/Mesh"


def _face_edges(faces: list[tuple[int, ...]]) -> set[tuple[int, int]]:
    out = set()
    for face in faces:
        for t in range(len(face)):
            i, j = face[t], face[(t + 1) % len(face)]
            out.add((min(i, j), max(i, j)))
    return out


def document(data: ExportData) -> dict[str, Any]:
    """The COMPAS JSON document of ``data`` (a Graph, or a Mesh for a faced net)."""
    x = data.positions
    nodes: dict[str, dict[str, Any]] = {}
    for i in range(len(x)):
        nodes[str(i)] = {
            "x": float(x[i, 0]),
            "y": float(x[i, 1]),
            "z": float(x[i, 2]),
            "is_support": bool(data.supports[i]),
            "fixed": data.fixed[i].tolist(),
            "mass": float(data.masses[i]),
            "point_load": data.model.loads[i].tolist(),
            "load": data.loads[i].tolist(),
            "reaction": data.reactions[i].tolist(),
        }
    edges: list[tuple[int, int, dict[str, Any]]] = []
    for s, (i, j) in enumerate(data.ends.tolist()):
        attrs: dict[str, Any] = {
            "index": s,
            "force": float(data.forces[s]),
            "length": float(data.lengths[s]),
            **dict(spring_law(data, s)),
        }
        attrs["behavior"] = str(data.behaviors[s])
        attrs["state"] = str(data.states[s])
        if np.isfinite(data.utilisation[s]):
            attrs["buckling_utilisation"] = float(data.utilisation[s])
        if data.groups[s]:
            attrs["group"] = str(data.groups[s])
        edges.append((i, j, attrs))
    attributes = {
        "name": data.name,
        "units": dict(data.units),
        "standing": data.standing,
        "provenance": provenance(data),
    }
    if data.polylines:  # elements beyond the springs: a graph's edges cannot hold them
        attributes["elements"] = [
            {
                "kind": p.kind,
                "index": int(p.element),
                "particles": p.particles.tolist(),
                "force": float(p.force),
                **{k: float(v) for k, v in p.attributes},
            }
            for p in data.polylines
        ]
    pairs = {(min(i, j), max(i, j)) for i, j, _ in edges}
    as_mesh = bool(data.faces) and pairs == _face_edges(data.faces) and len(pairs) == len(edges)
    if as_mesh:
        body = {
            "attributes": attributes,
            "default_vertex_attributes": {"x": 0.0, "y": 0.0, "z": 0.0},
            "default_edge_attributes": {},
            "default_face_attributes": {},
            "vertex": nodes,
            "face": {str(f): list(face) for f, face in enumerate(data.faces)},
            "facedata": {str(f): {} for f in range(len(data.faces))},
            "edgedata": {str((i, j)): attrs for i, j, attrs in edges},
            "max_vertex": len(x) - 1,
            "max_face": len(data.faces) - 1,
        }
        dtype = MESH
    else:
        if data.faces:
            attributes["faces"] = [list(f) for f in data.faces]
        adjacency: dict[str, dict[str, Any]] = {str(i): {} for i in range(len(x))}
        for i, j, attrs in edges:
            adjacency[str(i)][str(j)] = attrs
        body = {
            "attributes": attributes,
            "default_node_attributes": {"x": 0.0, "y": 0.0, "z": 0.0},
            "default_edge_attributes": {},
            "node": nodes,
            "edge": adjacency,
            "max_node": len(x) - 1,
        }
        dtype = GRAPH
    return {"dtype": dtype, "data": body, "inheritance": [], "guid": str(uuid.uuid4())}


def write(path: Path, data: ExportData) -> list[Path]:
    """Write ``data`` as a COMPAS JSON file at ``path``."""
    text = json.dumps(document(data), allow_nan=False)
    with atomic_paths(path) as (tmp,):
        tmp.write_text(text + "\n", encoding="utf-8")
    return [path]


def _name(key: Any) -> str:
    """A node, face or edge key for a message: as it is when short, else quoted and cut."""
    text = str(key)
    return text if len(text) <= QUOTE_LIMIT else quote(text)


def _xyz(attrs: dict[str, Any], defaults: dict[str, Any], key: str) -> list[float]:
    values = [attrs.get(c, defaults.get(c, 0.0)) for c in "xyz"]
    if not all(is_number(v) for v in values):
        raise ModelError(f"node {key}: x, y and z must be numbers")
    return vertex_coordinates(vec3(values, f"node {key}: x, y and z"), f"node {key}")


def _table(body: dict[str, Any], key: str, what: str) -> dict[str, Any]:
    """``body[key]`` as an object (an empty one when absent or null)."""
    value = body.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ModelError(f"{what} must be an object, got {type(value).__name__}")
    return value


def _node_attributes(attrs: dict[str, Any], key: str) -> dict[str, Any]:
    """The particle values a node carries (restraint, mass, point load), checked."""
    va: dict[str, Any] = {}
    if "fixed" in attrs:
        fixed = attrs["fixed"]
        if isinstance(fixed, list) and all(v in (0, 1) for v in fixed):
            fixed = [bool(v) for v in fixed]  # COMPAS may write 0 / 1
        va["fixed"] = axes_mask(fixed, f"node {key}").tolist()
    elif attrs.get("is_support"):
        va["fixed"] = [True, True, True]
    if "mass" in attrs:
        va["mass"] = number(attrs["mass"], f"node {key}: mass")
    if "point_load" in attrs:
        va["load"] = vec3(attrs["point_load"], f"node {key}: point_load").tolist()
    return va


def _edge_key(key: str) -> tuple[str, str]:
    inner = key.strip().strip("()[]")
    parts = [p.strip().strip("'\"") for p in inner.split(",")]
    if len(parts) != 2:
        raise ModelError(f"edge key {quote(key)} is not a pair of vertices")
    return parts[0], parts[1]


def _edge(attrs: Any, where: str) -> dict[str, Any]:
    """An edge's attributes (an object; null is none)."""
    if attrs is None:
        return {}
    if not isinstance(attrs, dict):
        raise ModelError(f"{where}: attributes must be an object, got {type(attrs).__name__}")
    return attrs


def read(path: Path) -> Drawing:
    """Read a COMPAS Graph or Mesh JSON file into a :class:`~funicular.io.importers.Drawing`."""
    doc = read_json(path, "COMPAS JSON")
    if not isinstance(doc, dict) or doc.get("dtype") not in (GRAPH, MESH):
        got = doc.get("dtype") if isinstance(doc, dict) else type(doc).__name__
        raise ModelError(
            f"expected a COMPAS Graph or Mesh document ('dtype' {GRAPH!r} or {MESH!r}), "
            f"got {quote(got)}"
        )
    body = doc.get("data")
    if not isinstance(body, dict):
        raise ModelError("the COMPAS document has no 'data' object")
    is_mesh = doc["dtype"] == MESH
    node_table = body.get("vertex" if is_mesh else "node")
    if not isinstance(node_table, dict) or not node_table:
        raise ModelError(
            f"the COMPAS {'Mesh has no vertices' if is_mesh else 'Graph has no nodes'}"
        )
    defaults = _table(
        body,
        "default_vertex_attributes" if is_mesh else "default_node_attributes",
        "the default attributes",
    )
    keys = list(node_table)
    index = {str(k): t for t, k in enumerate(keys)}
    vertices = []
    drawing = Drawing(vertices=np.zeros((0, 3)))
    for t, key in enumerate(keys):
        attrs = node_table[key] or {}
        if not isinstance(attrs, dict):
            raise ModelError(f"node {_name(key)}: attributes must be an object")
        vertices.append(_xyz(attrs, defaults, _name(key)))
        va = _node_attributes(attrs, _name(key))
        if va:
            drawing.vertices_attributes[t] = va

    def node(key: Any, where: str) -> int:
        if not isinstance(key, (str, int)) or str(key) not in index:
            raise ModelError(f"{where} refers to node {quote(key)}, which does not exist")
        return index[str(key)]

    edge_attrs: list[tuple[int, int, dict[str, Any]]] = []
    if is_mesh:
        faces = _table(body, "face", "'face'")
        for fkey, face in faces.items():
            if not isinstance(face, list) or len(face) < 3:
                raise ModelError(f"face {_name(fkey)}: needs 3 or more vertices")
            drawing.faces.append(tuple(node(v, f"face {_name(fkey)}") for v in face))
        for ekey, attrs in _table(body, "edgedata", "'edgedata'").items():
            u, v = _edge_key(ekey)
            where = f"edge {_name(ekey)}"
            edge_attrs.append((node(u, where), node(v, where), _edge(attrs, where)))
    else:
        for u, row in _table(body, "edge", "'edge'").items():
            if not isinstance(row, dict):
                raise ModelError(f"edges of node {_name(u)}: must be an object")
            for v, attrs in row.items():
                where = f"edge ({_name(u)}, {_name(v)})"
                edge_attrs.append((node(u, where), node(v, where), _edge(attrs, where)))
        faces = _table(body, "attributes", "'attributes'").get("faces") or []
        if not isinstance(faces, list):
            raise ModelError(f"'faces' must be a list, got {type(faces).__name__}")
        for f, face in enumerate(faces):
            if not isinstance(face, list) or len(face) < 3:
                raise ModelError(f"face {f}: needs 3 or more vertices")
            drawing.faces.append(tuple(node(v, f"face {f}") for v in face))
    if is_mesh:
        # a Mesh's springs are its faces' edges; edge data (in index order) gives their attributes
        listed = {(min(u, v), max(u, v)) for u, v, _ in edge_attrs}
        for u, v in sorted(_face_edges(drawing.faces) - listed):
            edge_attrs.append((u, v, {"index": len(edge_attrs) + len(drawing.faces) ** 2}))
    if edge_attrs:

        def position(e: int) -> float:
            at = edge_attrs[e][2].get("index", e)
            return float(at) if is_number(at) and np.isfinite(at) else float(e)

        order = sorted(range(len(edge_attrs)), key=position)
        for e in order:
            u, v, attrs = edge_attrs[e]
            drawing.lines.append((u, v))
            drawing.lines_layers.append("")
            drawing.lines_labels.append(f"edge ({_name(keys[u])}, {_name(keys[v])})")
            drawing.lines_attributes.append(
                {
                    k: attrs[k]
                    for k in (
                        "rest_length",
                        "stiffness",
                        "EA",
                        "force_density",
                        "behavior",
                        "group",
                    )
                    if k in attrs
                }
            )
    drawing.vertices = np.array(vertices, float).reshape(-1, 3)
    attributes = _table(body, "attributes", "'attributes'")
    if isinstance(attributes.get("units"), dict):
        drawing.units = {
            text(k, "'units'"): text(v, f"'units' {quote(k)}")
            for k, v in attributes["units"].items()
        }
    drawing.name = text(attributes.get("name") or "", "'name'")
    if not drawing.lines and not drawing.faces:
        raise ModelError("the COMPAS document has no edges or faces to make springs of")
    return drawing
