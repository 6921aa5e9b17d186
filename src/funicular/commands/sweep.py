"""``funicular sweep``: solve a family of variants and tabulate their metrics."""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import time
from pathlib import Path

from ..errors import FunicularError, ModelError
from ..sweep import (
    MAX_PARTICLES,
    MAX_SPRINGS,
    MAX_VARIANTS,
    METRICS,
    best_variant,
    parse_setting,
    plan_sweep,
    run_sweep,
)
from ._common import bounded_tolerance

NAME = "sweep"
HELP = "solve a family of variants of a model (parameter sweep) and tabulate their metrics"
ORDER = 40

_EPILOG = """\
parameters (--vary NAME=START:STOP:COUNT or NAME=V1,V2,...):
  any numeric parameter of a built-in example's builder (n, spacing, mass, ...), and for
  any model: rest_length_scale[:GROUP], stiffness_scale[:GROUP], gravity (magnitude),
  support.INDEX.x|y|z (a support's coordinate), load.INDEX (a point load's magnitude).

examples:
  funicular sweep chain-40 --vary rest_length_scale=1.0:1.3:7 --figures
  funicular sweep grid-25 --set n=11 --vary rest_length_scale=1.0:1.1:5 --vary gravity=5:15:3
  funicular sweep grid-25 --vary stiffness_scale=0.5:2:4 --workers 2
  funicular sweep model.json --vary load.12=0:50:6 --scheduler tcp://127.0.0.1:8786

exit status: 0 every variant converged, 1 some did not (recorded in their rows), 2 bad input,
130 interrupted (the rows finished are kept: run again with --resume).
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = _EPILOG
    p.add_argument("model", help="model file (JSON) or the name of a built-in example")
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="NAME=START:STOP:COUNT",
        help="a parameter to sweep (repeat for several)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="hold an example builder parameter at VALUE (repeatable)",
    )
    how = p.add_mutually_exclusive_group()
    how.add_argument("--grid", action="store_true", help="every combination (default)")
    how.add_argument("--random", type=int, metavar="N", help="N random draws within the ranges")
    p.add_argument(
        "--seed", type=seed_value, default=0, help="seed of the random draws (default 0)"
    )
    p.add_argument("-o", "--output", help="output folder (default sweep-NAME)")
    p.add_argument("--workers", type=int, help="local processes (or LocalCluster workers)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="tcp://HOST:PORT of a Dask scheduler, or 'local' to start a LocalCluster",
    )
    p.add_argument("--resume", action="store_true", help="continue the sweep in the folder")
    p.add_argument("--results", action="store_true", help="write every variant's result file")
    p.add_argument("--figures", action="store_true", help="draw the gallery and metric plots")
    p.add_argument(
        "--metric",
        default="load_path",
        metavar="METRIC",
        choices=sorted(k for k, (kind, _) in METRICS.items() if kind == "float"),
        help="the metric the best variant minimises (default load_path)",
    )
    p.add_argument(
        "--plot",
        action="append",
        metavar="METRIC",
        help="metrics to plot against the parameters (default: the --metric one and sag)",
    )
    p.add_argument(
        "--chain",
        type=int,
        default=8,
        help="warm-start runs of up to N neighbouring variants, one task each "
        "(default 8; 1 solves every variant from its drawn form)",
    )
    p.add_argument("--format", choices=["parquet", "csv"], help="table format")
    p.add_argument(
        "--tolerance",
        type=bounded_tolerance(),
        default=1e-9,
        help="relative residual, at most 1e-2 (default 1e-9)",
    )
    p.add_argument("--max-iterations", type=int, default=500, help="per variant (default 500)")
    p.add_argument(
        "--max-variants",
        type=int,
        default=MAX_VARIANTS,
        metavar="N",
        help=f"refuse a sweep of more variants (default {MAX_VARIANTS})",
    )
    p.add_argument(
        "--max-particles",
        type=int,
        default=MAX_PARTICLES,
        metavar="N",
        help="refuse a variant of more particles, estimated before building "
        f"(default {MAX_PARTICLES})",
    )
    p.add_argument(
        "--max-springs",
        type=int,
        default=MAX_SPRINGS,
        metavar="N",
        help=f"refuse a variant of more springs, estimated before building (default {MAX_SPRINGS})",
    )


def seed_value(text: str) -> int:
    """A seed of random draws: a whole number >= 0 (``1e3`` is 1000).

    >>> seed_value("-1")
    Traceback (most recent call last):
    argparse.ArgumentTypeError: must be a whole number >= 0, got -1
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value.is_integer() and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text}")
    return int(value)


#: The sweep library's parameter names and the options of this command that set them.
OPTIONS = {
    "vary": "--vary",
    "fixed": "--set",
    "samples": "--random",
    "chain": "--chain",
    "tolerance": "--tolerance",
    "max_iterations": "--max-iterations",
    "max_variants": "--max-variants",
    "max_particles": "--max-particles",
    "max_springs": "--max-springs",
    "workers": "--workers",
    "scheduler": "--scheduler",
    "fmt": "--format",
}
# a parameter name that starts a message, or follows "(", "in " or "pass "
_NAMED = re.compile(r"(^|\(|\bin |\bpass )(" + "|".join(OPTIONS) + r")\b(?![=\w])")


def as_options(message: str) -> str:
    """A sweep library message with its parameter names written as this command's options.

    >>> as_options("vary n: the parameter is also given in fixed")
    '--vary n: the parameter is also given in --set'
    >>> as_options("s already holds a sweep; pass resume=True to continue it")
    's already holds a sweep; pass --resume to continue it'
    """
    message = _NAMED.sub(lambda m: m.group(1) + OPTIONS[m.group(2)], message)
    return message.replace("resume=True", "--resume")


class ProgressBar:
    """Variants done, as a bar on a terminal (stderr); silent when piped or FUNICULAR_QUIET.

    >>> import io
    >>> out = io.StringIO()
    >>> bar = ProgressBar(stream=out, enabled=True, width=10)
    >>> bar(5, 10)
    >>> "[#####.....]    5/10 variants" in out.getvalue()
    True
    """

    def __init__(self, stream=None, enabled: bool | None = None, width: int = 30) -> None:
        self.stream = stream or sys.stderr
        if enabled is None:
            enabled = self.stream.isatty() and not os.environ.get("FUNICULAR_QUIET")
        self.enabled = enabled
        self.width = width
        self._start: tuple[float, int] | None = None
        self._last = -1.0
        self._shown = False

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if self._start is None:
            self._start = (now, done)
        if done < total and now - self._last < 0.1:
            return
        self._last = now
        filled = int(self.width * done / total) if total else self.width
        bar = "#" * filled + "." * (self.width - filled)
        started, first = self._start
        rate = (done - first) / (now - started) if now > started else 0.0
        eta = f"  {rate:.2f}/s  ETA {_clock((total - done) / rate)}" if rate > 0 else ""
        digits = len(str(total))
        self.stream.write(f"\rsweep [{bar}] {done:{digits + 2}d}/{total} variants{eta}   ")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self.enabled and self._shown:
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except FunicularError as exc:
        raise type(exc)(as_options(str(exc))) from None


def _run(args: argparse.Namespace) -> int:
    if args.output is not None and not args.output.strip():  # a typing error, not the default
        raise ModelError("-o must name a folder, got an empty string")
    fixed = dict(parse_setting(s) for s in args.set)
    plan = plan_sweep(
        args.model,
        args.vary,
        fixed=fixed,
        mode="random" if args.random is not None else "grid",
        samples=args.random,
        seed=args.seed,
        chain=args.chain,
        tolerance=args.tolerance,
        max_iterations=args.max_iterations,
        max_variants=args.max_variants,
        max_particles=args.max_particles,
        max_springs=args.max_springs,
    )
    if args.workers is not None and args.workers < 1:
        raise ModelError(f"--workers must be >= 1, got {args.workers}")
    metrics = args.plot or [args.metric, "sag"]
    for m in metrics:
        if m not in METRICS or METRICS[m][0] not in ("float", "int"):
            raise ModelError(f"--plot {m}: not a numeric metric")
    output = Path(args.output or f"sweep-{Path(plan.target).stem}")
    if args.figures and args.resume:  # the forms kept are drawn: refuse a corrupt one now
        from ..plots.sweep import check_forms

        check_forms(output)
    if args.scheduler:
        where = f"Dask ({args.scheduler})"
    elif args.workers and args.workers > 1:
        where = f"{args.workers} local processes"
    else:
        where = "this process"
    warm = f"warm-start runs of up to {plan.chain}" if plan.chain > 1 else "no warm start"
    print(
        f"sweep of {plan.target}: {len(plan.variants)} variants in {len(plan.tasks)} tasks "
        f"({warm}) on {where}"
    )
    bar = ProgressBar()
    try:
        report = run_sweep(
            plan,
            output,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            results=args.results,
            fmt=args.format,
            progress=bar,
        )
    except KeyboardInterrupt:
        bar.close()
        print(
            f"interrupted: the rows finished are kept in {output}; "
            "run the same command with --resume to go on",
            file=sys.stderr,
        )
        raise
    bar.close()
    rows = report.rows
    converged = sum(1 for r in rows if r["converged"])
    errors = sum(1 for r in rows if r["error"])
    print(
        f"{converged} converged, {len(rows) - converged - errors} not converged, {errors} failed "
        f"({report.solved} solved now, {report.skipped} kept from before) in {report.seconds:.2f} s"
    )
    for r in report.failed[:5]:
        print(f"  variant {r['variant']}: {r['error'] or r['reason']}")
    best = best_variant(rows, args.metric)
    if best is not None:
        values = ", ".join(f"{n}={best[n]!r}" for n in plan.names)
        print(f"best {args.metric} {best[args.metric]:.6g} at variant {best['variant']} ({values})")
    print(f"wrote {report.table}")
    if args.figures:
        from ..plots.sweep import gallery, metrics_plot

        g = gallery(output, output / "gallery.png", metric=args.metric)
        m = metrics_plot(output, output / "metrics.png", metrics=metrics, best=args.metric)
        print(f"wrote {g}\nwrote {m}")
    return 0 if converged == len(rows) else 1
