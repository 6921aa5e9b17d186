"""``funicular solve``: static equilibrium of a model, written as a result file."""

from __future__ import annotations

import argparse

from ..io.result import write_result
from ..solvers.static import solve
from ._common import Progress, format_summary, load_target

NAME = "solve"
HELP = "find the equilibrium form of a model file (or built-in example) and write the result"
ORDER = 10


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model file (JSON) or the name of a built-in example")
    p.add_argument("-o", "--output", help="result file to write (JSON)")
    p.add_argument("--tolerance", type=float, default=1e-9, help="relative residual (default 1e-9)")
    p.add_argument("--max-iterations", type=int, default=500, help="iteration bound (default 500)")
    p.add_argument("--backend", choices=["cholmod", "superlu"], help="sparse solver back end")


def run(args: argparse.Namespace) -> int:
    model, _ = load_target(args.model)
    if args.tolerance <= 0:
        from ..errors import ModelError

        raise ModelError(f"--tolerance must be > 0, got {args.tolerance}")
    progress = Progress("solving")
    try:
        result = solve(
            model,
            tolerance=args.tolerance,
            max_iterations=args.max_iterations,
            backend=args.backend,
            progress=progress,
        )
    finally:
        progress.close()
    print(format_summary(model, result))
    if args.output:
        write_result(args.output, model, result)
        print(f"wrote {args.output}")
    return 0 if result.converged else 1
