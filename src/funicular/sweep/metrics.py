"""The table's metrics of one solved variant, and the row of one that failed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..analysis import load_path, reference_height, vertical_axis
from ..model import Model

__all__ = ["METRICS", "variant_metrics", "empty_row"]

#: Metric columns of the table, in order, with their types and meaning.
METRICS: dict[str, tuple[str, str]] = {
    "converged": ("bool", "equilibrium reached to the tolerance"),
    "stable": ("bool", "the exact Hessian is positive definite there (a strict minimum)"),
    "warm_start": ("bool", "solved from the previous variant's form"),
    "iterations": ("int", "Newton iterations"),
    "residual": ("float", "largest out-of-balance force"),
    "relative_residual": ("float", "residual / total applied load"),
    "max_tension": ("float", "largest tension force"),
    "max_compression": ("float", "largest compression force (positive number)"),
    "sag": ("float", "depth of the lowest particle below the mean support level"),
    "rise": ("float", "height of the highest particle above the mean support level"),
    "total_length": ("float", "sum of the spring lengths"),
    "load_path": ("float", "sum of |force| x length over the springs"),
    "n_tension": ("int", "springs in tension"),
    "n_compression": ("int", "springs in compression"),
    "n_slack": ("int", "springs carrying no force"),
    "reaction_x": ("float", "sum of the support reactions along x"),
    "reaction_y": ("float", "sum of the support reactions along y"),
    "reaction_z": ("float", "sum of the support reactions along z"),
    "max_reaction": ("float", "largest reaction at one particle (magnitude)"),
    "max_thrust": ("float", "largest reaction component across gravity at one particle"),
    "energy": ("float", "total potential energy"),
    "reason": ("str", "why the solver stopped"),
    "error": ("str", "why the variant could not be solved (empty when it was)"),
}


def variant_metrics(model: Model, result: Any) -> dict[str, Any]:
    """The table's metrics of one solved variant (see :data:`METRICS`)."""
    x = np.asarray(result.positions, float)
    forces = np.asarray(result.forces, float)
    lengths = np.asarray(result.lengths, float)
    reactions = np.asarray(result.reactions, float)
    g = model.gravity
    axis = vertical_axis(model)
    up = -1.0 if (np.any(g) and g[axis] > 0) else 1.0
    heights = up * x[:, axis]
    ref = up * reference_height(model, x, axis)
    across = np.delete(reactions, axis, axis=1)
    total = reactions.sum(axis=0)
    return {
        "converged": bool(result.converged),
        "stable": bool(result.stable),
        "iterations": int(result.iterations),
        "residual": float(result.residual),
        "relative_residual": float(result.relative_residual),
        "max_tension": float(forces.max(initial=0.0)),
        "max_compression": float(-forces.min(initial=0.0)),
        "sag": float(ref - heights.min(initial=ref)),
        "rise": float(heights.max(initial=ref) - ref),
        "total_length": float(lengths.sum()),
        "load_path": load_path(model, x),
        "n_tension": int(np.sum(forces > 0)),
        "n_compression": int(np.sum(forces < 0)),
        "n_slack": int(np.sum(forces == 0)),
        "reaction_x": float(total[0]),
        "reaction_y": float(total[1]),
        "reaction_z": float(total[2]),
        "max_reaction": float(np.linalg.norm(reactions, axis=1).max(initial=0.0)),
        "max_thrust": float(np.linalg.norm(across, axis=1).max(initial=0.0)),
        "energy": float(result.energy),
        "reason": str(result.reason),
        "error": "",
    }


def empty_row(plan, variant: int, error: str) -> dict[str, Any]:
    row: dict[str, Any] = {"variant": variant, **plan.values(variant)}
    for name, (kind, _) in METRICS.items():
        row[name] = {"bool": False, "int": None, "float": math.nan, "str": ""}[kind]
    row["reason"] = "not solved"
    row["error"] = error
    return row
