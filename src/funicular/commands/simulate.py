"""``funicular simulate``: watch a model settle (time integration), write the final state."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from ..errors import ModelError
from ..io.result import StateResult, state_result, write_result
from ..model import Model
from ..solvers.dynamics import INTEGRATORS, Simulation, StepInfo, StopRules, simulate
from ..state import State
from ._common import load_target

NAME = "simulate"
HELP = "integrate the motion of a model (or built-in example) until it settles; write the result"
ORDER = 20


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model or result file (JSON) or the name of a built-in example")
    p.add_argument("--integrator", choices=INTEGRATORS, default="implicit", help="default implicit")
    p.add_argument("--dt", type=float, default=1 / 30, help="time step in s (default 1/30)")
    p.add_argument(
        "--until-still",
        type=float,
        default=1e-4,
        metavar="V",
        help="stop once every particle is slower than V (default 1e-4 length units/s)",
    )
    p.add_argument(
        "--until-residual", type=float, metavar="R", help="also ask the relative residual <= R"
    )
    p.add_argument("--max-time", type=float, default=60.0, help="time limit in s (default 60)")
    p.add_argument("--max-steps", type=int, help="step limit")
    p.add_argument("--damping", type=float, help="set every spring's damping coefficient to C")
    p.add_argument("--drag", type=float, default=0.0, help="viscous drag per particle (default 0)")
    p.add_argument(
        "--kinetic-damping", action="store_true", help="reset velocities at kinetic-energy peaks"
    )
    p.add_argument("--record", metavar="FILE.npz", help="write the recorded frames")
    p.add_argument(
        "--record-every", type=int, default=1, metavar="N", help="record every N steps (default 1)"
    )
    p.add_argument("--gif", metavar="FILE", help="render an animated GIF of the motion")
    p.add_argument("--mp4", metavar="FILE", help="render an MP4 (needs ffmpeg)")
    p.add_argument("-o", "--output", help="result file to write (JSON, as `funicular solve`)")
    p.add_argument("--json", action="store_true", help="print a JSON summary only")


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


def _check(args: argparse.Namespace) -> None:
    positive = {"--dt": args.dt, "--until-still": args.until_still, "--max-time": args.max_time}
    if args.until_residual is not None:
        positive["--until-residual"] = args.until_residual
    for flag, value in positive.items():
        if not (np.isfinite(value) and value > 0):
            raise ModelError(f"{flag} must be a finite number > 0, got {value}")
    for flag, value in (("--damping", args.damping), ("--drag", args.drag)):
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise ModelError(f"{flag} must be a finite number >= 0, got {value}")
    if args.max_steps is not None and args.max_steps < 1:
        raise ModelError(f"--max-steps must be >= 1, got {args.max_steps}")
    if args.record_every < 1:
        raise ModelError(f"--record-every must be >= 1, got {args.record_every}")
    if args.record and not args.record.endswith(".npz"):
        raise ModelError(f"--record writes a .npz file, got {args.record!r}")
    if args.gif and not args.gif.lower().endswith(".gif"):
        raise ModelError(f"--gif writes a .gif file, got {args.gif!r}")
    if args.mp4:
        from ..animation import mp4_available

        if not args.mp4.lower().endswith(".mp4"):
            raise ModelError(f"--mp4 writes a .mp4 file, got {args.mp4!r}")
        if not mp4_available():
            raise ModelError(
                "--mp4 needs the ffmpeg program (Debian: apt-get install ffmpeg); use --gif"
            )


def result_of(model: Model, run: Simulation) -> StateResult:
    """A result-like record of the final state (for :func:`funicular.io.result.write_result`)."""
    return state_result(
        model,
        run.state.positions,
        converged=run.settled,
        iterations=run.steps,
        reason=run.stop_reason,
        stability="not checked (time integration; run `funicular solve` on the result)",
    )


def run(args: argparse.Namespace) -> int:
    _check(args)
    model, positions = load_target(args.model)
    if args.damping is not None:
        model.springs_damping = np.full(model.n_springs, float(args.damping))
    stop = StopRules(
        max_speed=args.until_still,
        relative_residual=args.until_residual,
        max_time=args.max_time,
        max_steps=args.max_steps,
    )
    state = None if positions is None else State.of(positions)
    recording = bool(args.record or args.gif or args.mp4)
    progress = _Progress(not args.json)
    try:
        result = simulate(
            model,
            integrator=args.integrator,
            dt=args.dt,
            drag=args.drag,
            kinetic_damping=args.kinetic_damping,
            stop=stop,
            record_every=args.record_every if recording else None,
            state=state,
            progress=progress,
        )
    finally:
        progress.close()
    summary = {
        "stop_reason": result.stop_reason,
        "stopped_by": result.stopped_by,
        "settled": result.settled,
        "time": result.time,
        "steps": result.steps,
        "max_speed": result.max_speed,
        "relative_residual": result.relative_residual,
        "kinetic_energy": result.kinetic_energy,
        "free_falling": list(result.free_falling),
        "integrator": args.integrator,
        "dt": args.dt,
    }
    written = []
    if args.output:
        write_result(args.output, model, result_of(model, result), dynamics=summary)
        written.append(args.output)
    if args.record and result.frames is not None:
        from ..animation import write_frames

        write_frames(args.record, result.frames, model)
        written.append(args.record)
    for target in (args.gif, args.mp4):
        if target and result.frames is not None:
            from ..animation import render_animation

            render_animation(target, model, result.frames)
            written.append(target)
    if args.json:
        print(json.dumps(summary))
    else:
        # a settled reason says so itself ("settled: max speed ...")
        print(result.stop_reason if result.settled else f"NOT settled: {result.stop_reason}")
        print(
            f"t = {result.time:.6g} s, {result.steps} steps of {args.dt:.4g} s "
            f"[{args.integrator}], max speed {result.max_speed:.3e}, "
            f"relative residual {result.relative_residual:.3e}, time {result.seconds:.3f} s"
        )
        for path in written:
            print(f"wrote {path}")
    return 0 if result.settled else 1
