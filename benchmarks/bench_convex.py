"""Convex interior point beside the flat-start damped Newton, on hanging grids and irregular nets.

    python benchmarks/bench_convex.py                       # 32, 100 (10³, 10⁴ particles)
    python benchmarks/bench_convex.py --sizes 32 100 317    # + 10⁵ (the issue's targets)
    python benchmarks/bench_convex.py --sizes 1000 --parts grids --ks 1e4 --models tension

Every net is solved in this process to relative residual 1e-9, once by each route:

- grids (``bench_static.py``'s: unit spacing and masses, k = 1e2, 1e4, 1e6), all springs
  tension-only: ``method="newton"`` from the flat drawing beside ``method="convex"``;
  then elastic: ``newton`` beside ``auto`` (the convex relaxation, then Newton on the
  model), the convex bound and whether the answer lies in the interval it gives;
- irregular nets (spacing 0.4, k = 3e4, masses 0.1, nine supports at random nodes,
  seed 1): the same four solves.

A table on stdout; ``convex.json`` (every figure) and ``convex_scaling.png`` (iterations
and factorisations against particles, log-log, both routes) into ``--out``
(default ``out/bench_convex``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from funicular import solve
from funicular.examples import grid
from funicular.model import TENSION_ONLY

KS = (1e2, 1e4, 1e6)


def irregular(n: int, seed: int = 1, supports: int = 9):
    rng = np.random.default_rng(seed)
    cells = rng.choice(n * n, size=supports, replace=False)
    return grid(
        n, spacing=0.4, mass=0.1, stiffness=3e4, supports=[divmod(int(c), n) for c in cells]
    )


def cables(model):
    return model.replace(springs_behavior=np.full(model.n_springs, TENSION_ONLY))


def timed(model, method):
    start = time.perf_counter()
    r = solve(model, method=method)
    seconds = time.perf_counter() - start
    return {
        "method": method,
        "seconds": seconds,
        "iterations": r.iterations,
        "factorizations": r.factorizations,
        "converged": bool(r.converged),
        "relative_residual": float(r.relative_residual),
        "energy": float(r.energy),
        "energy_bound": r.report.energy_bound,
        "least_energy": bool(r.least_energy),
    }


def cases(sizes, ks, parts):
    for n in sizes:
        if "grids" in parts:
            for k in ks:
                yield f"grid {n}×{n} k={k:g}", grid(n, stiffness=k)
        if "irregular" in parts:
            yield f"irregular {n}×{n}", irregular(n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[32, 100])
    parser.add_argument("--ks", type=float, nargs="+", default=list(KS))
    parser.add_argument("--parts", nargs="+", default=["grids", "irregular"])
    parser.add_argument("--models", nargs="+", default=["tension", "elastic"])
    parser.add_argument(
        "--routes", nargs="+", default=["newton", "convex", "auto"], help="the solves to run"
    )
    parser.add_argument("--out", default=os.path.join("out", "bench_convex"))
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = []
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    header = f"{'net':28} {'model':8} {'route':7} {'s':>8} {'it':>4} {'fac':>4} {'energy':>16}"
    print(header + "  bound / note")
    for name, model in cases(args.sizes, args.ks, args.parts):
        for kind, m, methods in (
            ("tension", cables(model), ("newton", "convex")),
            ("elastic", model, ("newton", "auto")),
        ):
            if kind not in args.models:
                continue
            found = [timed(m, method) for method in methods if method in args.routes]
            if not found:
                continue
            newton_energy = found[0]["energy"] if "newton" in args.routes else None
            for f in found:
                f.update(net=name, model=kind, particles=model.n_particles)
                note = ""
                if f["energy_bound"] is not None and newton_energy is not None:
                    inside = f["energy_bound"] <= newton_energy + 1e-9 * abs(newton_energy)
                    note = f"{f['energy_bound']:.10g} ({'below' if inside else 'ABOVE'} newton's)"
                if not f["converged"]:
                    note += " not converged"
                print(
                    f"{name:28} {kind:8} {f['method']:7} {f['seconds']:8.2f} "
                    f"{f['iterations']:4d} {f['factorizations']:4d} {f['energy']:16.10g}  {note}",
                    flush=True,
                )
                rows.append(f)
    with open(os.path.join(args.out, "convex.json"), "w") as fh:
        json.dump(rows, fh, indent=1)
    plot(rows, os.path.join(args.out, "convex_scaling.png"))


def plot(rows, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for axis, what in zip(axes, ("iterations", "factorizations"), strict=True):
        for method, marker in (("newton", "o"), ("convex", "s"), ("auto", "^")):
            pts = [(r["particles"], r[what]) for r in rows if r["method"] == method]
            if pts:
                x, y = zip(*pts, strict=True)
                axis.loglog(x, y, marker, label=method, alpha=0.7)
        axis.set_xlabel("particles")
        axis.set_ylabel(what)
        axis.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
