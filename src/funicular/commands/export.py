"""``funicular export``: a model or result file into CAD, mesh, table and FE formats."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import FunicularError, ModelError
from ..io.exporters import FORMATS, export, format_for
from ..io.outputs import Outputs
from ._common import add_datum_option, add_overwrite_option, format_option, load_target

NAME = "export"
HELP = "export a result (or model) file to DXF, 3dm, OBJ, glTF/GLB, CSV, COMPAS JSON or OpenSees"
ORDER = 60


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", help="result file, model file (its drawn positions) or example name")
    p.add_argument(
        "-f",
        "--format",
        help="export format (default: from the output suffix): "
        + ", ".join(f"{f.name} ({f.suffix})" for f in FORMATS.values()),
    )
    p.add_argument("-o", "--output", required=True, help="file to write")
    p.add_argument(
        "--standing",
        action="store_true",
        help="export the inverted (standing) form: mirrored vertically, forces negated",
    )
    p.add_argument(
        "--section",
        action="append",
        metavar="GROUP=SPEC",
        help="check the standing form's compression members for buckling with these sections "
        "(as for `funicular buckling`; repeatable) and flag those over 1 in the export",
    )
    add_datum_option(p, standing_flag=True)
    add_overwrite_option(p)


def run(args: argparse.Namespace) -> int:
    if args.datum is not None and not args.standing:
        raise ModelError("--datum applies to the standing form: give --standing with it")
    try:
        fmt = format_for(args.format, args.output)
    except FunicularError as exc:
        raise format_option(exc) from None
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.target)
    if fmt.name == "csv":  # the particles table beside the springs one
        from ..io.tables import particles_path

        outputs.file(particles_path(Path(args.output)), "-o", kind="csv")
    target = outputs.file(args.output, "-o", kind=fmt.name)
    model, positions = load_target(args.target)
    utilisation = None
    if args.section:
        from ..statics.buckling import buckling, parse_section

        sections = dict(parse_section(text) for text in args.section)
        form = model.positions if positions is None else positions
        report = buckling(model, form, sections, standing=True)
        utilisation = report.utilisation
        print(
            f"buckling: {len(report.flagged)} member(s) over utilisation 1"
            + (f": {', '.join(str(s) for s in report.flagged[:20])}" if report.flagged else "")
        )
    with outputs.writing() as staged:
        export(
            fmt.name,
            staged(target),
            model,
            positions,
            standing=args.standing,
            utilisation=utilisation,
            datum=args.datum,
        )
    written = sorted(outputs.written, key=lambda path: path != target)  # the named one first
    form = (
        "standing form" if args.standing else ("result" if positions is not None else "drawn model")
    )
    for path in written:
        print(f"wrote {path} ({fmt.name}, {form})")
    return 0
