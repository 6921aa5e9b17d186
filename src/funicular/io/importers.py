"""Drawings into models: one reader per format, one builder for all.

A reader (``read`` in :mod:`.obj`, :mod:`.dxf`, :mod:`.compas_json`) turns a
file into a :class:`Drawing`: raw vertices, lines and faces between them,
support marks, and any spring / particle attributes the file carries. The
builder :func:`model_from_drawing` joins vertices closer than a merge
tolerance into particles, makes a spring of every line (or, for a drawing of
faces only, of every face edge), picks the supports, and gives masses and
stiffness from the options.

Attributes carried by the file (funicular's own exports write them: rest
length, stiffness or EA, behaviour, group, masses) are used unless an option
given here overrides them.

Examples
--------
>>> import numpy as np
>>> d = Drawing(vertices=np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 1.0]]),
...             lines=[(0, 1), (2, 3)])
>>> m = model_from_drawing(d, supports="boundary", line_weight=2.0, stiffness=100.0)
>>> m.n_particles, m.n_springs, m.fixed.any(axis=1).tolist()
(3, 2, [True, False, True])
>>> round(float(m.masses[1]), 6)
2.414214
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .._validate import axes_mask, index, is_number, number, text, vec3
from ..errors import ModelError, quote
from ..model import BEHAVIORS, DEFAULT_UNITS, Model
from .reading import Unreadable

__all__ = [
    "COORDINATE_BOUND",
    "Drawing",
    "SUPPORT_MODES",
    "IMPORT_FORMATS",
    "model_from_drawing",
    "read_drawing",
    "import_model",
    "vertex_coordinates",
    "faces_tributary_areas",
]

SUPPORT_MODES = ("auto", "layer", "lowest", "boundary", "none")
DEFAULT_STIFFNESS = 1e4
#: The largest magnitude a drawing's vertex coordinate may have: the vertices are
#: merged by distance, and differences and squared distances of coordinates up to this
#: stay finite (a model this large is refused later anyway, by its extent).
COORDINATE_BOUND = 1e150


def vertex_coordinates(values: Any, where: str) -> list[float]:
    """``values`` as a vertex's 3 coordinates, refused unless finite and within the bound.

    ``where`` names the vertex in the message (``"line 12"``, ``"node 7"``); the
    readers call this on every vertex they read, before the vertices are merged.

    >>> vertex_coordinates([1e308, 0, 0], "line 2")
    Traceback (most recent call last):
    ...
    funicular.errors.ModelError: line 2: vertex coordinates must be finite numbers \
within ±1e+150, got [1e+308, 0.0, 0.0]
    """
    xyz = [float(v) for v in values]
    if not all(abs(v) <= COORDINATE_BOUND for v in xyz):  # NaN fails too
        raise ModelError(
            f"{where}: vertex coordinates must be finite numbers within "
            f"±{COORDINATE_BOUND:g}, got {quote(xyz)}"
        )
    return xyz


@dataclass
class Drawing:
    """What a reader found in a file.

    Attributes
    ----------
    vertices : (p, 3) float
        Raw vertices (before merging), in file order.
    lines : list of (a, b)
        Vertex indices of each line segment.
    faces : list of tuples
        Vertex indices of each face.
    support_marks : list of int
        Vertices marked as supports (points on the support layer / group).
    lines_layers, marks_layers : list of str
        Layer (or group) of each line / support mark ('' when the format has none).
    lines_labels : list of str
        Where each line came from, for error messages (``"LINE #12"``).
    lines_attributes : list of dict
        Per-line attributes carried by the file (``rest_length``, ``stiffness``,
        ``EA``, ``behavior``, ``group``), possibly empty.
    vertices_attributes : dict
        Vertex index -> attributes (``mass``, ``fixed`` (3 bools), ``load``).
    units : dict or None
        Units recorded in the file.
    name : str
    """

    vertices: np.ndarray
    lines: list[tuple[int, int]] = field(default_factory=list)
    faces: list[tuple[int, ...]] = field(default_factory=list)
    support_marks: list[int] = field(default_factory=list)
    lines_layers: list[str] = field(default_factory=list)
    marks_layers: list[str] = field(default_factory=list)
    lines_labels: list[str] = field(default_factory=list)
    lines_attributes: list[dict[str, Any]] = field(default_factory=list)
    vertices_attributes: dict[int, dict[str, Any]] = field(default_factory=dict)
    units: dict[str, str] | None = None
    name: str = ""


def _merge(
    vertices: np.ndarray, used: np.ndarray, tolerance: float
) -> tuple[np.ndarray, np.ndarray]:
    """Cluster the used vertices closer than ``tolerance`` (single linkage).

    Returns ``particle_of (p,)`` (-1 for unused vertices) and the particles'
    positions (the first vertex of each cluster, so coordinates stay exact).
    Particles are numbered in order of their first vertex.
    """
    p = len(vertices)
    idx = np.flatnonzero(used)
    parent = np.arange(p)

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    if len(idx) > 1 and tolerance > 0:
        pairs = cKDTree(vertices[idx]).query_pairs(tolerance, output_type="ndarray")
        for a, b in idx[pairs]:
            ra, rb = root(int(a)), root(int(b))
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    elif len(idx) > 1:
        # exact coincidence only
        _, first = np.unique(vertices[idx], axis=0, return_inverse=True)
        lead: dict[int, int] = {}
        for v, g in zip(idx.tolist(), np.ravel(first).tolist(), strict=True):
            parent[v] = lead.setdefault(g, v)
    particle_of = np.full(p, -1, np.int64)
    roots = np.array([root(int(i)) for i in idx], np.int64)
    numbering: dict[int, int] = {}
    for v, r in zip(idx.tolist(), roots.tolist(), strict=True):
        particle_of[v] = numbering.setdefault(r, len(numbering))
    leads = np.array(sorted(numbering, key=numbering.get), np.int64)
    return particle_of, vertices[leads] if len(leads) else np.zeros((0, 3))


def faces_tributary_areas(positions: np.ndarray, faces: list[tuple[int, ...]]) -> np.ndarray:
    """(n,) area given to each particle: every face's area shared equally by its corners.

    A face's area is the sum of its fan triangles' areas (exact for planar
    convex faces).

    >>> import numpy as np
    >>> square = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0.0]])
    >>> faces_tributary_areas(square, [(0, 1, 2, 3)])
    array([1., 1., 1., 1.])
    """
    out = np.zeros(len(positions))
    for face in faces:
        f = np.asarray(face)
        a = positions[f[0]]
        b, c = positions[f[1:-1]] - a, positions[f[2:]] - a
        area = 0.5 * float(np.linalg.norm(np.cross(b, c), axis=1).sum())
        np.add.at(out, f, area / len(f))
    return out


def model_from_drawing(
    drawing: Drawing,
    *,
    tolerance: float = 1e-6,
    supports: str = "auto",
    supports_layer: str = "supports",
    line_weight: float | None = None,
    surface_weight: float | None = None,
    mass: float | None = None,
    stiffness: float | None = None,
    EA: float | None = None,
    behavior: str | None = None,
    units: dict[str, str] | None = None,
    name: str | None = None,
) -> Model:
    """Build a :class:`~funicular.model.Model` from a :class:`Drawing`.

    The steps, each its own function: check the options, merge the vertices
    into particles, make the springs (and faces), give the springs their values,
    read the particles' values the file carries, pick the supports, give the
    masses.

    Parameters
    ----------
    drawing : Drawing
    tolerance : float
        Vertices closer than this are one particle (model length units).
    supports : {'auto', 'layer', 'lowest', 'boundary', 'none'}
        ``layer``: the points on ``supports_layer`` (and particles the file
        marks fixed); ``lowest``: the particles at the lowest z (within the
        tolerance); ``boundary``: the ends of open lines (degree 1) and, for
        nets, the vertices of edges with one face; ``auto``: ``layer`` when the
        file marks supports, else ``lowest``.
    line_weight, surface_weight : float, optional
        Mass per unit length of the springs (half to each end) and per unit
        area of the faces (shared equally by each face's corners).
    mass : float, optional
        Mass added to every particle (default 1 when no weight is given and
        the file carries no masses, else 0).
    stiffness, EA : float, optional
        Spring stiffness k, or axial rigidity (k = EA / rest length), for every
        spring (default: what the file carries, else k = 1e4).
    behavior : str, optional
        ``elastic``, ``tension_only`` or ``compression_only`` for every spring.
    units, name : optional
        Recorded in the model (default: what the file says).
    """
    _check_options(tolerance, supports, line_weight, surface_weight, mass, stiffness, EA, behavior)
    vertices = _drawn_vertices(drawing)
    particle_of, positions = _merge(vertices, _used(drawing, len(vertices)), float(tolerance))
    ends, attrs, faces = _springs_and_faces(drawing, particle_of, vertices, tolerance)
    drawn = np.linalg.norm(positions[ends[:, 1]] - positions[ends[:, 0]], axis=1)
    values = _springs_values(attrs, drawn, stiffness, EA, behavior)
    file_mass, fixed, loads = _particles_values(drawing, particle_of, len(positions))
    _pick_supports(
        drawing, supports, supports_layer, tolerance, vertices, positions, ends, faces, fixed
    )
    masses = _masses(file_mass, positions, ends, faces, drawn, line_weight, surface_weight, mass)
    chosen_units = dict(DEFAULT_UNITS)
    chosen_units.update(drawing.units or {})
    chosen_units.update(units or {})
    return Model(
        positions=positions,
        masses=masses,
        fixed=fixed,
        loads=loads,
        springs_ends=ends,
        **values,
        faces=faces,
        name=drawing.name if name is None else name,
        units=chosen_units,
    )


def _check_options(
    tolerance: Any,
    supports: str,
    line_weight: Any,
    surface_weight: Any,
    mass: Any,
    stiffness: Any,
    EA: Any,
    behavior: Any,
) -> None:
    """Refuse an unknown support mode or behaviour and numbers out of their range."""
    if supports not in SUPPORT_MODES:
        raise ModelError(
            f"unknown support mode {quote(supports)}; use one of {', '.join(SUPPORT_MODES)}"
        )
    if not (is_number(tolerance) and np.isfinite(tolerance) and tolerance >= 0):
        raise ModelError(
            f"the merge tolerance must be a finite number >= 0, got {quote(tolerance)}"
        )
    for value, label in (
        (line_weight, "line weight"),
        (surface_weight, "surface weight"),
        (mass, "mass"),
    ):
        if value is not None and not (is_number(value) and np.isfinite(value) and value >= 0):
            raise ModelError(f"the {label} must be a finite number >= 0, got {quote(value)}")
    for value, label in ((stiffness, "stiffness"), (EA, "EA")):
        if value is not None and not (is_number(value) and np.isfinite(value) and value > 0):
            raise ModelError(f"{label} must be a finite number > 0, got {quote(value)}")
    if stiffness is not None and EA is not None:
        raise ModelError("give the stiffness or EA, not both")
    if behavior is not None and behavior not in BEHAVIORS:
        raise ModelError(
            f"unknown behavior {quote(behavior)}; expected one of {', '.join(BEHAVIORS)}"
        )


def _drawn_vertices(drawing: Drawing) -> np.ndarray:
    """The drawing's vertices (p, 3), finite, with lines or faces to make springs of."""
    vertices = np.asarray(drawing.vertices, float).reshape(-1, 3)
    inside = np.abs(vertices) <= COORDINATE_BOUND  # False for NaN
    if not inside.all():
        bad = int(np.argmax(~inside.all(axis=1)))
        vertex_coordinates(vertices[bad], f"vertex {bad}")
    if not drawing.lines and not drawing.faces:
        raise ModelError("the drawing has no lines, polylines or faces to make springs of")
    return vertices


def _used(drawing: Drawing, p: int) -> np.ndarray:
    """(p,) bool: the vertices some line or face uses (each index checked)."""
    used = np.zeros(p, bool)
    for where, items in (("line", drawing.lines), ("face", drawing.faces)):
        for k, item in enumerate(items):
            for v in item:
                if not 0 <= index(v, f"{where} {k}: vertex") < p:
                    raise ModelError(f"{where} {k}: vertex {v} does not exist ({p} vertices)")
                used[v] = True
    return used


def _springs_and_faces(
    drawing: Drawing, particle_of: np.ndarray, vertices: np.ndarray, tolerance: float
) -> tuple[np.ndarray, list[dict[str, Any]], list[tuple[int, ...]]]:
    """Springs (m, 2) from the lines (or, with no lines, the faces' edges), their file
    attributes, and the faces in particle indices; a repeated pair is one spring."""
    lines_attrs = drawing.lines_attributes or [{} for _ in drawing.lines]
    labels = drawing.lines_labels or [f"line {k}" for k in range(len(drawing.lines))]
    pairs: list[tuple[int, int]] = []
    attrs: list[dict[str, Any]] = []
    seen: set[tuple[int, int]] = set()

    def add(i: int, j: int, attributes: dict[str, Any], label: str) -> None:
        key = (min(i, j), max(i, j))
        if key not in seen:
            seen.add(key)
            pairs.append((i, j))
            attrs.append({**attributes, "label": label})

    for k, (a, b) in enumerate(drawing.lines):
        i, j = int(particle_of[a]), int(particle_of[b])
        if i == j:
            length = float(np.linalg.norm(vertices[b] - vertices[a]))
            raise ModelError(
                f"{labels[k]} has zero length ({length:.3g}; its ends merge within the "
                f"tolerance {tolerance:g})"
            )
        add(i, j, lines_attrs[k] if k < len(lines_attrs) else {}, labels[k])
    faces: list[tuple[int, ...]] = []
    for f, face in enumerate(drawing.faces):
        mapped = [int(particle_of[v]) for v in face]
        cleaned = (
            [v for t, v in enumerate(mapped) if v != mapped[t - 1]] if len(mapped) > 1 else mapped
        )
        if len(set(cleaned)) < 3:
            raise ModelError(
                f"face {f} has fewer than 3 distinct corners after merging "
                f"(tolerance {tolerance:g})"
            )
        faces.append(tuple(cleaned))
        if not drawing.lines:
            for t in range(len(cleaned)):
                add(cleaned[t], cleaned[(t + 1) % len(cleaned)], {}, f"edge {t} of face {f}")
    return np.array(pairs, np.int64).reshape(-1, 2), attrs, faces


def _springs_values(
    attrs: list[dict[str, Any]],
    drawn: np.ndarray,
    stiffness: float | None,
    EA: float | None,
    behavior: str | None,
) -> dict[str, Any]:
    """Rest lengths, stiffness, EA or force density, behaviours and groups: the options,
    else what the file carries (each value checked, naming its line), else the drawn
    length and k = 1e4. A force-density spring keeps no rest length."""
    m = len(attrs)
    rest = drawn.copy()
    laws = {key: np.full(m, np.nan) for key in ("stiffness", "EA", "force_density")}
    behaviors, groups = [], []
    for s, a in enumerate(attrs):
        label = a["label"]
        if stiffness is not None or EA is not None:
            key, value = ("stiffness", stiffness) if stiffness is not None else ("EA", EA)
        else:
            key = next((k for k in ("force_density", "EA", "stiffness") if k in a), "")
            value = number(a[key], f"{label}: {key}") if key else DEFAULT_STIFFNESS
            key = key or "stiffness"
        laws[key][s] = value
        if key == "force_density":
            rest[s] = 0.0
        elif a.get("rest_length") is not None:
            rest[s] = number(a["rest_length"], f"{label}: rest_length")
        chosen = behavior if behavior is not None else a.get("behavior", "elastic")
        if chosen not in BEHAVIORS:
            raise ModelError(
                f"{label}: unknown behavior {quote(chosen)}; expected one of "
                + ", ".join(repr(b) for b in BEHAVIORS)
            )
        behaviors.append(chosen)
        groups.append(text(a.get("group", ""), f"{label}: group"))
    return {
        "springs_stiffness": laws["stiffness"],
        "springs_EA": laws["EA"],
        "springs_force_density": laws["force_density"],
        "springs_rest_lengths": rest,
        "springs_behavior": behaviors,
        "springs_groups": groups,
    }


def _particles_values(
    drawing: Drawing, particle_of: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masses (NaN where not given), restraints and point loads the file carries."""
    file_mass = np.full(n, np.nan)
    fixed = np.zeros((n, 3), bool)
    loads = np.zeros((n, 3))
    for v, a in drawing.vertices_attributes.items():
        i = int(particle_of[v]) if 0 <= v < len(particle_of) else -1
        if i < 0:
            continue
        if "mass" in a:
            file_mass[i] = number(a["mass"], f"vertex {v}: mass")
        if "fixed" in a:
            fixed[i] |= axes_mask(a["fixed"], f"vertex {v}")
        if "load" in a:
            loads[i] = vec3(a["load"], f"vertex {v}: load")
    return file_mass, fixed, loads


def _pick_supports(
    drawing: Drawing,
    supports: str,
    supports_layer: str,
    tolerance: float,
    vertices: np.ndarray,
    positions: np.ndarray,
    ends: np.ndarray,
    faces: list[tuple[int, ...]],
    fixed: np.ndarray,
) -> None:
    """Restrain (in ``fixed``, in place) the particles the support mode picks."""
    marks = []
    for t, v in enumerate(drawing.support_marks):
        layer = drawing.marks_layers[t] if t < len(drawing.marks_layers) else ""
        if layer and supports_layer and layer.lower() != supports_layer.lower():
            continue
        marks.append(v)
    mode = supports
    if mode == "auto":
        mode = "layer" if marks or fixed.any() else "lowest"
    if mode == "layer":
        if not marks and not fixed.any():
            raise ModelError(f"no support points on layer {quote(supports_layer)} in the drawing")
        if marks:
            _fix_marks(drawing, marks, tolerance, vertices, positions, fixed)
    elif mode == "lowest":
        z = positions[:, 2]
        fixed[z <= z.min() + tolerance] = True
    elif mode == "boundary":
        boundary = _boundary(ends, faces, len(positions))
        if not boundary.any():
            raise ModelError(
                "the drawing has no boundary: no open line ends and no free face edges"
            )
        fixed[boundary] = True
    elif mode == "none":
        fixed[:] = False


def _fix_marks(
    drawing: Drawing,
    marks: list[int],
    tolerance: float,
    vertices: np.ndarray,
    positions: np.ndarray,
    fixed: np.ndarray,
) -> None:
    """Restrain the particle at each support mark (on the axes the file gives, else all)."""
    for v in marks:
        if not 0 <= index(v, "support mark") < len(vertices):
            raise ModelError(f"support mark {v} is not a vertex ({len(vertices)} vertices)")
    dist, nearest = cKDTree(positions).query(vertices[marks])
    far = np.flatnonzero(dist > max(tolerance, 0.0))
    if far.size:
        v = marks[int(far[0])]
        raise ModelError(
            f"support point {vertices[v].tolist()} is not at a line end or corner "
            f"(nearest particle {dist[far[0]]:.3g} away, tolerance {tolerance:g})"
        )
    for v, i in zip(marks, nearest.tolist(), strict=True):
        axes = drawing.vertices_attributes.get(v, {}).get("fixed")
        fixed[i] |= True if axes is None else axes_mask(axes, f"vertex {v}")


def _boundary(ends: np.ndarray, faces: list[tuple[int, ...]], n: int) -> np.ndarray:
    """(n,) bool: open line ends (degree 1) and the corners of edges with one face."""
    boundary = np.bincount(ends.ravel(), minlength=n) == 1
    count: dict[tuple[int, int], int] = {}
    for face in faces:
        for t in range(len(face)):
            i, j = face[t], face[(t + 1) % len(face)]
            key = (min(i, j), max(i, j))
            count[key] = count.get(key, 0) + 1
    for (i, j), c in count.items():
        if c == 1:
            boundary[[i, j]] = True
    return boundary


def _masses(
    file_mass: np.ndarray,
    positions: np.ndarray,
    ends: np.ndarray,
    faces: list[tuple[int, ...]],
    drawn: np.ndarray,
    line_weight: float | None,
    surface_weight: float | None,
    mass: float | None,
) -> np.ndarray:
    """(n,) masses: ``mass`` (or the file's, else 1) plus the line and surface weights."""
    n = len(positions)
    if mass is not None:
        masses = np.full(n, float(mass))
    elif line_weight is not None or surface_weight is not None:
        masses = np.zeros(n)
    else:
        masses = np.where(np.isnan(file_mass), 1.0, file_mass)
    if line_weight:
        half = 0.5 * line_weight * drawn
        masses += np.bincount(ends[:, 0], weights=half, minlength=n)
        masses += np.bincount(ends[:, 1], weights=half, minlength=n)
    if surface_weight:
        masses += surface_weight * faces_tributary_areas(positions, faces)
    return masses


IMPORT_FORMATS = {".obj": "obj", ".dxf": "dxf", ".json": "compas"}


def read_drawing(path: str | os.PathLike, fmt: str | None = None) -> Drawing:
    """Read ``path`` (OBJ, DXF or COMPAS JSON, by ``fmt`` or suffix) into a :class:`Drawing`.

    Each reader reads the file through :mod:`funicular.io.reading` (a regular file
    of bounded size) and checks every vertex with :func:`vertex_coordinates`.
    """
    name = os.fspath(path)  # as given: Path("") would be the current folder
    key = (fmt or IMPORT_FORMATS.get(Path(name).suffix.lower(), "")).lower()
    if key not in ("obj", "dxf", "compas"):
        raise ModelError(
            f"cannot import {quote(str(name), 200)}: give fmt obj, dxf or compas "
            "(or a file ending .obj, .dxf or .json)"
        )
    from importlib import import_module

    module = import_module(f"{__package__}.{'compas_json' if key == 'compas' else key}")
    try:
        return module.read(name)
    except Unreadable:
        raise  # its message names the file
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


def import_model(path: str | os.PathLike, *, fmt: str | None = None, **options: Any) -> Model:
    """Read a drawing file and build a model (see :func:`model_from_drawing` for ``options``)."""
    drawing = read_drawing(path, fmt)
    try:
        return model_from_drawing(drawing, **options)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None
