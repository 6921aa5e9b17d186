"""The result file (``funicular-result`` version 1).

Contract (fields are added, never renamed)::

    {"format": "funicular-result", "version": 1,
     "converged": bool, "iterations": int,
     "residual": float,            # largest out-of-balance force
     "relative_residual": float,   # residual / total applied load
     "particles": [{"position": [x, y, z], "reaction": [rx, ry, rz]}, ...],
     "springs": [{"force": f, "length": l, "state": "tension"|"compression"|"slack"}, ...],
     "rods": [{"moments": [M1, M2], "torque": T, "stress": s}, ...],  # where there are
     "joints": [{"moment": M}, ...],                                   # (docs/elements.md)
     "reason": str, "stable": bool | null, "stability": str, "energy": float,
     "least_energy": bool,         # the answer is provably the equilibrium of least energy
     "method": str,                # newton, convex or auto
     "energy_bound": float|null,   # the convex minimum: no equilibrium has less energy
     "certificate": str,           # what that bound proves, in words
     "stopped_by": str, "seconds": float, "backend": str, ...   # the rest of the report
     "units": {...}, "name": str,
     "model": {...}}               # the model file it came from, so exports need nothing else

Particles and springs are in the model's order. A solver's result
(:class:`funicular.results.Result`) writes its report's fields
(:meth:`~funicular.results.Result.to_dict`) at the top level and its state as the
particles and springs.
"""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np

from .._validate import vec3
from ..analysis import (
    load_scale,
    particles_reactions,
    particles_residuals,
    springs_forces,
    springs_lengths,
    springs_states,
)
from ..errors import ModelError, quote
from ..model import Model, check_positions
from .atomic import write_json_atomic
from .model_file import loaded, model_document, model_from_document, read_json

__all__ = [
    "RESULT_FORMAT",
    "result_document",
    "write_result",
    "read_result",
    "load_model_or_result",
    "load_target",
]

RESULT_FORMAT, RESULT_VERSION = "funicular-result", 1


class StateResult(NamedTuple):
    """A result of any state (a time step, a live form), in the shape a result file needs."""

    positions: np.ndarray
    forces: np.ndarray
    lengths: np.ndarray
    reactions: np.ndarray
    converged: bool
    iterations: int
    residual: float
    relative_residual: float
    reason: str
    stable: bool = False
    stability: str = "not checked"


def state_result(
    model: Model,
    positions: np.ndarray,
    *,
    converged: bool,
    iterations: int,
    reason: str,
    stability: str = "not checked",
) -> StateResult:
    """Forces, lengths, reactions and residuals of ``model`` at ``positions``, computed afresh.

    ``converged`` says whether the state counts as settled; ``iterations`` is the
    steps or iterations that led to it.
    """
    p = np.asarray(positions, dtype=float)
    residual = float(np.abs(particles_residuals(model, p)).max(initial=0.0))
    return StateResult(
        positions=p,
        forces=springs_forces(model, p),
        lengths=springs_lengths(model, p),
        reactions=particles_reactions(model, p),
        converged=bool(converged),
        iterations=int(iterations),
        residual=residual,
        relative_residual=residual / load_scale(model),
        reason=reason,
        stability=stability,
    )


def result_document(model: Model, result: Any, **extra: Any) -> dict[str, Any]:
    """The result file document of ``result`` (an :class:`~funicular.Equilibrium` or alike).

    A :class:`~funicular.results.Result` writes what its ``to_dict`` gives: the report's
    fields at the top level, the state as particles and springs. Anything else needs
    ``positions``, ``forces``, ``lengths``, ``reactions``, ``converged``, ``iterations``,
    ``residual`` and ``relative_residual``; ``reason``, ``stable``, ``stability``,
    ``energy`` and ``least_energy`` are written when present.
    """
    from ..results import Result

    report: dict[str, Any] = {}
    if isinstance(result, Result):
        report = result.to_dict()
        report.pop("state")
    positions = np.asarray(result.positions, float)
    forces = np.asarray(result.forces, float)
    states = springs_states(model, positions, forces)
    doc: dict[str, Any] = {
        "format": RESULT_FORMAT,
        "version": RESULT_VERSION,
        "name": model.name,
        "units": dict(model.units),
        "converged": bool(result.converged),
        "iterations": int(result.iterations),
        "residual": float(result.residual),
        "relative_residual": float(result.relative_residual),
    }
    for key in ("reason", "stability"):
        if hasattr(result, key):
            doc[key] = str(getattr(result, key))
    if hasattr(result, "stable"):  # null where it was not checked: neither stable nor not
        checked = not str(getattr(result, "stability", "")).startswith("not checked")
        doc["stable"] = bool(result.stable) if checked else None
    if hasattr(result, "energy"):
        doc["energy"] = float(result.energy)
    if hasattr(result, "least_energy"):
        doc["least_energy"] = bool(result.least_energy)
    doc.update((key, _json_ready(value)) for key, value in report.items() if key not in doc)
    doc["particles"] = [
        {"position": p, "reaction": r}
        for p, r in zip(
            positions.tolist(), np.asarray(result.reactions, float).tolist(), strict=True
        )
    ]
    doc["springs"] = [
        {"force": f, "length": length, "state": s}
        for f, length, s in zip(
            forces.tolist(), np.asarray(result.lengths).tolist(), states, strict=True
        )
    ]
    doc.update(_element_results(model, positions, report.get("link_forces")))
    from ..elements import own_sets  # here: a plain model loads no kind

    if own_sets(model):  # rods and joints: moments, torque, stress
        from ..elements.rod_blocks import member_report

        doc.update(member_report(model, positions))
    doc.update(extra)
    doc["model"] = model_document(model)
    return doc


def _element_results(model: Model, positions: np.ndarray, forces: Any) -> dict[str, Any]:
    """The hinges' moments and the rigid links' forces and lengths, in the model's order
    (a link's force: the solve's multiplier where it reports one, else the balance's)."""
    from ..elements import own_sets  # here: a plain model loads no kind

    if not own_sets(model):  # springs only: no kind module to load
        return {}
    from ..elements import element_sets
    from ..elements.hinges import Hinges
    from ..elements.rigid import constraint_sets, link_forces

    out: dict[str, Any] = {}
    sets = element_sets(model)
    for s in sets:
        if isinstance(s, Hinges):
            moments = s.member_forces(positions).tolist()
            out.setdefault("hinges", []).extend({"moment": m} for m in moments)
    links = constraint_sets(sets)
    if links:
        forces = link_forces(model, positions) if forces is None else np.asarray(forces)
        lengths = np.concatenate([s.vectors(positions)[1] for s in links])
        out["rigid_links"] = [
            {"force": f, "length": length}
            for f, length in zip(forces.tolist(), lengths.tolist(), strict=True)
        ]
    return out


def _json_ready(value: Any) -> Any:
    """A report value as JSON holds it: a number that is not finite as None."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, list):
        return [_json_ready(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    return value


def write_result(path: str | os.PathLike, model: Model, result: Any, **extra: Any) -> None:
    """Write the result file atomically."""
    write_json_atomic(path, result_document(model, result, **extra))


def read_result(path: str | os.PathLike) -> tuple[Model, np.ndarray, dict[str, Any]]:
    """Read a result file: the model it embeds, the positions (n, 3) and the document."""
    doc = read_json(path, "result")
    try:
        return _from_result_document(doc)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


def _from_result_document(doc: Any) -> tuple[Model, np.ndarray, dict[str, Any]]:
    if not isinstance(doc, dict) or doc.get("format") != RESULT_FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ModelError(f"'format' must be {RESULT_FORMAT!r}, got {quote(got)}")
    if doc.get("version") != RESULT_VERSION:
        raise ModelError(
            f"unsupported result file version {quote(doc.get('version'))}; this funicular reads 1"
        )
    if "model" not in doc:
        raise ModelError("the result file does not embed its model ('model' is missing)")
    model = loaded(model_from_document(doc["model"]))
    particles = doc.get("particles")
    if not isinstance(particles, list) or len(particles) != model.n_particles:
        raise ModelError("'particles' must list one entry per particle of the model")
    return model, check_positions(model, _positions(particles), "result positions"), doc


def _positions(particles: list[Any]) -> np.ndarray:
    """The particles' positions (n, 3): one array conversion, and where that fails or
    meets a boolean, the item-by-item check that names the particle."""
    raw = [p.get("position") if isinstance(p, dict) else None for p in particles]
    try:
        positions = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        positions = None
    well_formed = positions is not None and positions.shape == (len(raw), 3)
    if well_formed and not any(type(v) is bool for r in raw for v in r):
        return positions
    for i, (p, r) in enumerate(zip(particles, raw, strict=True)):
        if not isinstance(p, dict):
            raise ModelError(f"result particle {i}: must be an object, got {quote(p)}")
        vec3(r, f"result particle {i}: position")
    raise ModelError("'particles' must give every particle a position of 3 numbers")


def load_model_or_result(
    path: str | os.PathLike,
) -> tuple[Model, np.ndarray | None, dict[str, Any] | None]:
    """Read a model file or a result file: (model, positions or None, result document or None)."""
    doc = read_json(path, "model or result")
    if isinstance(doc, dict) and doc.get("format") == RESULT_FORMAT:
        try:
            model, positions, doc = _from_result_document(doc)
        except ModelError as exc:
            raise ModelError(f"{path}: {exc}") from None
        return model, positions, doc
    try:
        return loaded(model_from_document(doc)), None, None
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


def load_target(target: str | os.PathLike) -> tuple[Model, np.ndarray | None, str | None]:
    """An example name, a model file or a result file: (model, result positions, example).

    A built-in example's name (when no file of that name exists) builds it with its
    defaults; a result file gives its model and its positions; a model file gives
    positions ``None``. ``example`` is the example's name, or ``None`` for a file.
    Files are read as :func:`read_result` and :func:`~.model_file.read_model` read
    them (a regular file, of bounded size, with particles); an empty ``target`` is
    refused before anything is looked up.

    >>> model, positions, example = load_target("three-bar")
    >>> model.n_springs, positions, example
    (3, None, 'three-bar')
    """
    label = str(target)
    if not label:
        raise ModelError("MODEL must name a file, got an empty string")
    # os.path's tests say False for a name the system refuses (too long, say)
    if not os.path.isfile(label):  # a file is read as such: the examples stay unimported
        from ..examples import EXAMPLES, build

        if label in EXAMPLES:
            return build(label), None, label
        if not os.path.exists(label) and not label.endswith(".json"):
            known = ", ".join(sorted(EXAMPLES))
            raise ModelError(f"{quote(label)} is neither a model file nor an example ({known})")
    model, positions, _ = load_model_or_result(label)
    return model, positions, None
