"""Determinacy of hanging grids: dense SVD against the sparse route, and its cost beside a solve.

For square grids of growing size (hung at four inset nodes, at their
equilibrium), prints the time of ``solve``, of the dense SVD route and of the
sparse route of :func:`funicular.statics.determinacy.determinacy` (smallest
eigenvalues of AᵀA by shift-invert Lanczos), the s and m each finds, and the
ratio dense / sparse. The dense route is skipped above ``--dense-max`` free
dofs (it grows as n³).

Run::

    python benchmarks/bench_determinacy.py                 # sides 8 16 26 50 100
    python benchmarks/bench_determinacy.py --sides 8 16
"""

from __future__ import annotations

import argparse
import os
import platform
import time

from funicular import solve
from funicular.examples import grid
from funicular.statics.determinacy import determinacy


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="+", default=[8, 16, 26, 50, 100])
    parser.add_argument("--dense-max", type=int, default=3000, help="largest dense problem")
    args = parser.parse_args()
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}"
    )
    print(
        f"{'side':>5} {'free dofs':>9} {'solve s':>8} {'dense s':>8} {'sparse s':>9} "
        f"{'ratio':>7}  s, m (dense | sparse)"
    )
    for side in args.sides:
        model = grid(side, inset=max(1, side // 6), stiffness=1e4)
        result, t_solve = timed(lambda m=model: solve(m))
        x = result.positions
        sparse, t_sparse = timed(lambda m=model, x=x: determinacy(m, x, dense_limit=0))
        nf = sparse.free_dofs
        if nf <= args.dense_max:
            dense, t_dense = timed(lambda m=model, x=x, nf=nf: determinacy(m, x, dense_limit=nf))
            dense_text = f"{t_dense:8.3f}"
            ratio = f"{t_dense / t_sparse:7.1f}"
            counts = f"{dense.self_stress_states}, {dense.mechanisms}"
        else:
            dense_text, ratio, counts = f"{'-':>8}", f"{'-':>7}", "-"
        print(
            f"{side:5d} {nf:9d} {t_solve:8.3f} {dense_text} {t_sparse:9.3f} {ratio}  "
            f"{counts} | {sparse.self_stress_states}, {sparse.mechanisms} ({sparse.method})"
        )


if __name__ == "__main__":
    main()
