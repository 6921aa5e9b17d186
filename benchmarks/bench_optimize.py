"""Design by goals against jax_fdm on jax_fdm's own problems, side by side in one run.

Problems (same goals, bounds, start and optimiser — SciPy's L-BFGS-B — for both):

1. ``cable-net``: jax_fdm's documented cable net, a 10 m square grid of N×N nodes
   held at its corners (two raised 5 m); every force density ≥ 0.1; boundary cables
   at force 20, interior cables of length 1.
2. ``shape``: a compression grid held along its edge under −0.1 point loads; the
   target form comes from random q in [−3, −0.5]; restart from q = −1, q in
   [−20, −0.01]; every free node's position is a goal.
3. ``elastic``: the same shape matching with elastic springs and rest lengths as
   the parameters (no peer runs this one): a hanging grid, rest lengths from the
   target's random ones recovered from uniform ones (L-BFGS-B, and from the uniform
   ones also SciPy's least-squares on the positions' residuals).

Each goal is weighted 1 / (its item count) in jax_fdm, so that its summed squared
error is funicular's mean squared error: both minimise the same function, and the
final loss of both is computed by funicular from the final force densities. The
jax_fdm time is its optimisation alone (the JIT warm-up is excluded: its optimiser's
SciPy call is timed). NumPy's BLAS runs on one thread for both (threadpoolctl), as
funicular's optimiser sets it; on a shared machine only the side-by-side ratio of
one run means anything.

Run (needs ``pip install 'funicular[bench]'`` for jax_fdm)::

    python benchmarks/bench_optimize.py                       # 11 and 31 (and 51 with --sides)
    python benchmarks/bench_optimize.py --sides 11 31 51 --elastic 10 30 100

Problem 2 and 3 also run with funicular's default start for shape goals: the values
that hold the target form in equilibrium (one sparse linear least-squares solve),
from which the optimiser only confirms the optimum; jax_fdm has no such start, so
that row is funicular's time to the answer, not a like-for-like optimiser race.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import time

import numpy as np
from threadpoolctl import threadpool_limits

from funicular import solve
from funicular.design import loss_and_gradient, optimize
from funicular.examples import cable_net, compression_grid, grid


def cable_goals(model, tolerance: float) -> dict:
    return {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "force_density", "springs": "all", "min": 0.1}],
        "goals": [
            {"kind": "force", "springs": {"group": "boundary"}, "target": 20.0},
            {"kind": "length", "springs": {"group": "interior"}, "target": 1.0},
        ],
        "optimizer": {"max_iterations": 1000, "tolerance": tolerance},
    }


def shape_problem(n: int, seed: int = 0):
    model = compression_grid(n)
    rng = np.random.default_rng(seed)
    target = model.copy()
    target.springs_force_density = rng.uniform(-3.0, -0.5, model.n_springs)
    positions = solve(target).positions
    free = np.flatnonzero(~model.fixed.all(axis=1))
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "force_density", "springs": "all", "min": -20.0, "max": -0.01}],
        "goals": [
            {"kind": "position", "particles": free.tolist(), "target": positions[free].tolist()}
        ],  # fmt: skip
        "optimizer": {"max_iterations": 1000, "tolerance": 1e-9},
    }
    return model, goals, positions


def run_jax(model, goals, max_iterations: int, tol: float):
    """jax_fdm on the same problem; (seconds of optimisation, iterations, final q)."""
    from jax_fdm.datastructures import FDNetwork
    from jax_fdm.equilibrium import constrained_fdm
    from jax_fdm.goals import EdgeForceGoal, EdgeLengthGoal, NodePointGoal
    from jax_fdm.losses import Loss, SquaredError
    from jax_fdm.optimization import LBFGSB
    from jax_fdm.parameters import EdgeForceDensityParameter

    class Timed(LBFGSB):
        def _minimize(self, opt_problem):
            start = time.perf_counter()
            result = super()._minimize(opt_problem)
            self.seconds = time.perf_counter() - start
            return result

    ends = [tuple(int(v) for v in e) for e in model.springs_ends]
    network = FDNetwork.from_nodes_and_edges(model.positions.tolist(), ends)
    supports = np.flatnonzero(model.fixed.all(axis=1)).tolist()
    network.nodes_supports(supports)
    for i in np.flatnonzero(np.any(model.loads != 0, axis=1)):
        network.node_load(int(i), model.loads[i].tolist())
    edges = list(network.edges())
    index = {e: s for s, e in enumerate(ends)}
    index.update({(b, a): s for (a, b), s in list(index.items())})
    for e in edges:
        network.edge_forcedensity(e, float(model.springs_force_density[index[e]]))
    entry = goals["parameters"][0]
    low, high = entry.get("min"), entry.get("max")
    parameters = [EdgeForceDensityParameter(e, low, high) for e in edges]
    jgoals = []
    for g in goals["goals"]:
        if g["kind"] == "position":
            k = len(g["particles"])
            jgoals += [NodePointGoal(int(i), list(t), weight=1.0 / k)
                       for i, t in zip(g["particles"], g["target"], strict=True)]  # fmt: skip
            continue
        group = g["springs"]["group"]
        chosen = [e for e in edges if model.springs_groups[index[e]] == group]
        kind = EdgeForceGoal if g["kind"] == "force" else EdgeLengthGoal
        jgoals += [kind(e, g["target"], weight=1.0 / len(chosen)) for e in chosen]
    optimizer = Timed()
    with contextlib.redirect_stdout(io.StringIO()):
        solved = constrained_fdm(
            network, optimizer=optimizer, loss=Loss(SquaredError(jgoals)),
            parameters=parameters, maxiter=max_iterations, tol=tol,
        )  # fmt: skip
    q = np.empty(model.n_springs)
    for e in solved.edges():
        q[index[e]] = solved.edge_forcedensity(e)
    return optimizer.seconds, int(optimizer.result.nit), q


def compare(label, model, goals, jax_tol: float):
    # like for like: the same start (the model's values) and the same optimiser
    ours = optimize(model, goals, target_start=False)
    seconds, iterations, q = run_jax(model, goals, goals["optimizer"]["max_iterations"], jax_tol)
    their_loss, _ = loss_and_gradient(model, goals, q)
    row(label, model, ours, seconds, iterations, their_loss)
    if any(g["kind"] == "position" for g in goals["goals"]):
        # funicular's own start for shape goals: the values that balance the target form
        row(f"{label}, target-form start", model, optimize(model, goals), seconds, iterations,
            their_loss)  # fmt: skip


def row(label, model, ours, seconds, iterations, their_loss):
    ratio = seconds / ours.seconds
    print(
        f"| {label} | {model.n_particles} | {ours.seconds:.2f} s, {ours.iterations} it, "
        f"loss {ours.loss:.3g} | {seconds:.2f} s, {iterations} it, loss {their_loss:.3g} | "
        f"{ratio:.1f}x | {'yes' if ours.loss <= their_loss * (1 + 1e-9) else 'NO'} |",
        flush=True,
    )


def elastic(n: int, seed: int = 1) -> None:
    model = grid(n, inset=0, stiffness=100.0)
    rng = np.random.default_rng(seed)
    target = model.copy()
    target.springs_rest_lengths = rng.uniform(0.9, 1.1, model.n_springs)
    positions = solve(target, tolerance=1e-13).positions
    free = np.flatnonzero(~model.fixed.all(axis=1))
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "rest_length", "springs": "all", "min": 0.5, "max": 2.0}],
        "goals": [
            {"kind": "position", "particles": free.tolist(), "target": positions[free].tolist()}
        ],  # fmt: skip
        "optimizer": {"max_iterations": 1000, "tolerance": 1e-12},
    }
    span = float(np.ptp(positions, axis=0).max())
    ways = [("target-form start", {})]
    if n <= 30:  # from the uniform values alone L-BFGS-B needs its whole budget beyond that
        ways.append(("uniform start", {"target_start": False}))
        # Gauss-Newton on the positions' residuals: what the ill-conditioned rest-length
        # matching needs (the goals file's "method": "least-squares")
        ways.append(
            ("uniform start, least-squares", {"target_start": False, "method": "least-squares"})
        )
    for way, options in ways:
        result = optimize(model, goals, **options)
        miss = float(np.abs(result.equilibrium.positions - positions).max()) / span
        print(
            f"| elastic shape {n}×{n}, {way} | {model.n_particles} | {result.seconds:.2f} s, "
            f"{result.iterations} it, {result.evaluations} solves, position error {miss:.1e} "
            f"of the span, {'converged' if result.converged else 'NOT converged'} "
            "| — | — | — |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="*", default=[11, 31])
    parser.add_argument("--elastic", type=int, nargs="*", default=[10, 30])
    parser.add_argument("--jax-tol", type=float, default=1e-9, help="jax_fdm's tol")
    args = parser.parse_args()
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores; BLAS on one thread for both"
    )
    print("| problem | particles | funicular | jax_fdm | jax_fdm / funicular time | "
          "loss no higher |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    with threadpool_limits(1):
        for n in args.sides:
            model = cable_net(n, size=float(n - 1))
            compare(f"cable net {n}×{n}", model, cable_goals(model, 1e-9), args.jax_tol)
        for n in args.sides:
            model, goals, _ = shape_problem(n)
            compare(f"shape matching {n}×{n}", model, goals, args.jax_tol)
        for n in args.elastic:
            elastic(n)


if __name__ == "__main__":
    main()
