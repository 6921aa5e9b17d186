"""Static equilibrium benchmark: the hanging square grid from its flat start.

    python benchmarks/bench_static.py          # 26×26 at k = 1e2, 1e4, 1e6; 10⁴ and 10⁵ particles
    python benchmarks/bench_static.py --quick    # 26×26 only

A 26×26-particle grid (unit spacing, unit masses, g = 9.81, every rest length 1,
supports four squares in from each corner) solved to relative residual 1e-9:
the solve time inside the process (best of three) and the whole
``funicular solve`` process beside it; then the same topology at about 10⁴ and
10⁵ particles, each in a child process so that its peak memory is its own, with the
two best sparse back ends installed side by side (PARDISO and CHOLMOD). When
compas_dr is installed its dynamic relaxation runs on the same 26×26 model
(springs as EA = k·L bars with the same rest lengths) for a side-by-side ratio.
Targets on a 2-core machine: 26×26 under 0.2 s at every k; 10⁵ particles under
30 s and 4 GB.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

import funicular
from funicular.analysis import load_scale, particles_residuals
from funicular.examples import grid
from funicular.linalg import available_backends, default_backend


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}, "
        f"{os.cpu_count()} CPUs ({cpu}), numpy {np.__version__}, back end {default_backend()}"
    )


def best_of(fn, repeat=3):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return min(times), result


def whole_process(model) -> tuple[float, float]:
    """Wall time and peak memory (GB) of ``funicular solve`` on the model, in a child process."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "model.json")
        model.to_file(path)
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "funicular", "solve", path, "-o", os.path.join(tmp, "r.json")],
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - start
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if proc.returncode != 0:
        raise SystemExit(f"funicular solve failed:\n{proc.stdout}\n{proc.stderr}")
    return wall, max(peak, before) / 1e6


def compas_dr_side_by_side(model, ours_seconds: float) -> str:
    try:
        from compas_dr.numdata import InputData
        from compas_dr.solvers import dr_numpy
    except ImportError:
        return "compas_dr not installed: no side-by-side run"
    k, rest = model.springs_k, model.springs_rest_lengths
    data = InputData(
        vertices=model.positions.tolist(),
        edges=model.springs_ends.tolist(),
        fixed=np.flatnonzero(model.fixed.all(axis=1)).tolist(),
        loads=model.external_forces.tolist(),
        qpre=[0.0] * model.n_springs,
        fpre=[0.0] * model.n_springs,
        lpre=[0.0] * model.n_springs,
        linit=rest.tolist(),
        E=(k * rest / 3.14159).tolist(),  # compas_dr takes A = 3.14159 r², r = 1
        radius=[1.0] * model.n_springs,
    )
    start = time.perf_counter()
    result = dr_numpy(data, kmax=10000)
    seconds = time.perf_counter() - start
    xyz = np.asarray(result.xyz, float)
    residual = np.abs(particles_residuals(model, xyz)).max() / load_scale(model)
    return (
        f"compas_dr {seconds:8.3f} s to relative residual {residual:.1e} "
        f"(funicular reaches 1e-9 {seconds / ours_seconds:.1f}x faster)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the 26×26 grid only")
    parser.add_argument("--child", nargs=3, metavar=("N", "K", "B"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        n, k, backend = int(args.child[0]), float(args.child[1]), args.child[2]
        model = grid(n, stiffness=k)
        start = time.perf_counter()
        r = funicular.solve(model, backend=backend)
        seconds = time.perf_counter() - start
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
        print(
            json.dumps(
                {
                    "seconds": seconds,
                    "peak_gb": peak,
                    "converged": r.converged,
                    "iterations": r.iterations,
                    "factorizations": r.factorizations,
                    "relative_residual": r.relative_residual,
                }
            )
        )
        return

    print(f"machine: {machine()}")
    print("26x26 grid, flat start to relative residual 1e-9")
    print(f"{'k':>8} {'solve':>9} {'process':>9} {'iter':>5} {'fact':>5} {'residual':>9}  stable")
    timings = {}
    for k in (1e2, 1e4, 1e6):
        model = grid(26, stiffness=k)
        seconds, r = best_of(lambda m=model: funicular.solve(m))
        wall, _ = whole_process(model)
        timings[k] = seconds
        print(
            f"{k:8.0e} {seconds:8.3f}s {wall:8.3f}s {r.iterations:5d} {r.factorizations:5d} "
            f"{r.relative_residual:9.1e}  {r.stable}"
        )
    print(compas_dr_side_by_side(grid(26, stiffness=1e4), timings[1e4]))
    if args.quick:
        return
    backends = [b for b in available_backends() if b != "superlu"][:2] or ["superlu"]
    print(
        "same topology, larger (k = 1e4), each in its own process, with "
        + (" and ".join(backends) + " side by side" if len(backends) > 1 else backends[0])
    )
    for n in (100, 317):
        seconds = {}
        for backend in backends:
            proc = subprocess.run(
                [sys.executable, __file__, "--child", str(n), "1e4", backend],
                capture_output=True,
                text=True,
            )
            if proc.returncode != 0:
                print(f"{n * n:>8} particles, {backend}: failed\n{proc.stderr}")
                continue
            out = json.loads(proc.stdout.strip().splitlines()[-1])
            seconds[backend] = out["seconds"]
            print(
                f"{n * n:>8} particles, {backend:>8}: {out['seconds']:8.2f} s, "
                f"peak {out['peak_gb']:.2f} GB, {out['iterations']} iterations, "
                f"{out['factorizations']} factorisations, "
                f"residual {out['relative_residual']:.1e}, converged {out['converged']}"
            )
        if len(seconds) == 2:
            first, second = backends
            print(f"{'':>8}   {first} {seconds[second] / seconds[first]:.2f}x faster than {second}")


if __name__ == "__main__":
    main()
