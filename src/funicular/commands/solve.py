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
    p.add_argument(
        "--tension-only",
        action="store_true",
        help="every spring a cable (slack in compression); report which went slack",
    )


def run(args: argparse.Namespace) -> int:
    model, _ = load_target(args.model)
    if args.tolerance <= 0:
        from ..errors import ModelError

        raise ModelError(f"--tolerance must be > 0, got {args.tolerance}")
    if getattr(args, "tension_only", False):
        from ..remedies import tension_only

        model = tension_only(model)
    from ..determinacy import determinacy_summary

    line, warning = determinacy_summary(model)  # of the drawn form, printed after the summary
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
    print(f"as drawn, {line}" + (f"\n{warning}" if warning else ""))
    if getattr(args, "tension_only", False):
        slack = [int(i) for i in (result.forces == 0).nonzero()[0]]
        shown = ", ".join(str(i) for i in slack[:30]) + (" ..." if len(slack) > 30 else "")
        print(f"tension-only: {len(slack)} member(s) slack{': ' + shown if slack else ''}")
    if args.output:
        write_result(args.output, model, result)
        print(f"wrote {args.output}")
    return 0 if result.converged else 1
