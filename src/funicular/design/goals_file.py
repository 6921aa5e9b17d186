"""The goals file, ``funicular-goals`` version 1: parameters, goals, constraints, optimiser.

Contract (fields are added, never renamed)::

    {"format": "funicular-goals", "version": 1,
     "parameters": [{"kind": KIND, SELECTION, "min": a, "max": b, "shared": bool}, ...],
     "goals": [{"kind": KIND, SELECTION, "target": ..., "weight": w}, ...],
     "constraints": [{"kind": KIND, SELECTION, "min": a, "max": b}, ...],
     "optimizer": {"method": "L-BFGS-B" | "SLSQP" | "trust-constr" | "least-squares",
                   "max_iterations": N, "tolerance": t}}

A target given as a string names a JSON file in the goals file's folder (or below)
holding the target array. Every problem is a :class:`ModelError` naming the item.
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
from ..model import Model
from .constraints import Constraint, parse_constraint
from .goals import Goal, parse_goal
from .parameters import Parameters, parse_parameters
from .selection import check_keys

__all__ = [
    "GOALS_FORMAT",
    "METHODS",
    "Design",
    "design_from_dict",
    "read_goals",
    "shipped_goals",
    "shipped_goals_path",
]

GOALS_FORMAT, GOALS_VERSION = "funicular-goals", 1
METHODS = ("L-BFGS-B", "SLSQP", "trust-constr", "least-squares")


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


def method_name(value: Any, label: str = "'method'") -> str:
    """The name of an optimiser given in any case (l-bfgs-b, slsqp, trust-constr, least-squares)."""
    if isinstance(value, str):
        for name in METHODS:
            if value.lower() == name.lower():
                return name
    raise ModelError(
        f"{label}: unknown optimiser {value!r}; expected one of "
        + ", ".join(repr(m) for m in METHODS)
    )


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
    parameters = parse_parameters(doc.get("parameters"), model)
    goal_entries = doc.get("goals")
    if not isinstance(goal_entries, list):
        raise ModelError(f"'goals' must be a list, got {type(goal_entries).__name__}")
    if not goal_entries:
        raise ModelError("'goals' is empty: state at least one goal")
    targets = None if base is None else _TargetFiles(Path(base))
    goals = [parse_goal(i, g, model, targets) for i, g in enumerate(goal_entries)]
    entries = doc.get("constraints", [])
    if not isinstance(entries, list):
        raise ModelError(f"'constraints' must be a list, got {type(entries).__name__}")
    constraints = [parse_constraint(i, c, model) for i, c in enumerate(entries)]
    options = doc.get("optimizer", {})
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
    return Design(
        parameters=parameters,
        goals=goals,
        constraints=constraints,
        method=method,
        max_iterations=int(iterations),
        tolerance=float(tolerance),
        document=doc,
    )


def read_goals(path: str | os.PathLike, model: Model) -> Design:
    """Read a goals file and compile it against ``model``; errors name the file and item."""
    doc = read_json(path, "goals")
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
        value = read_json(self.base / Path(*pure.parts), f"{label} target")
        if isinstance(value, dict) and "target" in value:
            value = value["target"]
        return value
