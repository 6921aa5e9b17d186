"""The model file (``funicular-model`` version 1): JSON in, :class:`~funicular.model.Model` out.

Contract (fields are added, never renamed; see the README)::

    {"format": "funicular-model", "version": 1, "name": str, "units": {...},
     "gravity": [gx, gy, gz],
     "particles": [{"position": [x, y, z], "mass": m, "fixed": bool | [bx, by, bz]}],
     "springs": [{"ends": [i, j], "stiffness": k | "EA": EA | "force_density": q,
                  "rest_length": L, "damping": c, "behavior": str, "group": str}],
     "loads": [{"particle": i, "force": [fx, fy, fz]}],
     "faces": [[i, j, k, ...]],
     "hinges": [{"particles": [i, j, k, l], "stiffness": k, "rest_angle": a}],
     "rigid_links": [{"ends": [i, j], "length": L}]}

(``hinges`` and ``rigid_links`` are optional: ``docs/elements.md``.)

Reading is a loop of named steps, one per part of the document (header,
units, gravity, particles, springs, loads, faces); each checks its part with
:mod:`funicular._validate` and names the item it refuses. The model checks
the whole afterwards (:meth:`~funicular.model.Model.validate`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from .._validate import (
    add_load,
    axes_mask,
    force_density_exclusive,
    index,
    is_number,
    number,
    text,
    vec3,
)
from ..errors import ModelError, quote
from ..model import BEHAVIORS, DEFAULT_GRAVITY, DEFAULT_UNITS, Model
from .atomic import write_json_atomic
from .reading import MODEL_LIMIT, read_text

__all__ = [
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "model_document",
    "model_from_document",
    "loaded",
    "read_json",
    "read_model",
    "write_model",
]

MODEL_FORMAT, MODEL_VERSION = "funicular-model", 1


def read_json(path: str | os.PathLike, what: str, limit: int = MODEL_LIMIT) -> Any:
    """Read a JSON file, turning every failure into a :class:`ModelError`.

    The file is read by :func:`~funicular.io.reading.read_text`: a regular file of
    at most ``limit`` bytes (``what`` names its kind in messages).
    """
    content = read_text(path, what, limit)
    try:
        return json.loads(content, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise ModelError(
            f"{path} is not valid JSON: line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    except (ValueError, RecursionError) as exc:
        raise ModelError(f"{path} is not valid JSON: {exc}") from None


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number")


def read_model(path: str | os.PathLike) -> Model:
    """Read a model file; every problem is a :class:`ModelError` naming the file and item.

    A model file with no particles is refused (see :func:`loaded`).
    """
    doc = read_json(path, "model")
    try:
        return loaded(model_from_document(doc))
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


def loaded(model: Model) -> Model:
    """``model`` as read from a file, refused when it has no particles.

    A file is read to be solved, simulated, exported or changed, and none of
    these has anything to do without particles: every command refuses such a
    file the same way, at load. (A model built in code, or a drawing in the live
    viewer, may start empty.)
    """
    if model.n_particles == 0:
        raise ModelError("the model has no particles")
    return model


def write_model(path: str | os.PathLike, model: Model) -> None:
    """Write the model file atomically (temporary file, then rename)."""
    write_json_atomic(path, model_document(model))


# ------------------------------------------------------------------ writing
def model_document(model: Model) -> dict[str, Any]:
    """``model`` as a ``funicular-model`` version 1 document."""
    doc: dict[str, Any] = {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "name": model.name,
        "units": dict(model.units),
        "gravity": model.gravity.tolist(),
        "particles": _particles_entries(model),
        "springs": _springs_entries(model),
        "loads": [
            {"particle": int(i), "force": model.loads[i].tolist()}
            for i in np.flatnonzero(np.any(model.loads != 0, axis=1))
        ],
    }
    if model.faces:
        doc["faces"] = [list(f) for f in model.faces]
    doc.update(_element_entries(model))
    from ..elements import own_sets  # here: a plain model loads no kind

    if own_sets(model):  # optional blocks: rods that bend, joints
        from ..elements.rod_blocks import file_blocks

        doc.update(file_blocks(model))
    return doc


def _particles_entries(model: Model) -> list[dict[str, Any]]:
    fixed = model.fixed
    uniform = fixed.all(axis=1) | ~fixed.any(axis=1)  # all or no axes: one bool
    flags = [
        bool(row[0]) if same else row
        for row, same in zip(fixed.tolist(), uniform.tolist(), strict=True)
    ]
    return [
        {"position": p, "mass": mass, "fixed": f}
        for p, mass, f in zip(model.positions.tolist(), model.masses.tolist(), flags, strict=True)
    ]


def _springs_entries(model: Model) -> list[dict[str, Any]]:
    k, ea, q = model.springs_stiffness, model.springs_EA, model.springs_force_density
    is_q, is_ea = ~np.isnan(q), ~np.isnan(ea)
    law_key = np.where(is_q, "force_density", np.where(is_ea, "EA", "stiffness")).tolist()
    law = np.where(is_q, q, np.where(is_ea, ea, k)).tolist()
    rest = model.springs_rest_lengths.tolist()
    behavior = [BEHAVIORS[b] for b in model.springs_behavior.tolist()]
    entries = []
    for ends, key, value, has_q, length, damping, kind, group in zip(
        model.springs_ends.tolist(),
        law_key,
        law,
        is_q.tolist(),
        rest,
        model.springs_damping.tolist(),
        behavior,
        model.springs_groups.tolist(),
        strict=True,
    ):
        entry: dict[str, Any] = {"ends": ends, key: value}
        if not has_q:
            entry["rest_length"] = length
        entry["damping"] = damping
        entry["behavior"] = kind
        if group:
            entry["group"] = group
        entries.append(entry)
    return entries


# ------------------------------------------------------------------ reading
def model_from_document(doc: Any) -> Model:
    """Build a model from a ``funicular-model`` document; raise :class:`ModelError`.

    Each step reads one part of the document into the model's constructor
    arguments (the later steps see the earlier ones': the springs need n).
    """
    if not isinstance(doc, dict):
        raise ModelError(f"a model file must hold a JSON object, got {type(doc).__name__}")
    arguments: dict[str, Any] = {}
    for step in _STEPS:
        arguments.update(step(doc, arguments))
    model = _element_blocks(doc, Model(**arguments))
    if "rods" in doc or "joints" in doc:  # optional blocks: rods that bend, their joints
        from ..elements.rod_blocks import with_file_blocks

        model = with_file_blocks(model, doc)
    return model


def _element_blocks(doc: dict[str, Any], model: Model) -> Model:
    """``model`` with the optional blocks of further element kinds (hinges, rigid links)."""
    if "hinges" not in doc and "rigid_links" not in doc:
        return model
    from ..elements import with_elements
    from ..elements.hinges import hinges_from_block
    from ..elements.rigid import links_from_block

    sets = []
    if "hinges" in doc:
        sets.append(hinges_from_block(_list(doc, "hinges", []), model.n_particles))
    if "rigid_links" in doc:
        sets.append(links_from_block(_list(doc, "rigid_links", []), model.positions))
    sets = [s for s in sets if len(s)]
    return with_elements(model, *sets) if sets else model


def _element_entries(model: Model) -> dict[str, list[dict[str, Any]]]:
    """The blocks of ``model``'s hinges and rigid links (none where it has none)."""
    from ..elements import own_sets  # here: a plain model loads no kind

    if not own_sets(model):  # springs only: no kind module to load
        return {}
    from ..elements import element_sets
    from ..elements.hinges import Hinges, hinges_block
    from ..elements.rigid import RigidLinks, links_block

    out: dict[str, list[dict[str, Any]]] = {}
    for s in element_sets(model):
        if isinstance(s, Hinges):
            out.setdefault("hinges", []).extend(hinges_block(s))
        elif isinstance(s, RigidLinks):
            out.setdefault("rigid_links", []).extend(links_block(s))
    return out


def _header(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    fmt = doc.get("format")
    if fmt != MODEL_FORMAT:
        raise ModelError(f"'format' must be {MODEL_FORMAT!r}, got {quote(fmt)}")
    version = doc.get("version")
    if not is_number(version) or version != MODEL_VERSION:
        raise ModelError(
            f"unsupported model file version {quote(version)}; this funicular reads version 1"
        )
    name = doc.get("name", "")
    return {"name": text("" if name is None else name, "'name'")}


def _units(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    units = doc.get("units", DEFAULT_UNITS)
    if not isinstance(units, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in units.items()
    ):
        raise ModelError(f"'units' must map quantity names to unit names, got {quote(units)}")
    return {"units": {**DEFAULT_UNITS, **units}}


def _gravity(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    return {"gravity": vec3(doc.get("gravity", list(DEFAULT_GRAVITY)), "'gravity'")}


def _list(doc: dict[str, Any], key: str, default: Any) -> list[Any]:
    value = doc.get(key, default)
    if not isinstance(value, list):
        raise ModelError(f"{quote(key)} must be a list, got {type(value).__name__}")
    return value


def _entry(value: Any, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ModelError(f"{what}: must be an object, got {quote(value)}")
    return value


# The fast readers below take a whole part of the document at once when every entry is
# of the plain kind the writer makes (numbers where numbers go, no surprises); they
# return None otherwise, and the entry-by-entry readers after them run instead — they
# give the same arrays, and on bad input the message naming the entry. A fast reader
# never accepts what the entry-by-entry one refuses.

_MISSING = object()
_NUMBERS = {int, float}


def _numbers(values: list[Any]) -> np.ndarray | None:
    """``values`` as a float array when each is a finite JSON number (not a bool), else None."""
    if not set(map(type, values)) <= _NUMBERS:
        return None
    try:
        out = np.array(values, dtype=float)
    except OverflowError:  # an integer beyond float's range
        return None
    return out if np.isfinite(out).all() else None


def _vectors(values: list[Any], size: int, kinds: set[type]) -> list[Any] | None:
    """The items of ``values`` (lists of ``size`` items of ``kinds``) flattened, else None."""
    if set(map(type, values)) != {list} or set(map(len, values)) != {size}:
        return None
    flat = [v for item in values for v in item]
    return flat if set(map(type, flat)) <= kinds else None


def _particles_fast(particles: list[Any]) -> dict[str, Any] | None:
    n = len(particles)
    if n == 0 or set(map(type, particles)) != {dict}:
        return None
    flat = _vectors([p.get("position", _MISSING) for p in particles], 3, _NUMBERS)
    positions = None if flat is None else _numbers(flat)
    masses = _numbers([p.get("mass", 1.0) for p in particles])
    if positions is None or masses is None or (masses < 0).any():
        return None
    flags = [p.get("fixed", False) for p in particles]
    kinds = set(map(type, flags))
    if kinds == {bool}:
        fixed = np.repeat(np.array(flags, bool)[:, None], 3, axis=1)
    else:
        if not kinds <= {bool, list}:
            return None
        rows = [[f] * 3 if type(f) is bool else f for f in flags]
        flat_flags = _vectors(rows, 3, {bool})
        if flat_flags is None:
            return None
        fixed = np.array(flat_flags, bool).reshape(n, 3)
    return {"positions": positions.reshape(n, 3), "masses": masses, "fixed": fixed}


def _particles(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    particles = _list(doc, "particles", None)
    fast = _particles_fast(particles)
    if fast is not None:
        return fast
    n = len(particles)
    positions = np.zeros((n, 3))
    masses = np.ones(n)
    fixed = np.zeros((n, 3), bool)
    for i, item in enumerate(particles):
        p = _entry(item, f"particle {i}")
        if "position" not in p:
            raise ModelError(f"particle {i}: missing 'position'")
        positions[i] = vec3(p["position"], f"particle {i}: position")
        mass = number(p.get("mass", 1.0), f"particle {i}: mass")
        if mass < 0:
            raise ModelError(
                f"particle {i}: mass must be a finite number >= 0, got {quote(p.get('mass'))}"
            )
        masses[i] = mass
        fixed[i] = axes_mask(p.get("fixed", False), f"particle {i}")
    return {"positions": positions, "masses": masses, "fixed": fixed}


def _springs_fast(springs: list[Any], n: int) -> dict[str, Any] | None:
    """Springs given by stiffness or EA (force-density ones go entry by entry)."""
    m = len(springs)
    if m == 0 or set(map(type, springs)) != {dict}:
        return None
    flat = _vectors([sp.get("ends", _MISSING) for sp in springs], 2, {int})
    if flat is None:
        return None
    try:
        ends = np.array(flat, dtype=np.int64).reshape(m, 2)
    except OverflowError:
        return None
    if ends.min() < 0 or ends.max() >= n or any("force_density" in sp for sp in springs):
        return None
    has_k = np.array(["stiffness" in sp for sp in springs])
    has_ea = np.array(["EA" in sp for sp in springs])
    if (has_k == has_ea).any():
        return None
    out: dict[str, Any] = {"springs_ends": ends, "springs_force_density": np.full(m, np.nan)}
    for key, field, given in (
        ("stiffness", "springs_stiffness", has_k),
        ("EA", "springs_EA", has_ea),
    ):
        column = np.full(m, np.nan)
        if given.any():
            values = _numbers([sp[key] for sp in springs if key in sp])
            if values is None:
                return None
            column[given] = values
        out[field] = column
    rest = [sp.get("rest_length") for sp in springs]
    rest_given = np.array([r is not None for r in rest])
    out["springs_rest_lengths"] = np.full(m, np.nan)
    if rest_given.any():
        values = _numbers([r for r in rest if r is not None])
        if values is None:
            return None
        out["springs_rest_lengths"][rest_given] = values
    damping = _numbers([sp.get("damping", 0.0) for sp in springs])
    if damping is None:
        return None
    out["springs_damping"] = damping
    behaviors = [sp.get("behavior", "elastic") for sp in springs]
    if set(map(type, behaviors)) != {str} or not set(behaviors) <= set(BEHAVIORS):
        return None
    code = {name: i for i, name in enumerate(BEHAVIORS)}
    out["springs_behavior"] = np.array([code[b] for b in behaviors], np.int8)
    groups = [sp.get("group", "") for sp in springs]
    if set(map(type, groups)) != {str}:
        return None
    out["springs_groups"] = np.array(groups, dtype=object)
    return out


def _springs(doc: dict[str, Any], so_far: dict[str, Any]) -> dict[str, Any]:
    springs = _list(doc, "springs", [])
    n, m = len(so_far["positions"]), len(springs)
    fast = _springs_fast(springs, n)
    if fast is not None:
        return fast
    out: dict[str, Any] = {
        "springs_ends": np.zeros((m, 2), np.int64),
        "springs_stiffness": np.full(m, np.nan),
        "springs_EA": np.full(m, np.nan),
        "springs_force_density": np.full(m, np.nan),
        "springs_rest_lengths": np.full(m, np.nan),
        "springs_damping": np.zeros(m),
        "springs_behavior": np.zeros(m, np.int8),
        "springs_groups": np.full(m, "", dtype=object),
    }
    for s, item in enumerate(springs):
        sp = _entry(item, f"spring {s}")
        out["springs_ends"][s] = _spring_ends(sp, s, n)
        key, value = _spring_law(sp, s)
        out[key][s] = value
        if sp.get("rest_length") is not None:
            out["springs_rest_lengths"][s] = number(sp["rest_length"], f"spring {s}: rest length")
        out["springs_damping"][s] = number(sp.get("damping", 0.0), f"spring {s}: damping")
        b = sp.get("behavior", "elastic")
        if not isinstance(b, str) or b not in BEHAVIORS:
            raise ModelError(
                f"spring {s}: unknown behavior {quote(b)}; expected one of "
                + ", ".join(repr(x) for x in BEHAVIORS)
            )
        out["springs_behavior"][s] = BEHAVIORS.index(b)
        g = sp.get("group", "")
        if not isinstance(g, str):
            raise ModelError(f"spring {s}: 'group' must be a string, got {quote(g)}")
        out["springs_groups"][s] = g
    return out


def _spring_ends(sp: dict[str, Any], s: int, n: int) -> list[int]:
    e = sp.get("ends")
    if not isinstance(e, list) or len(e) != 2:
        raise ModelError(f"spring {s}: 'ends' must be two particle indices, got {quote(e)}")
    ends = []
    for v in e:
        i = index(v, f"spring {s}: end")
        if not 0 <= i < n:
            raise ModelError(f"spring {s}: end {i} is out of range (the model has {n} particles)")
        ends.append(i)
    return ends


def _spring_law(sp: dict[str, Any], s: int) -> tuple[str, float]:
    """Which one of stiffness, EA and force density the spring gives, and its value."""
    has_k, has_ea = "stiffness" in sp, "EA" in sp
    if "force_density" in sp:
        force_density_exclusive(
            s, {key: sp[key] for key in ("stiffness", "EA", "rest_length") if key in sp}
        )
        return "springs_force_density", number(sp["force_density"], f"spring {s}: force density")
    if has_k == has_ea:
        which = "both" if has_k else "neither"
        raise ModelError(f"spring {s}: give exactly one of 'stiffness' and 'EA', got {which}")
    if has_k:
        return "springs_stiffness", number(sp["stiffness"], f"spring {s}: stiffness")
    return "springs_EA", number(sp["EA"], f"spring {s}: EA")


def _loads(doc: dict[str, Any], so_far: dict[str, Any]) -> dict[str, Any]:
    n = len(so_far["positions"])
    loads = np.zeros((n, 3))
    for li, item in enumerate(_list(doc, "loads", [])):
        ld = _entry(item, f"load {li}")
        pi = index(ld.get("particle"), f"load {li}: particle")
        if not 0 <= pi < n:
            raise ModelError(
                f"load {li}: particle {pi} does not exist (the model has {n} particles)"
            )
        add_load(loads, pi, vec3(ld.get("force"), f"load {li}: force"), f"load {li}")
    return {"loads": loads}


def _faces_fast(listed: list[Any]) -> list[tuple[int, ...]] | None:
    if set(map(type, listed)) == {list} and {type(v) for f in listed for v in f} <= {int}:
        return list(map(tuple, listed))  # the plain kind: lists of integers
    return None


def _faces(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    listed = _list(doc, "faces", [])
    fast = _faces_fast(listed)
    if fast is not None:
        return {"faces": fast}
    faces = []
    for f, face in enumerate(listed):
        if not isinstance(face, list):
            raise ModelError(f"face {f}: must be a list of particle indices, got {quote(face)}")
        faces.append(tuple(index(v, f"face {f}: index") for v in face))
    return {"faces": faces}


_STEPS: tuple[Callable[[dict[str, Any], dict[str, Any]], dict[str, Any]], ...] = (
    _header,
    _units,
    _gravity,
    _particles,
    _springs,
    _loads,
    _faces,
)
