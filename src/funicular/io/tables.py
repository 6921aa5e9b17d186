"""CSV tables (standard library ``csv``): a springs file and a particles file.

``FILE.csv`` has one row per spring: ``index, i, j, length, rest_length,
force, state, stiffness`` (effective k), plus ``behavior``; ``FILE-particles.csv``
one row per particle: ``index, x, y, z, fixed_x, fixed_y, fixed_z, mass,
load_x, load_y, load_z, reaction_x, reaction_y, reaction_z``. The header row
names the units in brackets, e.g. ``force [kN]``; numbers are written with 17
significant digits, so they read back exactly.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .escape import one_line
from .exporters import ExportData, atomic_paths, refuse_polylines, unit

__all__ = ["write", "particles_path", "SPRING_COLUMNS", "PARTICLE_COLUMNS"]

SPRING_COLUMNS = (
    "index",
    "i",
    "j",
    "length",
    "rest_length",
    "force",
    "state",
    "stiffness",
    "behavior",
    "buckling_utilisation",
)
PARTICLE_COLUMNS = (
    "index", "x", "y", "z", "fixed_x", "fixed_y", "fixed_z", "mass",
    "load_x", "load_y", "load_z", "reaction_x", "reaction_y", "reaction_z",
)  # fmt: skip


def particles_path(path: Path) -> Path:
    """Where the particles table of the springs table ``path`` goes."""
    path = Path(path)
    return path.with_name(f"{path.stem}-particles{path.suffix or '.csv'}")


def _optional(value: float) -> str:
    """A number, or an empty cell where it was not computed (NaN)."""
    return repr(float(value)) if np.isfinite(value) else ""


def _label(name: str, units: str) -> str:
    return f"{name} [{one_line(units)}]" if units else name


def write(path: Path, data: ExportData) -> list[Path]:
    """Write the springs table at ``path`` and the particles table beside it (a model with
    elements beyond its springs is refused: :func:`~funicular.io.exporters.refuse_polylines`)."""
    refuse_polylines(data, "CSV")
    length, force, mass = unit(data, "length"), unit(data, "force"), unit(data, "mass")
    per_length = f"{force}/{length}" if force and length else ""
    spring_units = {
        "length": length,
        "rest_length": length,
        "force": force,
        "stiffness": per_length,
    }
    particle_units = {c: length for c in ("x", "y", "z")}
    particle_units.update({"mass": mass})
    particle_units.update(
        {c: force for c in PARTICLE_COLUMNS if c.startswith(("load", "reaction"))}
    )
    second = particles_path(path)
    with atomic_paths(path, second) as (tmp_springs, tmp_particles):
        with open(tmp_springs, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([_label(c, spring_units.get(c, "")) for c in SPRING_COLUMNS])
            for s, (i, j) in enumerate(data.ends.tolist()):
                w.writerow(
                    [
                        s, i, j,
                        repr(float(data.lengths[s])),
                        repr(float(data.rest_lengths[s])),
                        repr(float(data.forces[s])),
                        data.states[s],
                        repr(float(data.stiffness[s])),
                        data.behaviors[s],
                        _optional(data.utilisation[s]),
                    ]
                )  # fmt: skip
        with open(tmp_particles, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([_label(c, particle_units.get(c, "")) for c in PARTICLE_COLUMNS])
            for i in range(len(data.positions)):
                w.writerow(
                    [i]
                    + [repr(v) for v in data.positions[i].tolist()]
                    + [int(v) for v in data.fixed[i]]
                    + [repr(float(data.masses[i]))]
                    + [repr(v) for v in data.loads[i].tolist()]
                    + [repr(v) for v in data.reactions[i].tolist()]
                )
    return [Path(path), second]
