"""``funicular import``: a drawing (OBJ, DXF, COMPAS JSON) into a model file."""

from __future__ import annotations

import argparse

from ..errors import FunicularError
from ..io.importers import SUPPORT_MODES, import_model
from ..io.model_file import model_document
from ..io.outputs import Outputs
from ..model import BEHAVIORS, write_json_atomic
from ._common import add_overwrite_option, format_option, output_file

NAME = "import"
HELP = "make a model file from an OBJ, DXF or COMPAS JSON drawing of lines and faces"
ORDER = 61


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("drawing", help="OBJ, DXF or COMPAS Graph/Mesh JSON file")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        type=output_file(".json"),
        help="model file to write (JSON)",
    )
    add_overwrite_option(p)
    p.add_argument("--format", choices=["obj", "dxf", "compas"], help="default: from the suffix")
    p.add_argument(
        "--tolerance", type=float, default=1e-6, help="merge distance for line ends (default 1e-6)"
    )
    p.add_argument(
        "--supports",
        choices=SUPPORT_MODES,
        default="auto",
        help="layer: points on --supports-layer; lowest: the lowest points; boundary: open line "
        "ends and free face edges; auto (default): layer if the file marks supports, else lowest",
    )
    p.add_argument("--supports-layer", default="supports", help="layer / group of support points")
    p.add_argument("--line-weight", type=float, help="mass per unit length of the springs")
    p.add_argument("--surface-weight", type=float, help="mass per unit area of the faces")
    p.add_argument("--mass", type=float, help="mass of every particle (added to the weights)")
    stiff = p.add_mutually_exclusive_group()
    stiff.add_argument("--stiffness", type=float, help="spring stiffness k (default 1e4)")
    stiff.add_argument("--EA", type=float, help="axial rigidity EA (k = EA / rest length)")
    p.add_argument("--behavior", choices=BEHAVIORS, help="behaviour of every spring")
    p.add_argument("--name", help="model name (default: from the file)")
    p.add_argument("--length-unit", help="length unit to record (default: from the file, else m)")


def run(args: argparse.Namespace) -> int:
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.drawing, "drawing")
    target = outputs.file(args.output, "-o", suffixes=(".json",), kind="model")
    try:
        model = _import(args)
    except FunicularError as exc:
        raise format_option(exc) from None
    with outputs.writing() as staged:
        write_json_atomic(staged(target), model_document(model))
    supports = int(model.fixed.any(axis=1).sum())
    print(
        f"wrote {args.output}: {model.n_particles} particles, {model.n_springs} springs, "
        f"{len(model.faces)} faces, {supports} supports"
    )
    return 0


def _import(args: argparse.Namespace):
    """The model the drawing makes, with the command's options."""
    return import_model(
        args.drawing,
        fmt=args.format,
        tolerance=args.tolerance,
        supports=args.supports,
        supports_layer=args.supports_layer,
        line_weight=args.line_weight,
        surface_weight=args.surface_weight,
        mass=args.mass,
        stiffness=args.stiffness,
        EA=args.EA,
        behavior=args.behavior,
        name=args.name,
        units={"length": args.length_unit} if args.length_unit else None,
    )
