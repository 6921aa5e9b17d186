"""Assembly and factorisation of one large stiffness matrix, the choices side by side.

    python benchmarks/bench_linalg.py            # a 317×317 grid: 10⁵ particles, 3·10⁵ unknowns
    python benchmarks/bench_linalg.py --side 100

On the tangent stiffness of a rumpled square grid (the static solver's matrix) it times,
in one run so that the ratios mean something on a shared machine:

* the assembly: the 6×6 element blocks scattered entry by entry
  (``Structure.scatter``) against the 3×3 blocks of ``BlockScatter`` (best of five), and
  ``BlockScatter``'s NumPy path against its compiled one (numba, where installed; the
  two give the same data to the last bit) on the blocks alone;
* CHOLMOD's numerical factorisation after an AMD and after a METIS (nested-dissection)
  symbolic analysis, with the BLAS pools at one thread and with the factorisation's pool
  on every core while NumPy's stays at one (median of three), and the entries in L;
* PARDISO (MKL) through funicular's ``Factorizer`` — the gather of the upper triangle
  included — on one thread and on every core, and one solve with each back end;
* PARDISO in single precision on every core (``Factorizer(single=True)``, what the
  implicit step and a large static solve far from its answer use): its factorisation and
  solve beside the double ones, and its solve's residual.

Needs both fast back ends (``pip install '.[fast]'``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from functools import partial

import numpy as np
import scipy.sparse as sp
from bench_static import machine

from funicular import kernels
from funicular.assembly import (
    springs_axial_forces,
    springs_of,
    springs_stiffness_blocks,
    springs_tangent_blocks3,
    springs_vectors,
)
from funicular.examples import grid
from funicular.linalg import Factorizer, available_backends, blas_limit
from funicular.structure import BlockScatter, build_structure


def timed(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=317, help="particles per side of the grid")
    args = parser.parse_args()
    if not {"cholmod", "pardiso"} <= set(available_backends()):
        raise SystemExit("this benchmark needs CHOLMOD and PARDISO: pip install '.[fast]'")
    from sksparse import cholmod

    print(f"machine: {machine()}, load average {os.getloadavg()[0]:.2f}")
    model = grid(args.side)
    x = model.positions + np.random.default_rng(0).normal(scale=0.2, size=model.positions.shape)
    springs = springs_of(model)
    d, lengths = springs_vectors(x, springs.ends)
    forces, active = springs_axial_forces(lengths, springs)
    structure = build_structure(model.springs_ends, model.fixed)
    scatter = BlockScatter(structure)
    print(f"{model.n_particles} particles, {structure.n_free} unknowns, {structure.nnz} entries")

    def six():
        return structure.scatter(springs_stiffness_blocks(d, lengths, forces, active, springs))

    def three():
        return scatter.data(springs_tangent_blocks3(d, lengths, forces, active, springs))

    assert np.allclose(six(), three(), rtol=1e-12, atol=1e-9)
    old, new = min(timed(six, 5)), min(timed(three, 5))
    print(f"assembly: 6x6 scatter {old:.3f} s, 3x3 BlockScatter {new:.3f} s ({old / new:.2f}x)")
    blocks3 = springs_tangent_blocks3(d, lengths, forces, active, springs)
    paths = {}
    for path in ("numpy", "numba"):
        try:
            kernels.use_kernels(path)
        except ImportError:
            continue
        paths[path] = (min(timed(lambda: scatter.data(blocks3), 5)), scatter.data(blocks3))
    kernels.use_kernels(None)
    if len(paths) == 2:
        (numpy_s, numpy_data), (numba_s, numba_data) = paths["numpy"], paths["numba"]
        same = "same to the last bit" if np.array_equal(numpy_data, numba_data) else "DIFFERENT"
        print(
            f"block scatter alone: NumPy {numpy_s:.4f} s, compiled {numba_s:.4f} s "
            f"({numpy_s / numba_s:.2f}x, {same})"
        )

    blocks = springs_stiffness_blocks(d, lengths, forces, active, springs, treatment="pd")
    A = sp.csc_matrix(structure.matrix(structure.scatter(blocks, np.ones(structure.n_free))))
    cores = os.cpu_count() or 1
    rows = {}
    for ordering in ("amd", "metis"):
        with blas_limit(1):
            symbolic = cholmod.analyze(A, mode="supernodal", ordering_method=ordering)
            entries = symbolic.cholesky(A).L().nnz
        for factor_threads in (1, cores):
            with blas_limit(1, factor_threads):
                seconds = statistics.median(timed(partial(symbolic.cholesky, A), 3))
            rows[ordering, factor_threads] = seconds
            print(
                f"factorisation: {ordering:>5} ordering, {factor_threads} thread(s) for "
                f"CHOLMOD's BLAS: {seconds:.2f} s, {entries / 1e6:.1f}M entries in L"
            )
    b = np.random.default_rng(1).normal(size=A.shape[0])
    solves = {}
    with blas_limit(1, cores):
        factor = cholmod.analyze(A, mode="supernodal", ordering_method="metis").cholesky(A)
        solves["cholmod"] = statistics.median(timed(partial(factor.solve_A, b), 5))
    for factor_threads in (1, cores):
        with blas_limit(1, factor_threads):  # PARDISO keeps the count it was analysed with
            factorizer = Factorizer("pardiso")
            factorizer.factor(A)  # the symbolic analysis
            seconds = statistics.median(timed(partial(factorizer.factor, A), 3))
            fac = factorizer.factor(A)
            residual = np.linalg.norm(A @ fac.solve(b) - b) / np.linalg.norm(b)
            if factor_threads == cores:
                solves["pardiso"] = statistics.median(timed(partial(fac.solve, b), 5))
        rows["pardiso", factor_threads] = seconds
        print(
            f"factorisation: PARDISO, {factor_threads} thread(s): {seconds:.2f} s "
            f"(solve residual {residual:.1e})"
        )
    with blas_limit(1, cores):
        single = Factorizer("pardiso", single=True)
        single.factor(A)  # the symbolic analysis
        seconds = statistics.median(timed(partial(single.factor, A), 3))
        fac = single.factor(A)
        solve = statistics.median(timed(partial(fac.solve, b), 5))
        residual = np.linalg.norm(A @ fac.solve(b) - b) / np.linalg.norm(b)
    print(
        f"single precision: PARDISO, {cores} threads: factorisation {seconds:.2f} s "
        f"({rows['pardiso', cores] / seconds:.2f}x double), solve {solve:.3f} s "
        f"({solves['pardiso'] / solve:.2f}x double), solve residual {residual:.1e}"
    )
    base = rows["amd", 1]
    for key, seconds in rows.items():
        print(f"  {key[0]}, {key[1]} thread(s): {base / seconds:.2f}x the AMD, 1-thread speed")
    print(
        f"one solve on {cores} threads: CHOLMOD (METIS) {solves['cholmod']:.3f} s, "
        f"PARDISO {solves['pardiso']:.3f} s ({solves['cholmod'] / solves['pardiso']:.2f}x)"
    )


if __name__ == "__main__":
    main()
