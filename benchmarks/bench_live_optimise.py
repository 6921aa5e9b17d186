"""How often the live viewer's optimiser shows a new form, by net size.

A hanging N × N grid (corners supported) gets a flat plateau as its goal (the
middle quarter of its particles at one height, 0.5 above the highest of them)
with every rest length free in [0.05, 3]; the viewer's :class:`Optimiser` runs a
fixed number of iterations, publishing at most 30 forms a second into a session.
Printed per size: particles, iterations, seconds, iterations per second, forms
written per second, and the cost of writing one form into the session
(``replace_model`` + apply), to tell the optimiser's own speed from the viewer's.

Run::

    python benchmarks/bench_live_optimise.py [--sides 10 20 32] [--iterations 20]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from funicular.examples.nets import grid_net
from funicular.live.goals import GoalBoard, Optimiser
from funicular.session import Session


def run(side: int, iterations: int) -> dict:
    model = grid_net(side, side, supports="corners", stiffness=1e4)
    session = Session(model)
    session.solve_static()
    session.flush()
    x = np.array(session.state.positions)
    quarter = range(side // 4, side - side // 4)
    block = [r * side + c for r in quarter for c in quarter]
    board = GoalBoard()
    board.set_parameter(session.model, "rest_length", "all", low=0.05, high=3.0)
    board.target_height(session.model, x, block, float(x[block, 2].max()) + 0.5)
    board.set_optimizer(max_iterations=iterations)
    run = Optimiser(session, board, rate=30.0)
    started = time.perf_counter()
    run.start()
    run.wait()
    seconds = time.perf_counter() - started
    form = run.result.model
    t = time.perf_counter()
    for _ in range(5):
        session.replace_model(form, token="bench")
        session.flush()
    write = (time.perf_counter() - t) / 5
    session.stop()
    done = run.progress.iteration
    return {
        "particles": model.n_particles,
        "iterations": done,
        "seconds": seconds,
        "iterations_per_s": done / seconds,
        "forms_per_s": run.frames / seconds,
        "write_ms": 1e3 * write,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="+", default=[10, 20, 32])
    parser.add_argument("--iterations", type=int, default=20)
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    print(f"{'particles':>9} {'iters':>6} {'s':>7} {'iter/s':>7} {'forms/s':>8} {'write ms':>9}")
    for side in args.sides:
        r = run(side, args.iterations)
        print(
            f"{r['particles']:>9} {r['iterations']:>6} {r['seconds']:>7.2f} "
            f"{r['iterations_per_s']:>7.2f} {r['forms_per_s']:>8.2f} {r['write_ms']:>9.1f}"
        )


if __name__ == "__main__":
    main()
