"""``funicular solve``: static equilibrium of a model, written as a result file."""

from __future__ import annotations

import argparse

from ..io.result import write_result
from ..linalg import BACKENDS
from ._common import load_target, solve_and_report

NAME = "solve"
HELP = "find the equilibrium form of a model file (or built-in example) and write the result"
ORDER = 10


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model file (JSON) or the name of a built-in example")
    p.add_argument("-o", "--output", help="result file to write (JSON)")
    p.add_argument("--tolerance", type=float, default=1e-9, help="relative residual (default 1e-9)")
    p.add_argument("--max-iterations", type=int, default=500, help="iteration bound (default 500)")
    p.add_argument("--backend", choices=BACKENDS, help="sparse solver back end")
    p.add_argument(
        "--progress",
        action="store_true",
        help="print one line per Newton iteration (iteration, residual, time) on stderr",
    )
    p.add_argument(
        "--tension-only",
        action="store_true",
        help="every spring a cable (slack in compression); report which went slack",
    )


def run(args: argparse.Namespace) -> int:
    model, _ = load_target(args.model)
    model, result = solve_and_report(model, args)
    if args.output:
        write_result(args.output, model, result)
        print(f"wrote {args.output}")
    return 0 if result.converged else 1
