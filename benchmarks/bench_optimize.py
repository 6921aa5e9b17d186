"""Design by goals against jax_fdm on jax_fdm's own problems: time to jax_fdm's final loss.

Problems (same goals, bounds and start for both):

1. ``cable-net``: jax_fdm's documented cable net, an (N−1) m square grid of N×N nodes
   held at its corners (two raised 5 m); every force density ≥ 0.1; boundary cables
   at force 20, interior cables of length 1.
2. ``shape``: a compression grid held along its edge under −0.1 point loads; the
   target form comes from random q in [−3, −0.5]; restart from q = −1, q in
   [−20, −0.01]; every free node's position is a goal.
3. jax_fdm's published examples, as their scripts pose them: ``examples/cablenet``
   (a 10 m net of 10 × 10 cells, q ≥ 1e-3, L-BFGS-B, tol 1e-8, a mean squared error
   per goal group) and ``examples/arch/arch_length`` (a 5 m arch of 10 segments under
   −0.3 point loads, every segment 0.75 long, q ≤ 0, SLSQP, a root mean squared error).
4. ``elastic``: the same shape matching with elastic springs and rest lengths as
   the parameters (no peer runs this one).

jax_fdm runs first, with its JIT warmed up by a short run of the same problem and
excluded (its optimiser's SciPy call is timed); its final loss is computed by
funicular from its final force densities. Each goal is weighted 1 / (its item count)
in jax_fdm (or a mean error per goal, as the published scripts have it) and 1 / its
unit² (the scale funicular divides the goal's errors by: the span, the mean member
force), so that both minimise the same function. Then funicular (its first-call imports
excluded by a short warm-up of each method) runs each method, and the one it chooses by
default, until its loss is no higher than jax_fdm's final loss: the time to that loss is
read from its per-iteration callback (``Step.seconds``, from the call of ``optimize``), so
it includes compiling the goals and the first solve. "never" means the method stopped (converged or
at its iteration bound) above that loss. NumPy's BLAS runs on one thread for both
(threadpoolctl), as funicular's optimiser sets it; on a shared machine only the
side-by-side ratio of one run means anything.

Run (needs ``pip install 'funicular[bench]'`` for jax_fdm)::

    python benchmarks/bench_optimize.py                       # 11 and 31 (and 51 with --sides)
    python benchmarks/bench_optimize.py --sides 11 31 51 --elastic 10 30 100
    python benchmarks/bench_optimize.py --methods gauss-newton L-BFGS-B --elastic

Problem 2 and 4 also run with funicular's default start for shape goals: the values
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

from funicular import Model, solve
from funicular.design import loss_and_gradient, optimize
from funicular.design.goals_file import design_from_dict
from funicular.examples import cable_net, compression_grid, grid

METHODS = ("gauss-newton", "L-BFGS-B")


def cable_goals(model, tolerance: float, low: float = 0.1) -> dict:
    return {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "force_density", "springs": "all", "min": low}],
        "goals": [
            {"kind": "force", "springs": {"group": "boundary"}, "target": 20.0},
            {"kind": "length", "springs": {"group": "interior"}, "target": 1.0},
        ],
        "optimizer": {"max_iterations": 1000, "tolerance": tolerance},
    }


def shape_problem(n: int, seed: int = 0):
    model = compression_grid(n)
    rng = np.random.default_rng(seed)
    target = model.replace(springs_force_density=rng.uniform(-3.0, -0.5, model.n_springs))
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


def arch_problem(segments: int = 10, length: float = 5.0, load: float = -0.3):
    """jax_fdm's examples/arch/arch_length.py: every segment 1.5× its drawn length."""
    x = -length / 2 + np.arange(segments + 1) * (length / segments)
    fixed = np.zeros((segments + 1, 3), bool)
    fixed[[0, segments]] = True
    loads = np.zeros((segments + 1, 3))
    loads[1:segments, 2] = load
    model = Model(
        positions=np.column_stack([x, np.zeros((segments + 1, 2))]),
        masses=np.zeros(segments + 1),
        fixed=fixed,
        loads=loads,
        springs_ends=np.column_stack([np.arange(segments), np.arange(1, segments + 1)]),
        springs_force_density=np.full(segments, -1.0),
        name="arch",
    )
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "force_density", "springs": "all", "max": 0.0}],
        "goals": [{"kind": "length", "springs": "all", "target": 1.5 * length / segments}],
        "optimizer": {"max_iterations": 1000, "tolerance": 1e-9},
    }
    return model, goals


def run_jax(
    model, goals, max_iterations: int, tol: float, optimizer: str = "LBFGSB", error: str = "sum"
):
    """jax_fdm on the same problem; (seconds of optimisation, iterations, final q).

    ``error``: "sum" weights every item 1 / (its goal's items) in one squared error;
    "mean" and "root" take a mean (root mean) squared error per goal, as the published
    examples do.
    """
    from jax_fdm import optimization
    from jax_fdm.datastructures import FDNetwork
    from jax_fdm.equilibrium import constrained_fdm
    from jax_fdm.goals import EdgeForceGoal, EdgeLengthGoal, NodePointGoal
    from jax_fdm.losses import Loss, MeanSquaredError, RootMeanSquaredError, SquaredError
    from jax_fdm.parameters import EdgeForceDensityParameter

    class Timed(getattr(optimization, optimizer)):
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
    groups = []
    each = error == "sum"  # each item weighted 1 / its goal's items; else a mean per goal
    # funicular divides each goal's errors by its unit (the span, the mean member force):
    # jax_fdm's weights take the same 1 / unit², so that both minimise one loss
    units = [g.unit for g in design_from_dict(goals, model).goals]
    for g, unit in zip(goals["goals"], units, strict=True):
        if g["kind"] == "position":
            k = len(g["particles"])
            w = (1.0 / k if each else 1.0) / unit**2
            groups.append([NodePointGoal(int(i), list(t), weight=w)
                           for i, t in zip(g["particles"], g["target"], strict=True)])  # fmt: skip
            continue
        if g["springs"] == "all":
            chosen = edges
        else:
            chosen = [e for e in edges if model.springs_groups[index[e]] == g["springs"]["group"]]
        kind = EdgeForceGoal if g["kind"] == "force" else EdgeLengthGoal
        weight = (1.0 / len(chosen) if each else 1.0) / unit**2
        groups.append([kind(e, g["target"], weight=weight) for e in chosen])
    if error == "sum":
        loss = Loss(SquaredError([goal for group in groups for goal in group]))
    else:
        kind = MeanSquaredError if error == "mean" else RootMeanSquaredError
        loss = Loss(*(kind(group) for group in groups))
    optimizer = Timed()
    with contextlib.redirect_stdout(io.StringIO()):
        solved = constrained_fdm(
            network, optimizer=optimizer, loss=loss,
            parameters=parameters, maxiter=max_iterations, tol=tol,
        )  # fmt: skip
    q = np.empty(model.n_springs)
    for e in solved.edges():
        q[index[e]] = solved.edge_forcedensity(e)
    return optimizer.seconds, int(optimizer.result.nit), q


def until(model, goals, method: str, target: float, **options):
    """funicular's ``method`` until its loss is at most ``target``: (seconds, iterations, result).

    Seconds and iterations are None when it stops above ``target``.
    """
    hit: list[tuple[float, int]] = []

    def callback(step):
        if step.loss <= target and not hit:
            hit.append((step.seconds, step.iteration))
        return bool(hit)  # stop there: the time to jax_fdm's loss is what is measured

    result = optimize(model, goals, method=method, callback=callback, **options)
    if not hit and result.loss <= target:  # reached at the start (a target-form start)
        hit.append((result.seconds, result.iterations))
    seconds, iterations = hit[0] if hit else (None, None)
    return seconds, iterations, result


def compare(label, model, goals, jax: dict, methods, shape: bool = False) -> None:
    seconds, iterations, q = run_jax(model, goals, **jax)
    their_loss, _ = loss_and_gradient(model, goals, q)
    cells = []
    ways = [(m, {"target_start": False}) for m in methods]
    ways.append(("default", {"target_start": False}))  # the method optimize chooses itself
    if shape:  # funicular's own start for shape goals: the values that balance the target form
        ways.append(("target-form start", {}))
    for method, options in ways:
        name = None if method in ("default", "target-form start") else method
        t, it, result = until(model, goals, name, their_loss, **options)
        which = f"{result.method}: " if method == "default" else ""
        if t is None:
            cells.append(f"{which}never (stops at {result.loss:.4g} after {result.iterations} "
                         f"it, {result.seconds:.2f} s)")  # fmt: skip
        else:
            cells.append(f"{which}{t:.2f} s, {it} it (**{seconds / max(t, 1e-9):.1f}×**)")
    if not shape:
        cells.append("—")
    print(
        f"| {label} | {model.n_particles} | {seconds:.2f} s, {iterations} it, loss "
        f"{their_loss:.6g} | " + " | ".join(cells) + " |",
        flush=True,
    )


def warm_up(methods) -> None:
    """First-call imports and compilation of each method, on a small problem."""
    model = cable_net(5, size=4.0)
    for method in methods:
        optimize(model, cable_goals(model, 1e-9), method=method, max_iterations=2)
    model, goals, _ = shape_problem(5)
    optimize(model, goals, max_iterations=2)


def elastic(n: int, seed: int = 1) -> None:
    model = grid(n, inset=0, stiffness=100.0)
    rng = np.random.default_rng(seed)
    target = model.replace(springs_rest_lengths=rng.uniform(0.9, 1.1, model.n_springs))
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
        ways.append(
            ("uniform start, gauss-newton", {"target_start": False, "method": "gauss-newton"})
        )
    for way, options in ways:
        result = optimize(model, goals, **options)
        miss = float(np.abs(result.equilibrium.positions - positions).max()) / span
        print(
            f"| elastic shape {n}×{n}, {way} | {model.n_particles} | {result.seconds:.2f} s, "
            f"{result.iterations} it, {result.evaluations} solves, position error {miss:.1e} "
            f"of the span, {'converged' if result.converged else 'NOT converged'} |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="*", default=[11, 31])
    parser.add_argument("--elastic", type=int, nargs="*", default=[10, 30])
    parser.add_argument("--methods", nargs="*", default=list(METHODS))
    parser.add_argument("--jax-tol", type=float, default=1e-9, help="jax_fdm's tol")
    args = parser.parse_args()
    methods = args.methods
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores; BLAS on one thread for both"
    )
    head = " | ".join(f"funicular {m}: time to jax_fdm's loss" for m in methods)
    print(f"| problem | particles | jax_fdm | {head} | funicular's default | target-form start |")
    print("|---|---|---|" + "---|" * (len(methods) + 2))
    jax = {"max_iterations": 1000, "tol": args.jax_tol}
    with threadpool_limits(1):
        warm_up(methods)
        model = cable_net(11, size=10.0)  # jax_fdm's examples/cablenet/cablenet.py
        published = {"max_iterations": 1000, "tol": 1e-8, "error": "mean"}
        run_jax(model, cable_goals(model, 1e-8, 1e-3), 5, 1e-8)  # its JIT, excluded
        compare("jax_fdm example cablenet", model, cable_goals(model, 1e-8, 1e-3), published,
                methods)  # fmt: skip
        model, goals = arch_problem()  # jax_fdm's examples/arch/arch_length.py
        published = {"max_iterations": 1000, "tol": 1e-9, "optimizer": "SLSQP", "error": "root"}
        run_jax(model, goals, 5, 1e-9, "SLSQP", "root")
        compare("jax_fdm example arch_length", model, goals, published, methods)
        for n in args.sides:
            model = cable_net(n, size=float(n - 1))
            run_jax(model, cable_goals(model, 1e-9), 5, args.jax_tol)
            compare(f"cable net {n}×{n}", model, cable_goals(model, 1e-9), jax, methods)
        for n in args.sides:
            model, goals, _ = shape_problem(n)
            run_jax(model, goals, 5, args.jax_tol)
            compare(f"shape matching {n}×{n}", model, goals, jax, methods, shape=True)
        if args.elastic:
            print("\n| elastic problem (no peer) | particles | funicular |\n|---|---|---|")
        for n in args.elastic:
            elastic(n)


if __name__ == "__main__":
    main()
