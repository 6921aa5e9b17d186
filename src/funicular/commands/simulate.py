"""``funicular simulate``: watch a model settle (time integration), write the final state.

A run is *settled* when the stop rules held (every particle slower than
``--until-still``, and the other limits given) **and** the form is in
equilibrium: its relative residual is at most ``--until-residual``, or
:data:`EQUILIBRIUM` when that is not given (the stop rules of
:class:`~funicular.solvers.dynamics.StopRules` decide). Speed alone is not
enough: with a tiny step or very stiff springs the particles barely move in
a step while the forces are far from balanced; such a run goes on to its
limit, its report says "stopped moving but not in equilibrium" and the
command exits 1.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelError
from ..io.outputs import Outputs
from ..io.result import StateResult, state_result, write_result
from ..model import Model
from ..options import DynamicsOptions
from ..solvers.dynamics import (
    DEFAULT_MAX_STEPS,
    EQUILIBRIUM_RESIDUAL,
    INTEGRATORS,
    Simulation,
    StepInfo,
    StopRules,
)
from ..solvers.dynamics import simulate as integrate
from ..state import State
from ._common import (
    add_overwrite_option,
    load_target,
    nonnegative_float,
    output_file,
    positive_float,
    positive_int,
)

NAME = "simulate"
HELP = "integrate the motion of a model (or built-in example) until it settles; write the result"
ORDER = 20

#: The relative residual a still form must reach to count as settled, unless
#: ``--until-residual`` says otherwise (the stop rules' own default).
EQUILIBRIUM = EQUILIBRIUM_RESIDUAL


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model or result file (JSON) or the name of a built-in example")
    p.add_argument("--integrator", choices=INTEGRATORS, default="implicit", help="default implicit")
    p.add_argument(
        "--dt", type=positive_float, default=1 / 30, help="time step in s (default 1/30)"
    )
    p.add_argument(
        "--until-still",
        type=positive_float,
        default=1e-4,
        metavar="V",
        help="stop once every particle is slower than V (default 1e-4 length units/s)",
    )
    p.add_argument(
        "--until-residual",
        type=positive_float,
        metavar="R",
        help=f"also ask the relative residual <= R (settled needs <= {EQUILIBRIUM:g} otherwise)",
    )
    p.add_argument(
        "--max-time", type=positive_float, default=60.0, help="time limit in s (default 60)"
    )
    p.add_argument(
        "--max-steps",
        type=positive_int,
        default=DEFAULT_MAX_STEPS,
        help=f"step limit (default {DEFAULT_MAX_STEPS})",
    )
    p.add_argument(
        "--damping", type=nonnegative_float, help="set every spring's damping coefficient to C"
    )
    p.add_argument(
        "--drag", type=nonnegative_float, default=0.0, help="viscous drag per particle (default 0)"
    )
    p.add_argument(
        "--kinetic-damping", action="store_true", help="reset velocities at kinetic-energy peaks"
    )
    p.add_argument("--record", type=output_file(".npz"), help="write the recorded frames (.npz)")
    p.add_argument(
        "--record-every",
        type=positive_int,
        default=1,
        metavar="N",
        help="record every N steps (default 1)",
    )
    p.add_argument("--gif", type=output_file(".gif"), help="render an animated GIF of the motion")
    p.add_argument("--mp4", type=output_file(".mp4"), help="render an MP4 (needs ffmpeg)")
    p.add_argument(
        "-o",
        "--output",
        type=output_file(".json"),
        help="result file to write (JSON, as `funicular solve`)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary only")
    add_overwrite_option(p)


class _Progress:
    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty() and not os.environ.get("FUNICULAR_QUIET")
        self._last = 0.0
        self._shown = False

    def __call__(self, state: State, info: StepInfo) -> None:
        now = time.monotonic()
        if not self.enabled or now - self._last < 0.1:
            return
        self._last = now
        self._shown = True
        sys.stderr.write(
            f"\rt = {state.time:9.3f} s  max speed {info.max_speed:9.3e}  "
            f"residual {info.relative_residual:9.3e}"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self._shown:
            sys.stderr.write("\r" + " " * 70 + "\r")
            sys.stderr.flush()


def _plan(args: argparse.Namespace) -> tuple[Outputs, dict[str, Path | None]]:
    """Check every output before any work: the files, and that ffmpeg is there for --mp4."""
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.model)
    paths = {
        "output": outputs.file(args.output, "-o", suffixes=(".json",), kind="result"),
        "record": outputs.file(args.record, "--record", suffixes=(".npz",), kind="frames"),
        "gif": outputs.file(args.gif, "--gif", suffixes=(".gif",), kind="gif"),
        "mp4": outputs.file(args.mp4, "--mp4", suffixes=(".mp4",), kind="mp4"),
    }
    if args.mp4:
        from ..plots.animation import mp4_available

        if not mp4_available():
            raise ModelError(
                "--mp4 needs the ffmpeg program (Debian: apt-get install ffmpeg); use --gif"
            )
    return outputs, paths


def in_equilibrium(run: Simulation, args: argparse.Namespace) -> bool:
    """Whether the final state balances its loads to the residual settling asks for."""
    limit = args.until_residual if args.until_residual is not None else EQUILIBRIUM
    return bool(np.isfinite(run.relative_residual) and run.relative_residual <= limit)


def result_of(model: Model, run: Simulation) -> StateResult:
    """A result-like record of the final state (for :func:`funicular.io.result.write_result`)."""
    return state_result(
        model,
        run.state.positions,
        converged=run.settled,
        iterations=run.steps,
        reason=run.reason,
        stability="not checked (time integration; run `funicular solve` on the result)",
    )


def _integrate(model: Model, positions, args: argparse.Namespace) -> Simulation:
    """The run itself, with the command's stop rules and a progress line on a terminal."""
    stop = StopRules(
        max_speed=args.until_still,
        relative_residual=args.until_residual,
        max_time=args.max_time,
        max_steps=args.max_steps,
    )
    recording = bool(args.record or args.gif or args.mp4)
    progress = _Progress(not args.json)
    try:
        options = DynamicsOptions(
            integrator=args.integrator,
            dt=args.dt,
            drag=args.drag,
            kinetic_damping=bool(args.kinetic_damping),
        )
        return integrate(
            model,
            options=options,
            stop=stop,
            record_every=args.record_every if recording else None,
            warm_start=None if positions is None else State.of(positions),
            progress=progress,
        )
    finally:
        progress.close()


def _summary(run: Simulation, args: argparse.Namespace) -> dict[str, Any]:
    return {
        "stop_reason": run.reason,
        "stopped_by": run.stopped_by,
        "settled": run.settled,
        "in_equilibrium": in_equilibrium(run, args),
        "time": run.time,
        "steps": run.steps,
        "max_speed": run.max_speed,
        "relative_residual": run.relative_residual,
        "kinetic_energy": run.kinetic_energy,
        "free_falling": list(run.free_falling),
        "integrator": args.integrator,
        "dt": args.dt,
    }


def _write(outputs: Outputs, paths: dict, model: Model, run: Simulation, summary: dict) -> None:
    """Write every planned output together (all or nothing)."""
    with outputs.writing() as staged:
        if paths["output"] is not None:
            write_result(staged(paths["output"]), model, result_of(model, run), dynamics=summary)
        if run.frames is None:
            return
        if paths["record"] is not None:
            from ..plots.animation import write_frames

            write_frames(staged(paths["record"]), run.frames, model)
        for key in ("gif", "mp4"):
            if paths[key] is not None:
                from ..plots.animation import render_animation

                render_animation(staged(paths[key]), model, run.frames)


def headline(run: Simulation) -> str:
    """How the run ended, in one line (an unsettled reason says whether it stopped moving)."""
    # a settled reason says so itself ("settled: max speed ...")
    return run.reason if run.settled else f"NOT settled: {run.reason}"


def _report(run: Simulation, args: argparse.Namespace, written: list) -> None:
    print(headline(run))
    print(
        f"t = {run.time:.6g} s, {run.steps} steps of {args.dt:.4g} s "
        f"[{args.integrator}], max speed {run.max_speed:.3e}, "
        f"relative residual {run.relative_residual:.3e}, time {run.seconds:.3f} s"
    )
    for path in written:
        print(f"wrote {path}")


def run(args: argparse.Namespace) -> int:
    outputs, paths = _plan(args)
    model, positions = load_target(args.model)
    if args.damping is not None:
        damping = np.full(model.n_springs, float(args.damping))
        model = model.replace(validate=False, springs_damping=damping)
    if not args.json:
        print(
            f"simulating {model.name or args.model}: {model.n_particles} particles, "
            f"{model.n_springs} springs [{args.integrator}, dt {args.dt:.4g} s]",
            flush=True,
        )
    result = _integrate(model, positions, args)
    summary = _summary(result, args)
    _write(outputs, paths, model, result, summary)
    if args.json:
        print(json.dumps(summary))
    else:
        _report(result, args, outputs.written)
    return 0 if result.settled else 1
