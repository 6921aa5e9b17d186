"""``funicular buckling MODEL|RESULT --section GROUP=SPEC``: Euler checks of compression members.

SPEC is ``EI:VALUE``, or ``MATERIAL|E:VALUE,SHAPE,d=..,t=..|b=..,h=..[,K=..]``
(shapes circle, tube, rectangle); GROUP ``*`` applies to every other group.
The standing form (the hanging one inverted) is checked unless ``--hanging``.
``--plot FILE`` draws the form coloured by utilisation (over 1 in purple).
Exit code 1 when a member buckles.
"""

from __future__ import annotations

import argparse
import json

from ..errors import ModelError
from ..io.outputs import Outputs
from ..solvers.static import solve
from ..statics.buckling import buckling, buckling_colors, parse_section
from ._common import FIGURE_SUFFIXES, add_overwrite_option, load_target, output_file

NAME = "buckling"
HELP = "Euler loads and utilisation of the compression members of the standing form"
ORDER = 33


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", help="model / result file (JSON) or the name of a built-in example")
    p.add_argument(
        "--section", action="append", required=True, metavar="GROUP=SPEC", help="repeatable"
    )
    p.add_argument("--hanging", action="store_true", help="check the hanging form as it is")
    p.add_argument(
        "--plot",
        type=output_file(*FIGURE_SUFFIXES),
        metavar="FILE",
        help="draw the form coloured by utilisation (png, svg, pdf)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_overwrite_option(p)


def _figure(model, positions, report, hanging: bool):
    """The form (hanging, or standing) with every spring coloured by its utilisation."""
    from matplotlib.figure import Figure

    from ..analysis import standing_positions

    x = positions if hanging else standing_positions(model, positions)
    fig = Figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    colours = buckling_colors(report)
    for s, (i, j) in enumerate(model.springs_ends):
        ax.plot(*x[[i, j]].T, color=colours[s], lw=1.5)
    ax.set_title(f"{model.name}: buckling utilisation (purple > 1)")
    return fig


def _print_report(model, report, doc: dict) -> None:
    unit = model.units.get("force", "")
    members = doc["compression_members"]
    print(
        f"{len(members)} compression member(s) in the {report.form} form; "
        f"largest utilisation {doc['max_utilisation']:.4g}"
    )
    for r in sorted(members, key=lambda r: -r["utilisation"])[:20]:
        flag = "  BUCKLES" if r["utilisation"] > 1 else ""
        print(
            f"  spring {r['spring']:>5}: N {r['force']:+.5g} {unit}, "
            f"P_cr {r['euler_load']:.5g} {unit}, utilisation {r['utilisation']:.4g}{flag}"
        )
    if report.flagged:
        print(
            f"{len(report.flagged)} member(s) over 1.0: "
            + ", ".join(str(s) for s in report.flagged[:30])
        )


def run(args: argparse.Namespace) -> int:
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.target)
    target = outputs.file(args.plot, "--plot", suffixes=FIGURE_SUFFIXES, kind="figure")
    model, positions = load_target(args.target)
    sections = dict(parse_section(text) for text in args.section)
    if positions is None:
        result = solve(model)
        if not result.converged:
            raise ModelError(f"no equilibrium to check: {result.reason}")
        positions = result.positions
    report = buckling(model, positions, sections, standing=not args.hanging)
    if target is not None:
        fig = _figure(model, positions, report, args.hanging)
        with outputs.writing() as staged:
            fig.savefig(staged(target))
    doc = report.to_dict()
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        _print_report(model, report, doc)
        for path in outputs.written:
            print(f"wrote {path}")
    return 1 if report.flagged else 0
