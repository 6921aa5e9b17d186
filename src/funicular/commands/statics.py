"""``funicular statics MODEL|RESULT``: determinacy, force diagram, mesh pattern.

For a model (or example) the equilibrium is found first; a result file is
analysed at its positions. Prints s, m and what they mean, the mesh-pattern
check, and for a planar network the member forces by their Bow's names.
``--json`` prints one JSON object instead::

    {"self_stress_states": s, "mechanisms": m, "determinate": bool, ...,
     "mesh_pattern": {...}, "force_diagram": {...} | null}

``--plot FILE`` draws the form and force diagrams (planar networks),
``--states FILE`` the states of self-stress and the mechanisms;
``--lengthen MEMBER=DL`` overlays the force diagram of the same network with
one member's rest length DL longer (a self-stress, the paper's c'd'); MEMBER
is a spring index, a group name or a Bow's name such as ``CD``.
"""

from __future__ import annotations

import argparse
import json
import math

from ..errors import ModelError
from ..io.outputs import Outputs
from ..model import Model
from ..solvers.static import solve
from ..statics.determinacy import determinacy
from ..statics.remedies import mesh_pattern
from ._common import FIGURE_SUFFIXES, add_overwrite_option, load_target, output_file

NAME = "statics"
HELP = "determinacy (states of self-stress, mechanisms) and the force diagram of a model or result"
ORDER = 30


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", help="model / result file (JSON) or the name of a built-in example")
    p.add_argument(
        "--plot",
        type=output_file(*FIGURE_SUFFIXES),
        metavar="FILE",
        help="write the form and force diagrams (png, svg, pdf)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--lengthen",
        metavar="MEMBER=DL",
        help="overlay the force diagram with MEMBER's rest length DL longer (self-stress)",
    )
    p.add_argument(
        "--states",
        type=output_file(*FIGURE_SUFFIXES),
        metavar="FILE",
        help="draw the states of self-stress and mechanisms (png, svg, pdf)",
    )
    p.add_argument(
        "--drawn", action="store_true", help="analyse the drawn geometry instead of the equilibrium"
    )
    add_overwrite_option(p)


def _member(model: Model, name: str, labels: list[str] | None) -> int:
    if name.isdigit():
        s = int(name)
        if s >= model.n_springs:
            raise ModelError(
                f"--lengthen: there is no spring {s} (the model has {model.n_springs})"
            )
        return s
    groups = [str(g) for g in model.springs_groups]
    if groups.count(name) == 1:
        return groups.index(name)
    if labels and name.upper() in labels:
        return labels.index(name.upper())
    raise ModelError(f"--lengthen: no spring, single-spring group or Bow's name {name!r}")


def _positions(model: Model, positions, args: argparse.Namespace):
    """The geometry to analyse: drawn, the result's, or the equilibrium found now."""
    if args.drawn:
        return model.positions
    if positions is not None:
        return positions
    solved = solve(model)
    if not solved.converged:
        raise ModelError(f"no equilibrium to analyse: {solved.reason}")
    return solved.positions


def _diagram(model: Model, positions, det) -> tuple[object | None, str]:
    """The force diagram of a planar network, or None and why not."""
    if det.dimension != 2:
        return None, "the network is spatial: force diagrams are drawn for planar networks"
    from ..statics.graphic import force_diagram

    try:
        return force_diagram(model, positions), ""
    except ModelError as exc:
        return None, str(exc)


def _lengthened(model: Model, positions, diagram, why_none: str, text: str):
    """The force diagram with one member's rest length changed (``--lengthen MEMBER=DL``)."""
    if diagram is None:
        raise ModelError(f"--lengthen needs a force diagram: {why_none}")
    name, sep, value = text.partition("=")
    if not sep:
        raise ModelError(f"--lengthen wants MEMBER=DL, got {text!r}")
    try:
        delta = float(value)
    except ValueError:
        raise ModelError(f"--lengthen wants MEMBER=DL with DL a number, got {text!r}") from None
    if not math.isfinite(delta):
        raise ModelError(f"--lengthen wants MEMBER=DL with DL a finite number, got {text!r}")
    s = _member(model, name.strip(), diagram.member_labels)
    rest = model.springs_rest_lengths.copy()
    rest[s] += delta
    other = model.replace(springs_rest_lengths=rest, validate=False)
    if not other.springs_rest_lengths[s] > 0:
        raise ModelError(f"--lengthen leaves spring {s} no positive rest length")
    result = solve(other, warm_start=positions)
    if not result.converged:
        raise ModelError(f"the lengthened network has no equilibrium: {result.reason}")
    from ..statics.graphic import force_diagram

    return force_diagram(other, result.positions)


def _check_drawings(args, diagram, why_none: str, det) -> None:
    """Refuse --plot and --states that have nothing to draw, before anything is written."""
    if args.plot and diagram is None:
        raise ModelError(f"--plot: no force diagram: {why_none}")
    if args.states and not (len(det.self_stress.T) or len(det.mechanism_modes)):
        raise ModelError("--states: no basis to draw (none, or too big a network for bases)")


def _draw(outputs: Outputs, args, model: Model, positions, det, diagram, overlay) -> None:
    with outputs.writing() as staged:
        if args.plot:
            from ..plots.statics import plot_statics

            overlays = [overlay] if overlay else None
            plot_statics(diagram, staged(args.plot), overlays=overlays, title=model.name)
        if args.states:
            from ..plots.statics import plot_states

            plot_states(model, positions, det, staged(args.states))


def _document(det, pattern: dict, diagram, why_none: str, overlay) -> dict:
    doc = det.to_dict()
    doc["mesh_pattern"] = pattern
    doc["force_diagram"] = diagram.to_dict() if diagram is not None else None
    if diagram is None:
        doc["force_diagram_note"] = why_none
    if overlay is not None:
        doc["lengthened_force_diagram"] = overlay.to_dict()
    return doc


def _members(labels, forces) -> None:
    for label, f in list(zip(labels, forces, strict=True))[:40]:
        print(f"  {label:>6} {f:+.6g}")


def _print_report(args, model: Model, det, pattern, diagram, why_none, overlay) -> None:
    geometry = "drawn geometry" if args.drawn else "equilibrium"
    planar = "planar " + "".join("xyz"[a] for a in det.axes)
    print(
        f"{model.name or args.target}: at the {geometry}, "
        f"{planar if det.dimension == 2 else 'spatial'} "
        f"network, b = {det.bars}, j = {det.joints}, c = {det.constraints}"
    )
    bound = "" if det.exact else " (lower bounds)"
    print(
        f"states of self-stress s = {det.self_stress_states}, mechanisms m = {det.mechanisms}"
        f"{bound}; b - {det.dimension}j + c = {det.counting} = s - m"
    )
    print(det.note)
    print(f"mesh pattern: {pattern['note']}")
    if diagram is not None:
        unit = model.units.get("force", "")
        print(f"force diagram: closes to {diagram.closure:.3e} {unit}; members (+ tension):")
        _members(diagram.member_labels, diagram.forces)
        if len(diagram.member_labels) > 40:
            print(f"  ... and {len(diagram.member_labels) - 40} more (see --json)")
        if overlay is not None:
            print("lengthened:")
            _members(overlay.member_labels, overlay.forces)
    elif why_none:
        print(f"no force diagram: {why_none}")


def run(args: argparse.Namespace) -> int:
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.target)
    outputs.file(args.plot, "--plot", suffixes=FIGURE_SUFFIXES, kind="figure")
    outputs.file(args.states, "--states", suffixes=FIGURE_SUFFIXES, kind="figure")
    model, positions = load_target(args.target)
    positions = _positions(model, positions, args)
    det = determinacy(model, positions)
    pattern = mesh_pattern(model)
    diagram, why_none = _diagram(model, positions, det)
    overlay = None
    if args.lengthen:
        overlay = _lengthened(model, positions, diagram, why_none, args.lengthen)
    _check_drawings(args, diagram, why_none, det)
    _draw(outputs, args, model, positions, det, diagram, overlay)
    if args.json:
        print(json.dumps(_document(det, pattern, diagram, why_none, overlay), indent=1))
        return 0
    _print_report(args, model, det, pattern, diagram, why_none, overlay)
    for path in outputs.written:
        print(f"wrote {path}")
    return 0
