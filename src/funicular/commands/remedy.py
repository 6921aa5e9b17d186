"""``funicular remedy MODEL|RESULT --tension-only|--remove-compression|--subdivide``.

The paper's remedies for compression in a hanging form (see
:mod:`funicular.statics.remedies`), each reported before / after: counts of tension,
compression and slack members, the largest forces, the height of the form.
``--mesh`` only prints the mesh-pattern check. ``-o FILE`` writes the
remedied model's result file (its model embedded).
"""

from __future__ import annotations

import argparse
import json

from ..io.outputs import Outputs
from ..io.result import write_result
from ..statics.remedies import (
    mesh_pattern,
    remove_compression,
    solve_tension_only,
    subdivide_compression,
)
from ._common import add_overwrite_option, load_target, output_file, positive_int

NAME = "remedy"
HELP = "make a hanging form tension-only: cables, removal or subdivision of compression members"
ORDER = 31


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", help="model / result file (JSON) or the name of a built-in example")
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("--tension-only", action="store_true", help="every spring a cable; re-solve")
    how.add_argument(
        "--remove-compression", action="store_true", help="remove compression members, re-solve"
    )
    how.add_argument(
        "--subdivide", action="store_true", help="subdivide compression members one by one"
    )
    how.add_argument("--mesh", action="store_true", help="only the mesh-pattern check")
    p.add_argument(
        "--max-rounds", type=positive_int, default=50, help="bound on the re-solves (50)"
    )
    p.add_argument(
        "-o", "--output", type=output_file(".json"), help="result file of the remedied form (JSON)"
    )
    add_overwrite_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _line(name: str, r: dict) -> str:
    return (
        f"{name:>6}: {r['tension']} tension, {r['compression']} compression, {r['slack']} slack; "
        f"max tension {r['max_tension']:.6g}, max compression {abs(r['max_compression']):.6g}; "
        f"height {r['height']:.6g}"
    )


def _remedy(model, args: argparse.Namespace):
    """The remedy the options ask for, and the word for what it did to members."""
    if args.tension_only:
        return solve_tension_only(model), "slack"
    if args.remove_compression:
        return remove_compression(model, max_rounds=args.max_rounds), "removed"
    return subdivide_compression(model, max_rounds=args.max_rounds), "subdivided"


def _document(remedy, what: str, pattern: dict) -> dict:
    return {
        "remedy": what,
        "before": remedy.before,
        "after": remedy.after,
        what: remedy.changed,
        "needed": remedy.needed,
        "rounds": remedy.rounds,
        "converged": remedy.converged,
        "reason": remedy.reason,
        "history": remedy.history,
        "mesh_pattern": pattern,
    }


def _print_report(remedy, what: str, pattern: dict) -> None:
    print(_line("before", remedy.before))
    print(_line("after", remedy.after))
    shown = ", ".join(str(s) for s in remedy.changed[:30])
    more = f" and {len(remedy.changed) - 30} more" if len(remedy.changed) > 30 else ""
    print(f"{what}: {shown or 'none'}{more}")
    if remedy.needed:
        print("needed against a mechanism: " + ", ".join(str(s) for s in remedy.needed))
    print(remedy.reason)
    print(f"mesh pattern: {pattern['note']}")


def run(args: argparse.Namespace) -> int:
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.target)
    target = outputs.file(args.output, "-o", suffixes=(".json",), kind="result")
    model, _ = load_target(args.target)
    pattern = mesh_pattern(model)
    if args.mesh:
        print(json.dumps(pattern, indent=1) if args.json else f"mesh pattern: {pattern['note']}")
        return 0
    remedy, what = _remedy(model, args)
    if target is not None:
        with outputs.writing() as staged:
            write_result(staged(target), remedy.model, remedy.result)
    if args.json:
        print(json.dumps(_document(remedy, what, pattern), indent=1))
    else:
        _print_report(remedy, what, pattern)
        for path in outputs.written:
            print(f"wrote {path}")
    return 0 if remedy.converged else 1
