"""The files' blocks of rods and joints: the model file's ``rods`` and ``joints`` blocks
(read and written) and the result file's report of their moments, torque and stress.

Apart from :mod:`~funicular.elements.rods` and :mod:`~funicular.elements.joints` because
it needs both (a joint names the rods it joins).
"""

from __future__ import annotations

import numpy as np

from . import own_sets, with_elements
from .joints import Joints, joints_entries, joints_from_entries
from .rods import Rods, rods_entries, rods_from_entries

__all__ = ["file_blocks", "member_report", "with_file_blocks"]


def file_blocks(model) -> dict[str, list]:
    """The model file's ``rods`` and ``joints`` blocks of ``model``'s added sets (empty
    where it has none)."""

    sets = own_sets(model)
    rods = [s for s in sets if isinstance(s, Rods)]
    joints = [s for s in sets if isinstance(s, Joints)]
    out: dict[str, list] = {}
    if rods:
        out["rods"] = rods_entries(Rods.concatenate(*rods))
    if joints:
        out["joints"] = joints_entries(Joints.concatenate(*joints))
    return out


def with_file_blocks(model, doc: dict):
    """``model`` with the rods and joints of a model document's optional blocks."""

    sets = []
    if "rods" in doc:
        sets.append(rods_from_entries(doc["rods"]))
    if "joints" in doc:
        sets.append(joints_from_entries(doc["joints"]))
    return with_elements(model, *sets)


def member_report(model, positions: np.ndarray) -> dict[str, list]:
    """The result file's ``rods`` and ``joints`` blocks at ``positions``: each rod
    element's ``moments`` (about m1 and m2), ``torque`` and ``stress`` (None without a
    section), each joint's ``moment`` about its normal; in the model file's order."""

    sets = own_sets(model)
    rods = [s for s in sets if isinstance(s, Rods)]
    joints = [s for s in sets if isinstance(s, Joints)]
    out: dict[str, list] = {}
    if rods:
        together = Rods.concatenate(*rods)
        moments, stresses = together.moments(positions), together.stresses(positions)
        out["rods"] = [
            {
                "moments": m[:2].tolist(),
                "torque": float(m[2]),
                "stress": None if np.isnan(s) else float(s),
            }
            for m, s in zip(moments, stresses, strict=True)
        ]
    if joints:
        moments = Joints.concatenate(*joints).moments(positions)
        out["joints"] = [{"moment": float(m)} for m in moments]
    return out
