"""OpenSees: a runnable openseespy script of the form (own writer).

The script holds the model as tables (nodes at the exported form, fixities,
loads, elements) and three functions: ``build()`` makes the OpenSees model,
``analyze(steps)`` runs a load-controlled static Newton analysis,
``results()`` returns displacements and element forces. Run as a program
(``python FILE [--steps N] [--json OUT]``) it does all three and prints the
largest displacement and the largest difference from funicular's forces.

Each spring is a corotational truss (``corotTruss``, area 1) whose material
is an ``InitStrainMaterial`` around an ``Elastic`` one. The truss measures
strain from the exported length l, so the spring k (l' - L0) is reproduced
exactly by E = k l and the initial strain ε0 = (l - L0) / l (for a spring
carrying force N, ε0 = N / (k l)). Tension-only springs use an Elastic
material with no compression stiffness, compression-only ones no tension
stiffness. Loads are the particles' weights plus the point loads.

Rigid links (:mod:`funicular.elements.rigid`) follow the springs as stiff corotational
trusses: OpenSees's ``rigidLink`` and ``equalDOF`` are linear constraints that do not
hold a length under rotation. Each carries its force N at the exported form as the
initial strain N / E, with E = 1e8 × the peak force (a strain of at most 1e-8 more as the
analysis moves); their forces join ``FORCES``. The other kinds beyond the springs (shell
hinges, rods) have no counterpart among OpenSees's truss elements: a model with them is
refused, naming them (:func:`~funicular.io.exporters.refuse_polylines`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ModelError
from .escape import python_text
from .exporters import ExportData, atomic_paths, provenance, refuse_polylines

__all__ = ["write", "script"]

_TEMPLATE = '''"""{title}

An openseespy model of a form found by funicular: nodes at the form, each
spring a corotational truss (area 1, E = k l) with its rest length carried as
an initial strain, the particles' weights and point loads as nodal loads.

Run:  python {filename} [--steps N] [--json OUT]
Units: {units}
"""

import json
import sys

import openseespy.opensees as ops

# node tag = row + 1: (x, y, z)
NODES = {nodes}
# (node row, fix x, fix y, fix z)
FIXED = {fixed}
# (node row, Fx, Fy, Fz)
LOADS = {loads}
# (node row i, node row j, E = k l, initial strain, behaviour):
# behaviour 0 elastic, 1 tension only, 2 compression only
ELEMENTS = {elements}
# funicular's axial forces at the exported form (+ tension), element tag = row + 1
FORCES = {forces}
SPAN = {span!r}


def build():
    """Make the OpenSees model (wipes any model before)."""
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 3)
    for tag, (x, y, z) in enumerate(NODES, start=1):
        ops.node(tag, x, y, z)
    for row, fx, fy, fz in FIXED:
        ops.fix(row + 1, fx, fy, fz)
    for tag, (i, j, e, eps0, kind) in enumerate(ELEMENTS, start=1):
        base, wrapped = 2 * tag - 1, 2 * tag
        if kind == 1:
            ops.uniaxialMaterial("Elastic", base, e, 0.0, 0.0)
        elif kind == 2:
            ops.uniaxialMaterial("Elastic", base, 0.0, 0.0, e)
        else:
            ops.uniaxialMaterial("Elastic", base, e)
        ops.uniaxialMaterial("InitStrainMaterial", wrapped, base, eps0)
        ops.element("corotTruss", tag, i + 1, j + 1, 1.0, wrapped)


def analyze(steps=1, tolerance=1e-12, iterations=100):
    """Apply the loads in ``steps`` equal increments (Newton); return 0 on success."""
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    for row, fx, fy, fz in LOADS:
        ops.load(row + 1, fx, fy, fz)
    ops.system("UmfPack")
    ops.numberer("RCM")
    ops.constraints("Plain")
    ops.test("NormDispIncr", tolerance * SPAN, iterations)
    ops.algorithm("Newton")
    ops.integrator("LoadControl", 1.0 / steps)
    ops.analysis("Static")
    return ops.analyze(steps)


def results():
    """Displacements (per node), positions after the analysis and element axial forces."""
    displacements = [ops.nodeDisp(tag) for tag in range(1, len(NODES) + 1)]
    positions = [[c + d for c, d in zip(xyz, u)] for xyz, u in zip(NODES, displacements)]
    forces = [ops.eleResponse(tag, "axialForce")[0] for tag in range(1, len(ELEMENTS) + 1)]
    return {{"displacements": displacements, "positions": positions, "forces": forces}}


def main(argv):
    steps = int(argv[argv.index("--steps") + 1]) if "--steps" in argv else 1
    build()
    ok = analyze(steps)
    out = results()
    out["ok"] = ok
    largest = max((sum(c * c for c in u) ** 0.5 for u in out["displacements"]), default=0.0)
    peak = max((abs(f) for f in FORCES), default=0.0) or 1.0
    gap = max((abs(a - b) for a, b in zip(out["forces"], FORCES)), default=0.0)
    state = "converged" if ok == 0 else "FAILED"
    print(f"analysis {{state}}; largest displacement {{largest:.3e}}", end=" ")
    print(f"({{largest / SPAN:.3e}} of the span)")
    print(f"largest force difference {{gap / peak:.3e}} of the peak force")
    if "--json" in argv:
        with open(argv[argv.index("--json") + 1], "w", encoding="utf-8") as fh:
            json.dump(out, fh)
    return 0 if ok == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
'''


def _rows(rows: list) -> str:
    if not rows:
        return "[]"
    return "[\n" + "".join(f"    {tuple(r)!r},\n" for r in rows) + "]"


def script(data: ExportData, filename: str = "model.py") -> str:
    """The openseespy script of ``data`` as text.

    A truss needs a length: a spring whose ends coincide in the exported form is
    refused (its initial strain would be 0 / 0), naming it.
    """
    x = data.positions
    k, lengths = data.stiffness, data.lengths
    if len(lengths) and not (lengths > 0).all():
        s = int(np.argmax(~(lengths > 0)))
        i, j = (int(v) for v in data.ends[s])
        raise ModelError(
            f"OpenSees trusses need a length: spring {s} has its ends (particles {i} and {j}) "
            "at the same point in the exported form"
        )
    e = k * lengths
    with np.errstate(divide="ignore", invalid="ignore"):
        from_force = data.forces / e
        from_rest = (lengths - data.rest_lengths) / lengths
    eps0 = np.where(data.forces != 0, from_force, from_rest)
    kinds = {"elastic": 0, "tension_only": 1, "compression_only": 2}
    elements = [
        (i, j, float(e[s]), float(eps0[s]), kinds[str(data.behaviors[s])])
        for s, (i, j) in enumerate(data.ends.tolist())
    ]
    forces = [float(f) for f in data.forces]
    for i, j, e_link, n_link in _rigid_links(data):
        elements.append((i, j, e_link, n_link / e_link, 0))
        forces.append(n_link)
    fixed = [(i, *(int(v) for v in data.fixed[i])) for i in np.flatnonzero(data.supports).tolist()]
    loads = [
        (i, *data.loads[i].tolist())
        for i in np.flatnonzero(np.any(data.loads != 0, axis=1)).tolist()
    ]
    units = ", ".join(f"{q} {u}" for q, u in data.units.items())
    # every model string goes into the docstring escaped: it is text, never code
    return _TEMPLATE.format(
        title=python_text(provenance(data)),
        filename=python_text(filename),
        units=python_text(units),
        nodes=_rows([tuple(p) for p in x.tolist()]),
        fixed=_rows(fixed),
        loads=_rows(loads),
        elements=_rows(elements),
        forces="[" + ", ".join(repr(f) for f in forces) + "]",
        span=float(data.span),
    )


def _rigid_links(data: ExportData) -> list[tuple[int, int, float, float]]:
    """(i, j, E, N) of the model's rigid links as stiff trusses."""
    from ..elements import element_sets
    from ..elements.rigid import constraint_sets, link_forces

    links = constraint_sets(element_sets(data.model))
    if not links:
        return []
    # the balance of the exported form: its loads and spring forces (a standing form's too)
    x, ends = data.positions, data.ends
    d = x[ends[:, 1]] - x[ends[:, 0]]
    pull = (data.forces / np.where(data.lengths > 0, data.lengths, 1.0))[:, None] * d
    net = np.array(data.loads, float)
    np.add.at(net, ends[:, 0], pull)
    np.add.at(net, ends[:, 1], -pull)
    n = link_forces(data.model, x, net)
    peak = max(float(np.abs(n).max(initial=0.0)), float(np.abs(data.forces).max(initial=0.0)))
    e = 1e8 * (peak or 1.0)
    ends = np.concatenate([s.particles for s in links]).tolist()
    return [(i, j, e, float(f)) for (i, j), f in zip(ends, n.tolist(), strict=True)]


def write(path: Path, data: ExportData) -> list[Path]:
    """Write the openseespy script of ``data`` at ``path`` (a model with elements beyond its
    springs is refused: :func:`~funicular.io.exporters.refuse_polylines`)."""
    refuse_polylines(data, "OpenSees", writes=("rigid_link",))  # trusses carry nothing else
    text = script(data, Path(path).name)
    with atomic_paths(path) as (tmp,):
        tmp.write_text(text, encoding="utf-8")
    return [path]
