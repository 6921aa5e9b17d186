"""``funicular optimize MODEL|NAME --goals GOALS.json -o RESULT.json``: design by goals.

Finds the parameters the goals file names (rest lengths, stiffnesses, force
densities, support coordinates, loads) whose exact equilibrium best meets its goals,
subject to its constraints. Prints progress on long runs (stderr), then a report:
loss before and after, each goal's worst error in the model's units, each
constraint met or violated, the parameters at their bounds, the time. RESULT.json is
a ``funicular-result`` of the optimised form: its embedded ``model`` is the
optimised model (``funicular solve`` on it reproduces the form) and an
``optimization`` block records the run.

Exit codes: 0 converged, 1 stopped without converging (the result is still written
and marked ``"converged": false`` in its ``optimization`` block), 2 bad input (an
unknown kind, a selection out of range, a target of the wrong shape, min > max, a
parameter kind the model cannot take): the message names the item, nothing is
written.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ..errors import ModelError
from ..io.outputs import Outputs
from ..io.result import result_document
from ..linalg import BACKENDS
from ..model import write_json_atomic
from ..options import OptimizerOptions
from ._common import add_overwrite_option, load_target, output_file

NAME = "optimize"
HELP = "design by goals: find rest lengths, force densities, supports or loads meeting a goals file"
ORDER = 12

_UNITS = {
    "position": "length",
    "length": "length",
    "force": "force",
    "equal_force": "force",
    "equal_length": "length",
    "reaction": "force",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model / result file (JSON) or the name of a built-in example")
    p.add_argument(
        "--goals",
        required=True,
        help="goals file (funicular-goals JSON) or the name of a shipped one "
        "(grid-25-rise, cathedral-crowns, cable-net)",
    )
    p.add_argument("-o", "--output", type=output_file(".json"), help="result file to write (JSON)")
    p.add_argument(
        "--method",
        type=str.lower,
        choices=["l-bfgs-b", "slsqp", "trust-constr", "least-squares", "gauss-newton"],
        help="optimiser (default: the goals file's, else SLSQP with constraints, gauss-newton "
        "on small or shape-matching force-density designs, L-BFGS-B otherwise)",
    )
    p.add_argument("--max-iterations", type=int, help="iteration bound (default: the goals')")
    p.add_argument("--backend", choices=BACKENDS, help="sparse solver back end")
    p.add_argument(
        "--tension-only",
        action="store_true",
        help="every spring a cable (slack in compression), as for funicular solve",
    )
    p.add_argument(
        "--no-target-start",
        action="store_true",
        help="with position goals on every free coordinate, do not start from the values "
        "that balance the target form (start from the model's)",
    )
    p.add_argument("--figure", metavar="BASE", help="write BASE.png / BASE.svg: before and after")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    add_overwrite_option(p)


def _unit(model, kind: str) -> str:
    if kind == "load_path":
        return f"{model.units.get('force', '')}·{model.units.get('length', '')}"
    return model.units.get(_UNITS[kind], "")


def _percent(fraction: float) -> str:
    """A relative size with three significant digits: 0.00234 -> '0.234 %'."""
    return f"{100.0 * fraction:.3g} %"


def _report_lines(model, result) -> list[str]:
    head = f"{'converged' if result.converged else 'NOT converged'}: {result.reason}"
    if result.converged and result.reason.startswith("converged"):
        head = result.reason  # its words say so already
    lines = [
        head,
        f"loss {result.loss_initial:.6g} -> {result.loss:.6g} in {result.iterations} "
        f"iterations ({result.evaluations} equilibrium solves), {result.method}",
    ]
    if result.report.start == "target form":
        lines.append(
            "start: the values that balance the target form (out of balance by "
            f"{result.start_imbalance:.3g} of the load scale), loss {result.history[1]:.6g}"
        )
    for g in result.goals:
        what = "load path" if g["kind"] == "load_path" else "worst error"
        unit = _unit(model, g["kind"])
        lines.append(
            f"goal {g['goal']} ({g['kind']}, {g['items']} items): {what} {g['worst']:.6g} "
            f"{unit} = {_percent(g['relative_worst'])} of the {g['scale_name']} "
            f"{g['scale']:.4g} {unit} (was {g['worst_initial']:.6g} {unit}), "
            f"loss {g['loss']:.6g}"
        )
    for c in result.constraints:
        bound = " and ".join(
            f"{side} {c[key]:g}"
            for side, key in ((">=", "min"), ("<=", "max"))
            if c[key] is not None
        )
        unit = model.units.get("force" if c["kind"] == "force" else "length", "")
        state = "met" if c["met"] else f"VIOLATED by {c['violation']:.6g} {unit}"
        item = "particle" if c["kind"] == "position" else "spring"
        lines.append(
            f"constraint {c['constraint']} ({c['kind']} {bound}): {state}; worst "
            f"{c['worst_value']:.6g} {unit} at {item} {c['worst_item']}"
        )
    at = [(i, t) for i, t in enumerate(result.parameter_table, 1) if t["at_bounds"]]
    total = sum(len(t["values"]) for t in result.parameter_table)
    if at:
        shown = ", ".join(f"parameter {i} ({t['kind']}): {t['at_bounds']}" for i, t in at)
        lines.append(f"parameters at their bounds: {shown} (of {total} values)")
    else:
        lines.append(f"parameters at their bounds: none (of {total} values)")
    lines.append(f"time {result.seconds:.3f} s; equilibrium: {result.equilibrium.reason}")
    return lines


class _Progress:
    """A progress line on stderr at most once a second (after the first second)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.started = time.monotonic()
        self.last = self.started

    def __call__(self, step) -> None:
        now = time.monotonic()
        if not self.enabled or now - self.last < 1.0:
            return
        self.last = now
        print(
            f"iteration {step.iteration:5d}  loss {step.loss:.6e}  worst goal error "
            f"{step.worst:.4g}  {step.seconds:7.1f} s",
            file=sys.stderr,
            flush=True,
        )


def run(args: argparse.Namespace) -> int:
    from ..design import optimize, read_goals
    from ..design.goals_file import shipped_goals_path

    goals = args.goals
    if not Path(goals).exists() and not goals.endswith(".json"):
        goals = shipped_goals_path(goals)
    outputs, result_file, figure = _plan(args, goals)
    model, positions = load_target(args.model)
    if positions is not None:
        model = model.replace(validate=False, positions=positions)  # start from its form
    if args.tension_only:
        from ..statics.remedies import tension_only

        model = tension_only(model)
    if args.max_iterations is not None and args.max_iterations < 1:
        raise ModelError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    design = read_goals(goals, model)
    before = None
    if args.figure:
        from ..solvers.static import solve

        before = solve(model, backend=args.backend)
    sizes = ", ".join(f"{e.kind} ×{e.size}" for e in design.parameters.entries)
    if not args.json:
        print(
            f"optimising {design.parameters.size} parameters ({sizes}) for "
            f"{len(design.goals)} goal(s) and {len(design.constraints)} constraint(s)",
            flush=True,
        )
    options = OptimizerOptions(
        method=args.method,
        max_iterations=args.max_iterations,
        backend=args.backend,
        target_start=not args.no_target_start,
    )
    result = optimize(model, design, options=options, callback=_Progress(not args.json))
    block = result.to_dict()
    del block["state"]  # the result file's particles and springs hold it
    if args.json:
        report = dict(block)
        report["equilibrium"] = {
            "converged": bool(result.equilibrium.converged),
            "reason": result.equilibrium.reason,
        }
        print(json.dumps(report, indent=1, allow_nan=False))
    else:
        print("\n".join(_report_lines(model, result)))
    with outputs.writing() as staged:
        if result_file is not None:
            doc = result_document(result.model, result.equilibrium, optimization=block)
            write_json_atomic(staged(result_file), doc)
        if figure is not None:
            from ..plots.figures import save
            from ..plots.optimize import optimization_figure

            base = staged(figure).with_name(Path(args.figure).name)
            save(optimization_figure(model, before, result), base)
    if not args.json:
        if result_file is not None:
            print(f"wrote {args.output}")
        if figure is not None:
            print("wrote " + ", ".join(str(p) for p in outputs.written if p != result_file))
    return 0 if result.converged else 1


def _plan(args: argparse.Namespace, goals) -> tuple[Outputs, Path | None, Path | None]:
    """Check every output before any work: ``-o`` and the two files of ``--figure``.

    Returns the plan, the result file and the figure's PNG (its SVG is beside it).
    """
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.model)
    outputs.input(goals)
    result_file = outputs.file(args.output, "-o", suffixes=(".json",), kind="result")
    figure = None
    if args.figure is not None:
        if not args.figure.strip():
            raise ModelError("--figure must name a file, got an empty string")
        png = outputs.file(f"{args.figure}.png", "--figure", kind="figure")
        outputs.file(f"{args.figure}.svg", "--figure", kind="figure")
        figure = png
    return outputs, result_file, figure
