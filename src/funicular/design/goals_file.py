"""The goals file, ``funicular-goals`` version 1: parameters, goals, constraints, optimiser.

Contract (fields are added, never renamed)::

    {"format": "funicular-goals", "version": 1,
     "parameters": [{"kind": KIND, SELECTION, "min": a, "max": b, "shared": bool}, ...],
     "goals": [{"kind": KIND, SELECTION, "target": ..., "weight": w}, ...],
     "constraints": [{"kind": KIND, SELECTION, "min": a, "max": b}, ...],
     "optimizer": {"method": "L-BFGS-B" | "SLSQP" | "trust-constr" | "least-squares"
                   | "gauss-newton",
                   "max_iterations": N, "tolerance": t}}

A target given as a string names a JSON file in the goals file's folder (or below,
once links are resolved) holding the target array. Every problem is a
:class:`ModelError` naming the item.

This is the thin reader: each entry's ``kind`` picks its class once
(:data:`~funicular.design.goals.GOAL_TYPES`, :data:`~funicular.design.parameters.PARAMETER_TYPES`,
:data:`~funicular.design.constraints.CONSTRAINT_TYPES`), which checks the entry
against the model. :func:`design_of` compiles goal, parameter and constraint
objects built in Python into the same :class:`Design`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Any

from .._validate import is_number
from ..errors import ModelError
from ..io.model_file import read_json
from ..io.reading import GOALS_LIMIT
from ..model import Model
from ..options import METHODS, method_name
from .constraints import CONSTRAINT_TYPES, Constraint
from .goals import GOAL_TYPES, Goal, entry_value
from .parameters import PARAMETER_TYPES, Parameter, Parameters
from .selection import check_keys, kind_of

__all__ = [
    "GOALS_FORMAT",
    "METHODS",
    "Design",
    "constraint_of_entry",
    "constraint_type",
    "design_from_dict",
    "design_of",
    "goal_of_entry",
    "goal_type",
    "parameter_of_entry",
    "parameter_type",
    "read_goals",
    "shipped_goals",
    "shipped_goals_path",
]

GOALS_FORMAT, GOALS_VERSION = "funicular-goals", 1

_GOALS = {t.kind: t for t in GOAL_TYPES}
_PARAMETERS = {t.kind: t for t in PARAMETER_TYPES}
_CONSTRAINTS = {t.kind: t for t in CONSTRAINT_TYPES}


def goal_type(kind: str) -> type[Goal]:
    """The goal class a goals file's ``kind`` names (KeyError for none)."""
    return _GOALS[kind]


def parameter_type(kind: str) -> type[Parameter]:
    """The parameter class a goals file's ``kind`` names (KeyError for none)."""
    return _PARAMETERS[kind]


def constraint_type(kind: str) -> type[Constraint]:
    """The constraint class a goals file's ``kind`` names (KeyError for none)."""
    return _CONSTRAINTS[kind]


def goal_of_entry(number: int, entry: Any, model: Model, targets: Any = None) -> Goal:
    """Goal ``number`` of a goals file, checked against ``model``.

    ``targets`` resolves a target given as a file name (the goals file's folder);
    None refuses such targets.
    """
    kind = kind_of(entry, f"goal {number}", _GOALS)
    return _GOALS[kind].from_entry(number, entry, model, targets)


def parameter_of_entry(number: int, entry: Any, model: Model) -> Parameter:
    """Parameter ``number`` of a goals file, checked against ``model``."""
    kind = kind_of(entry, f"parameter {number}", _PARAMETERS)
    return _PARAMETERS[kind].from_entry(number, entry, model)


def constraint_of_entry(number: int, entry: Any, model: Model) -> Constraint:
    """Constraint ``number`` of a goals file, checked against ``model``."""
    kind = kind_of(entry, f"constraint {number}", _CONSTRAINTS)
    return _CONSTRAINTS[kind].from_entry(number, entry, model)


@dataclass
class Design:
    """A goals file compiled against one model.

    Attributes
    ----------
    parameters : Parameters
    goals : list of Goal
    constraints : list of Constraint
    method : str or None
        The optimiser the file asks for (None: L-BFGS-B, or SLSQP with constraints).
    max_iterations : int
    tolerance : float
    document : dict
        The goals document as read (what a result file records).
    """

    parameters: Parameters
    goals: list[Goal]
    constraints: list[Constraint] = field(default_factory=list)
    method: str | None = None
    max_iterations: int = 1000
    tolerance: float = 1e-12
    document: dict = field(default_factory=dict)


def design_from_dict(doc: Any, model: Model, base: str | os.PathLike | None = None) -> Design:
    """Compile a ``funicular-goals`` document against ``model``.

    ``base`` is the folder target files are read from (None: targets must be inline).
    """
    if not isinstance(doc, dict):
        raise ModelError(f"a goals file must hold a JSON object, got {type(doc).__name__}")
    if doc.get("format") != GOALS_FORMAT:
        raise ModelError(f"'format' must be {GOALS_FORMAT!r}, got {doc.get('format')!r}")
    version = doc.get("version")
    if isinstance(version, bool) or not is_number(version) or version != GOALS_VERSION:
        raise ModelError(
            f"unsupported goals file version {version!r}; this funicular reads version 1"
        )
    check_keys(
        doc,
        {"format", "version", "name", "parameters", "goals", "constraints", "optimizer"},
        "the goals file",
    )
    entries = doc.get("parameters")
    if not isinstance(entries, list):
        raise ModelError(f"'parameters' must be a list, got {type(entries).__name__}")
    if not entries:
        raise ModelError(_NO_PARAMETERS)
    parameters = Parameters(
        [parameter_of_entry(i, e, model) for i, e in enumerate(entries, 1)], model
    )
    goal_entries = doc.get("goals")
    if not isinstance(goal_entries, list):
        raise ModelError(f"'goals' must be a list, got {type(goal_entries).__name__}")
    if not goal_entries:
        raise ModelError(_NO_GOALS)
    targets = None if base is None else _TargetFiles(Path(base))
    goals = [goal_of_entry(i, g, model, targets) for i, g in enumerate(goal_entries, 1)]
    entries = doc.get("constraints", [])
    if not isinstance(entries, list):
        raise ModelError(f"'constraints' must be a list, got {type(entries).__name__}")
    constraints = [constraint_of_entry(i, c, model) for i, c in enumerate(entries, 1)]
    method, iterations, tolerance = optimizer_options(doc.get("optimizer", {}))
    return Design(
        parameters=parameters,
        goals=goals,
        constraints=constraints,
        method=method,
        max_iterations=iterations,
        tolerance=tolerance,
        document=doc,
    )


_NO_PARAMETERS = "'parameters' is empty: name at least one value the optimiser may change"
_NO_GOALS = "'goals' is empty: state at least one goal"


def optimizer_options(options: Any) -> tuple[str | None, int, float]:
    """(method or None, max_iterations, tolerance) of a goals file's ``optimizer`` object."""
    if not isinstance(options, dict):
        raise ModelError(f"'optimizer' must be an object, got {type(options).__name__}")
    check_keys(options, {"method", "max_iterations", "tolerance"}, "'optimizer'")
    method = None
    if options.get("method") is not None:
        method = method_name(options["method"], "'optimizer': 'method'")
    iterations = options.get("max_iterations", 1000)
    if isinstance(iterations, bool) or not is_number(iterations) or iterations != int(iterations):
        raise ModelError(f"'optimizer': 'max_iterations' must be an integer, got {iterations!r}")
    if iterations < 1:
        raise ModelError(f"'optimizer': 'max_iterations' must be >= 1, got {iterations!r}")
    tolerance = options.get("tolerance", 1e-12)
    if (
        isinstance(tolerance, bool)
        or not is_number(tolerance)
        or not (tolerance > 0 and math.isfinite(tolerance))
    ):
        raise ModelError(f"'optimizer': 'tolerance' must be a number > 0, got {tolerance!r}")
    return method, int(iterations), float(tolerance)


def design_of(
    model: Model,
    goals: Any,
    parameters: Any,
    constraints: Any = (),
    *,
    options: dict | None = None,
    document: dict | None = None,
) -> Design:
    """Compile goal, parameter and constraint objects (or goals-file entries) against ``model``.

    The Python side of :func:`design_from_dict`: each object is bound with its place in
    its list, so that messages and reports number it as a goals file would; a dict
    item is read as a goals-file entry. ``options`` is a goals file's ``optimizer``
    object; ``document`` what a result file records (default: the entries of the
    objects).
    """
    parameters = _listed(parameters, "parameters", Parameter, "a parameter", _NO_PARAMETERS)
    bound_parameters = [
        parameter_of_entry(i, p, model) if isinstance(p, dict) else p.bind(model, i)
        for i, p in enumerate(parameters, 1)
    ]
    bound = Parameters(bound_parameters, model)
    goals = _listed(goals, "goals", Goal, "a goal", _NO_GOALS)
    bound_goals = [
        goal_of_entry(i, g, model) if isinstance(g, dict) else g.bind(model, i)
        for i, g in enumerate(goals, 1)
    ]
    constraints = _listed(constraints, "constraints", Constraint, "a constraint", None)
    bound_constraints = [
        constraint_of_entry(i, c, model) if isinstance(c, dict) else c.bind(model, i)
        for i, c in enumerate(constraints, 1)
    ]
    method, iterations, tolerance = optimizer_options({} if options is None else options)
    if document is None:
        document = {"format": GOALS_FORMAT, "version": GOALS_VERSION}
        document["parameters"] = [_entry_of(p) for p in parameters]
        document["goals"] = [_entry_of(g) for g in goals]
        if constraints:
            document["constraints"] = [_entry_of(c) for c in constraints]
        if options:
            document["optimizer"] = dict(options)
    return Design(
        parameters=bound,
        goals=bound_goals,
        constraints=bound_constraints,
        method=method,
        max_iterations=iterations,
        tolerance=tolerance,
        document=document,
    )


def _listed(items: Any, name: str, kind: type, what: str, empty: str | None) -> list:
    """``items`` as a list of objects of ``kind`` (or entries); refused ones named."""
    if isinstance(items, (kind, dict)) or not isinstance(items, (list, tuple)):
        raise ModelError(f"{name!r} must be a list, got {type(items).__name__}")
    items = list(items)
    if not items and empty is not None:
        raise ModelError(empty)
    for i, item in enumerate(items, 1):
        if not isinstance(item, (kind, dict)):
            raise ModelError(
                f"{name[:-1]} {i}: expected {what} object or entry, got {type(item).__name__}"
            )
    return items


def _entry_of(item: Any) -> dict:
    return {k: entry_value(v) for k, v in item.items()} if isinstance(item, dict) else item.entry()


def read_goals(path: str | os.PathLike, model: Model) -> Design:
    """Read a goals file and compile it against ``model``; errors name the file and item."""
    doc = read_json(path, "goals", GOALS_LIMIT)
    try:
        return design_from_dict(doc, model, base=Path(path).parent)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


def shipped_goals() -> list[str]:
    """Names of the goals files that ship with funicular (``funicular optimize --goals NAME``)."""
    folder = resources.files(__package__) / "goals"
    return sorted(p.name[: -len(".json")] for p in folder.iterdir() if p.name.endswith(".json"))


def shipped_goals_path(name: str) -> Path:
    """The path of the shipped goals file ``name`` (see :func:`shipped_goals`)."""
    if name not in shipped_goals():
        raise ModelError(
            f"{name!r} is neither a goals file nor a shipped one ({', '.join(shipped_goals())})"
        )
    return Path(str(resources.files(__package__) / "goals" / f"{name}.json"))


class _TargetFiles:
    """Targets named by file: JSON arrays in the goals file's folder or below."""

    def __init__(self, base: Path) -> None:
        self.base = base

    def __call__(self, name: str, label: str) -> Any:
        pure = PurePosixPath(name.replace("\\", "/"))
        if not name or pure.is_absolute() or ".." in pure.parts or ":" in name:
            raise ModelError(
                f"{label}: target file {name!r} must be a relative name inside the goals "
                "file's folder"
            )
        path = self.base / Path(*pure.parts)
        if not path.resolve().is_relative_to(self.base.resolve()):
            raise ModelError(
                f"{label}: target file {name!r} leads outside the goals file's folder "
                "(through a link); it must lie inside it"
            )
        value = read_json(path, f"{label} target")
        if isinstance(value, dict) and "target" in value:
            value = value["target"]
        return value
