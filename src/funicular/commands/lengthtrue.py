"""``funicular length-true MODEL``: rest lengths for a form with every spring at its design length.

``--lengths drawn`` (default) keeps the lengths as drawn, ``rest`` the rest
lengths, ``scale:F`` F times the drawn lengths. ``-o FILE`` writes the result
file; its embedded model carries the rest lengths found.
"""

from __future__ import annotations

import argparse
import json
import math

from ..errors import ModelError
from ..io.outputs import Outputs
from ..io.result import write_result
from ..statics.lengthtrue import LENGTH_ERROR_MEANING, length_true, scaled_lengths
from ._common import add_overwrite_option, bounded_tolerance, load_target, output_file, positive_int

NAME = "length-true"
HELP = "find rest lengths so that every spring hangs at its design length (length-true form)"
ORDER = 32


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", help="model file (JSON) or the name of a built-in example")
    p.add_argument(
        "--lengths", default="drawn", help="drawn (default), rest, or scale:F (F × drawn)"
    )
    p.add_argument(
        "--tolerance",
        type=bounded_tolerance(LENGTH_ERROR_MEANING),
        default=1e-9,
        help="relative length error, at most 1e-2 (1e-9)",
    )
    p.add_argument(
        "--max-iterations", type=positive_int, default=100, help="bound on the updates (100)"
    )
    p.add_argument(
        "--method", choices=["auto", "newton", "update"], default="auto", help="route (auto)"
    )
    p.add_argument("-o", "--output", type=output_file(".json"), help="result file to write (JSON)")
    add_overwrite_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _lengths(model, text: str) -> object:
    """``drawn`` / ``rest`` as they are; ``scale:F`` as F times the drawn lengths."""
    if not text.startswith("scale:"):
        return text
    try:
        factor = float(text[6:])
    except ValueError:
        raise ModelError(f"--lengths scale:F needs a number, got {text!r}") from None
    if not (math.isfinite(factor) and factor > 0):
        raise ModelError(f"--lengths scale:F needs a finite number > 0, got {text!r}")
    return scaled_lengths(model, factor)


def _print_report(lt) -> None:
    print(f"{'converged' if lt.converged else 'NOT converged'}: {lt.reason}")
    print(
        f"largest relative length error {lt.length_error:.3e} after {lt.iterations} "
        f"rest-length update(s); history " + " ".join(f"{e:.2e}" for e in lt.history)
    )


def run(args: argparse.Namespace) -> int:
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.target)
    target = outputs.file(args.output, "-o", suffixes=(".json",), kind="result")
    model, _ = load_target(args.target)
    lt = length_true(
        model,
        lengths=_lengths(model, args.lengths),
        tolerance=args.tolerance,
        max_iterations=args.max_iterations,
        method=args.method,
    )
    if target is not None:
        with outputs.writing() as staged:
            write_result(staged(target), lt.model, lt.result)
    if args.json:
        doc = {
            "converged": lt.converged,
            "length_error": lt.length_error,
            "iterations": lt.iterations,
            "history": list(lt.history),
            "reason": lt.reason,
        }
        print(json.dumps(doc, indent=1))
    else:
        _print_report(lt)
        for path in outputs.written:
            print(f"wrote {path}")
    return 0 if lt.converged else 1
