"""``funicular solve``: static equilibrium of a model, written as a result file."""

from __future__ import annotations

import argparse

from ..io.outputs import Outputs
from ..io.result import write_result
from ..options import SOLVE_METHODS, NewtonOptions
from ._common import (
    add_overwrite_option,
    add_solver_options,
    load_target,
    output_file,
    solve_and_report,
)

NAME = "solve"
HELP = "find the equilibrium form of a model file (or built-in example) and write the result"
ORDER = 10


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model file (JSON) or the name of a built-in example")
    p.add_argument("-o", "--output", type=output_file(".json"), help="result file to write (JSON)")
    add_overwrite_option(p)
    add_solver_options(p)
    p.add_argument(
        "--method",
        choices=SOLVE_METHODS,
        default=NewtonOptions.method,
        help="newton: damped Newton (default); convex: the interior point of a tension-only "
        "net; auto: the interior point on the convex relaxation, then Newton on the model, "
        "with a lower bound on the energy of every equilibrium",
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="print one line per Newton iteration (iteration, residual, time) on stderr",
    )


def run(args: argparse.Namespace) -> int:
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.model)
    target = outputs.file(args.output, "-o", suffixes=(".json",), kind="result")
    model, _ = load_target(args.model)
    model, result = solve_and_report(model, args)
    if target is not None:
        with outputs.writing() as staged:
            write_result(staged(target), model, result)
        print(f"wrote {args.output}")
    return 0 if result.converged else 1
