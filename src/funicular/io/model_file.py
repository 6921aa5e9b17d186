"""The model file (``funicular-model`` version 1): JSON in, :class:`~funicular.model.Model` out.

Contract (fields are added, never renamed; see the README)::

    {"format": "funicular-model", "version": 1, "name": str, "units": {...},
     "gravity": [gx, gy, gz],
     "particles": [{"position": [x, y, z], "mass": m, "fixed": bool | [bx, by, bz]}],
     "springs": [{"ends": [i, j], "stiffness": k | "EA": EA | "force_density": q,
                  "rest_length": L, "damping": c, "behavior": str, "group": str}],
     "loads": [{"particle": i, "force": [fx, fy, fz]}],
     "faces": [[i, j, k, ...]]}

Reading is a loop of named steps, one per part of the document (header,
units, gravity, particles, springs, loads, faces); each checks its part with
:mod:`funicular._validate` and names the item it refuses. The model checks
the whole afterwards (:meth:`~funicular.model.Model.validate`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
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
from ..errors import ModelError
from ..model import BEHAVIORS, DEFAULT_GRAVITY, DEFAULT_UNITS, Model
from .atomic import write_json_atomic

__all__ = [
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "model_document",
    "model_from_document",
    "read_json",
    "read_model",
    "write_model",
]

MODEL_FORMAT, MODEL_VERSION = "funicular-model", 1


def read_json(path: str | os.PathLike, what: str) -> Any:
    """Read a JSON file, turning every failure into a :class:`ModelError`."""
    try:
        content = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ModelError(f"cannot read {what} file {str(path)!r}: {reason}") from None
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
    """Read a model file; every problem is a :class:`ModelError` naming the file and item."""
    doc = read_json(path, "model")
    try:
        return model_from_document(doc)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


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
    return doc


def _particles_entries(model: Model) -> list[dict[str, Any]]:
    entries = []
    for i in range(model.n_particles):
        fx = model.fixed[i]
        entries.append(
            {
                "position": model.positions[i].tolist(),
                "mass": float(model.masses[i]),
                "fixed": bool(fx[0]) if fx.all() or not fx.any() else fx.tolist(),
            }
        )
    return entries


def _springs_entries(model: Model) -> list[dict[str, Any]]:
    entries = []
    k, ea, q = model.springs_stiffness, model.springs_EA, model.springs_force_density
    for s in range(model.n_springs):
        entry: dict[str, Any] = {"ends": model.springs_ends[s].tolist()}
        if not np.isnan(q[s]):
            entry["force_density"] = float(q[s])
        elif np.isnan(ea[s]):
            entry["stiffness"] = float(k[s])
        else:
            entry["EA"] = float(ea[s])
        if np.isnan(q[s]):
            entry["rest_length"] = float(model.springs_rest_lengths[s])
        entry["damping"] = float(model.springs_damping[s])
        entry["behavior"] = BEHAVIORS[int(model.springs_behavior[s])]
        if model.springs_groups[s]:
            entry["group"] = model.springs_groups[s]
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
    return Model(**arguments)


def _header(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    fmt = doc.get("format")
    if fmt != MODEL_FORMAT:
        raise ModelError(f"'format' must be {MODEL_FORMAT!r}, got {fmt!r}")
    version = doc.get("version")
    if not is_number(version) or version != MODEL_VERSION:
        raise ModelError(
            f"unsupported model file version {version!r}; this funicular reads version 1"
        )
    name = doc.get("name", "")
    return {"name": text("" if name is None else name, "'name'")}


def _units(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    units = doc.get("units", DEFAULT_UNITS)
    if not isinstance(units, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in units.items()
    ):
        raise ModelError(f"'units' must map quantity names to unit names, got {units!r}")
    return {"units": {**DEFAULT_UNITS, **units}}


def _gravity(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    return {"gravity": vec3(doc.get("gravity", list(DEFAULT_GRAVITY)), "'gravity'")}


def _list(doc: dict[str, Any], key: str, default: Any) -> list[Any]:
    value = doc.get(key, default)
    if not isinstance(value, list):
        raise ModelError(f"{key!r} must be a list, got {type(value).__name__}")
    return value


def _entry(value: Any, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ModelError(f"{what}: must be an object, got {value!r}")
    return value


def _particles(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    particles = _list(doc, "particles", None)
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
                f"particle {i}: mass must be a finite number >= 0, got {p.get('mass')!r}"
            )
        masses[i] = mass
        fixed[i] = axes_mask(p.get("fixed", False), f"particle {i}")
    return {"positions": positions, "masses": masses, "fixed": fixed}


def _springs(doc: dict[str, Any], so_far: dict[str, Any]) -> dict[str, Any]:
    springs = _list(doc, "springs", [])
    n, m = len(so_far["positions"]), len(springs)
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
                f"spring {s}: unknown behavior {b!r}; expected one of "
                + ", ".join(repr(x) for x in BEHAVIORS)
            )
        out["springs_behavior"][s] = BEHAVIORS.index(b)
        g = sp.get("group", "")
        if not isinstance(g, str):
            raise ModelError(f"spring {s}: 'group' must be a string, got {g!r}")
        out["springs_groups"][s] = g
    return out


def _spring_ends(sp: dict[str, Any], s: int, n: int) -> list[int]:
    e = sp.get("ends")
    if not isinstance(e, list) or len(e) != 2:
        raise ModelError(f"spring {s}: 'ends' must be two particle indices, got {e!r}")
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


def _faces(doc: dict[str, Any], _: dict[str, Any]) -> dict[str, Any]:
    faces = []
    for f, face in enumerate(_list(doc, "faces", [])):
        if not isinstance(face, list):
            raise ModelError(f"face {f}: must be a list of particle indices, got {face!r}")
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
