"""Static equilibrium benchmark: hanging nets from their flat start, 10³ to 10⁶ particles.

    python benchmarks/bench_static.py --quick     # 26×26 grid at k = 1e2, 1e4, 1e6
    python benchmarks/bench_static.py             # + 10⁴ / 10⁵ grids, irregular nets, process
    python benchmarks/bench_static.py --million   # + the 1000×1000 grid (needs ~16 GB free)
    python benchmarks/bench_static.py --plot docs/static_scaling.png
    python benchmarks/bench_static.py --parts grids --sizes 317 --backends pardiso --double

Every net is solved to relative residual 1e-9 from its flat (drawn) start.

- 26×26 grid (unit spacing, unit masses, g = 9.81, rest lengths 1, supports four
  squares in from each corner): the solve inside this process (best of three) and the
  whole ``funicular solve`` process beside it.
- The same grid at 100×100 and 317×317 (10⁴, 10⁵ particles), at k = 1e2, 1e4, 1e6,
  with the two fast sparse back ends (PARDISO, CHOLMOD) side by side, each solve in a
  child process of its own so that its peak memory (reported) is its own, and the
  time split into factorisations and solves (the back end) and the rest (assembly
  and Python).
- Irregular nets: the same grids (spacing 0.4, masses 0.1, k = 3e4) hung from 4 to 12
  supports at random nodes, several seeds per size, the worst reported; both back
  ends at 10⁴, the default one from 10⁵ up (the machine is shared: time is scarce).
- The whole ``funicular solve`` process, reading the model file and writing the
  result, on a 10⁵-particle irregular net.
- ``--million``: the 1000×1000 grid at k = 1e4 (and one irregular net of that size),
  printing one progress line per Newton iteration.
- ``--double``: beside PARDISO, PARDISO with every factorisation in double precision (by
  default a large net's iterations still far from the answer factorise in single
  precision), and the ratio of the two times.
- ``--sag``: beside PARDISO from the flat start, PARDISO from the force-density sag start
  (``solve(start="force-density")``), the ratio of the two times and the difference of
  the two energies (a net with several equilibria may end in another one from the sag;
  "least" marks an answer proved the lowest equilibrium of all).

Targets on a 2-core machine: 10⁵ particles under 6 s and 2 GB at every k; 10⁶ under
3 minutes and 16 GB; the 10⁵ irregular process under 10 s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

import funicular
from funicular.examples import grid
from funicular.io.model_file import write_model
from funicular.linalg import available_backends, default_backend

KS = (1e2, 1e4, 1e6)
#: Side of the --million grid: 10⁶ particles, the most a built-in grid may have.
MILLION = 1000
PARTS = ("small", "grids", "irregular", "process")
#: The --double runs' name: PARDISO with no factorisation in single precision (by default
#: a large net's iterations far from the answer factorise in single precision).
DOUBLE = "pardiso-double"
#: The --sag runs' name: PARDISO from the force-density sag start.
SAG = "pardiso-sag"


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
    load = ", load average {:.1f} {:.1f} {:.1f}".format(*os.getloadavg())
    return (
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}, "
        f"{os.cpu_count()} CPUs ({cpu}), numpy {np.__version__}, back end {default_backend()}"
        + load
    )


def irregular_net(n: int, seed: int):
    """An n×n net (spacing 0.4, masses 0.1, k = 3e4) hung from 4-12 random nodes."""
    rng = np.random.default_rng(seed)
    count = int(rng.integers(4, 13))
    cells = rng.choice(n * n, size=count, replace=False)
    supports = [(int(c) // n, int(c) % n) for c in cells]
    model = grid(n, spacing=0.4, mass=0.1, stiffness=3e4, supports=supports)
    return model.replace(name=f"{n}x{n} net on {count} random supports (seed {seed})")


def build(kind: str, n: int, k: float, seed: int):
    return grid(n, stiffness=k) if kind == "grid" else irregular_net(n, seed)


def best_of(fn, repeat=3):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return min(times), result


def run_child(command: list[str], echo: bool = False) -> tuple[float, float, str]:
    """Wall time, peak resident memory (GB) and stdout of a child process (its own rusage)."""
    with tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        proc = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=None if echo else err, text=True
        )
        out = proc.stdout.read()
        _, status, usage = os.wait4(proc.pid, 0)  # the child's own peak, not the largest child's
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        proc.stdout.close()
        err.seek(0)
        if proc.returncode not in (0, 1):
            raise RuntimeError(
                f"{' '.join(command)} failed ({proc.returncode}):\n{out}\n{err.read()}"
            )
    return wall, usage.ru_maxrss * 1024 / 1e9, out  # Linux reports ru_maxrss in KiB


def whole_process(model, extra: list[str] = ()) -> tuple[float, float, str]:
    """Wall time, peak memory (GB) and summary of ``funicular solve`` on the model's file."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "model.json")
        write_model(path, model)
        command = [sys.executable, "-m", "funicular", "solve", path, "-o"]
        wall, peak, out = run_child([*command, os.path.join(tmp, "r.json"), *extra])
    summary = next((line for line in out.splitlines() if line.startswith("iterations")), "")
    return wall, peak, summary


def child(kind: str, n: int, k: float, backend: str, seed: int, progress: bool) -> None:
    """Solve one net in this process and print one JSON line of figures."""
    import funicular.linalg as linalg

    spent = {"backend": 0.0}
    factor, solve_of = linalg.Factorizer.factor, linalg.Factorization.solve

    def timed_factor(self, A, *args, **kwargs):
        start = time.perf_counter()
        try:
            return factor(self, A, *args, **kwargs)
        finally:
            spent["backend"] += time.perf_counter() - start

    def timed_solve(self, b):
        start = time.perf_counter()
        try:
            return solve_of(self, b)
        finally:
            spent["backend"] += time.perf_counter() - start

    linalg.Factorizer.factor, linalg.Factorization.solve = timed_factor, timed_solve
    if backend == DOUBLE:  # PARDISO with every factorisation in double precision
        import funicular.solvers._newton as newton

        if hasattr(newton, "ROUGH_FROM"):
            newton.ROUGH_FROM = 2**62
        backend = "pardiso"
    options = {}
    if backend == SAG:  # PARDISO from the force-density sag start
        backend, options = "pardiso", {"start": "force-density"}
    model = build(kind, n, k, seed)
    start = time.perf_counter()

    def report(iteration: int, residual: float) -> None:
        elapsed = time.perf_counter() - start
        print(
            f"  iteration {iteration:4d}  residual {residual:9.3e}  {elapsed:7.1f} s",
            file=sys.stderr,
        )

    r = funicular.solve(model, backend=backend, progress=report if progress else None, **options)
    seconds = time.perf_counter() - start
    figures = {
        "seconds": seconds,
        "backend_seconds": spent["backend"],
        "converged": r.converged,
        "iterations": r.iterations,
        "factorizations": r.factorizations,
        "relative_residual": r.relative_residual,
        "energy": r.energy,
        "stable": r.stable,
        "least_energy": bool(getattr(r, "least_energy", False)),
        "supports": int(model.fixed.all(axis=1).sum()),
    }
    print(json.dumps(figures))


def solve_in_child(kind, n, k, backend, seed=0, progress=False) -> dict | None:
    command = [sys.executable, __file__, "--child", kind, str(n), repr(k), backend, str(seed)]
    try:
        _, peak, out = run_child(command + (["--progress"] if progress else []), echo=progress)
    except RuntimeError as exc:
        print(f"{kind} {n}x{n} k={k:g} {backend}: failed\n{exc}")
        return None
    figures = json.loads(out.strip().splitlines()[-1])
    figures["peak_gb"] = peak
    return figures


def row(label: str, f: dict) -> str:
    share = f["backend_seconds"] / f["seconds"] if f["seconds"] else 0.0
    return (
        f"{label} {f['seconds']:8.2f} s  peak {f['peak_gb']:5.2f} GB  "
        f"{f['iterations']:4d} it {f['factorizations']:4d} fact  back end {100 * share:3.0f} %  "
        f"residual {f['relative_residual']:.1e}  converged {f['converged']}  stable {f['stable']}"
        + ("  least" if f.get("least_energy") else "")
    )


def compared(label: str, f: dict, base: dict | None) -> str:
    """``label`` with the time ratio and energy difference against the flat start's run."""
    if base is None:
        return label
    speedup = base["seconds"] / f["seconds"] if f["seconds"] else float("inf")
    return f"{label} (speed-up {speedup:.2f}x, energy {f['energy'] - base['energy']:+.3g})"


def small_grid_table() -> None:
    print("26x26 grid, flat start to relative residual 1e-9")
    print(f"{'k':>8} {'solve':>9} {'process':>9} {'iter':>5} {'fact':>5} {'residual':>9}  stable")
    for k in KS:
        model = grid(26, stiffness=k)
        seconds, r = best_of(lambda m=model: funicular.solve(m))
        wall, _, _ = whole_process(model)
        print(
            f"{k:8.0e} {seconds:8.3f}s {wall:8.3f}s {r.iterations:5d} {r.factorizations:5d} "
            f"{r.relative_residual:9.1e}  {r.stable}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the 26×26 grid only")
    parser.add_argument("--million", action="store_true", help="also the 1000×1000 grid")
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 317], help="grid sides")
    parser.add_argument("--ks", type=float, nargs="+", default=list(KS), help="stiffnesses")
    parser.add_argument("--seeds", type=int, default=3, help="irregular nets per size")
    parser.add_argument("--backends", nargs="+", help="default: PARDISO and CHOLMOD")
    parser.add_argument(
        "--double",
        action="store_true",
        help="beside PARDISO, PARDISO with every factorisation in double precision",
    )
    parser.add_argument(
        "--sag",
        action="store_true",
        help="beside PARDISO's flat start, PARDISO from the force-density sag start",
    )
    parser.add_argument("--plot", help="write a log-log figure of time against particles")
    parser.add_argument("--json", help="write every figure to this JSON file")
    parser.add_argument(
        "--parts",
        nargs="+",
        choices=PARTS,
        default=list(PARTS),
        help="which tables to run (default: all)",
    )
    parser.add_argument(
        "--merge", nargs="+", default=[], help="JSON files of earlier runs to plot and keep too"
    )
    parser.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    parser.add_argument("--progress", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        kind, n, k, backend, seed = args.child
        child(kind, int(n), float(k), backend, int(seed), args.progress)
        return

    print(f"machine: {machine()}")
    records: list[dict] = []
    for path in args.merge:
        with open(path) as fh:
            records += json.load(fh)["records"]

    def keep(record: dict) -> None:
        records.append(record)
        if args.json:  # after every row: a long run cut short keeps what it measured
            with open(args.json, "w") as fh:
                json.dump({"machine": machine(), "records": records}, fh, indent=1)

    if "small" in args.parts:
        small_grid_table()
    if args.quick:
        return
    backends = args.backends or [b for b in available_backends() if b != "superlu"][:2]
    backends = backends or ["superlu"]
    if args.double and "pardiso" in backends:
        backends.insert(backends.index("pardiso") + 1, DOUBLE)
    if args.sag and "pardiso" in backends:
        backends.insert(backends.index("pardiso") + 1, SAG)
    sizes = list(args.sizes) + ([MILLION] if args.million else [])
    pardiso_seconds: dict[tuple[int, float], float] = {}
    flat: dict[tuple, dict] = {}  # PARDISO's flat-start runs, for the --sag rows
    if "grids" in args.parts:
        print(f"\ngrids, flat start, each solve in its own process: {' and '.join(backends)}")
    for n in sizes if "grids" in args.parts else []:
        ks = args.ks if n < MILLION else [1e4]
        for k in ks:
            for backend in backends:
                f = solve_in_child("grid", n, k, backend, progress=n >= MILLION)
                if f is None:
                    continue
                keep({"kind": "grid", "n": n * n, "k": k, "backend": backend, **f})
                label = f"{n * n:>8} particles k={k:<6.0e} {backend:>14}"
                if backend == DOUBLE and (n * n, k) in pardiso_seconds:
                    ratio = f["seconds"] / pardiso_seconds[n * n, k]
                    label = f"{label} ({ratio:.2f}x the default's time)"
                elif backend == SAG:
                    label = compared(label, f, flat.get(("grid", n, k)))
                elif backend == "pardiso":
                    pardiso_seconds[n * n, k] = f["seconds"]
                    flat["grid", n, k] = f
                print(row(label, f), flush=True)
    if "irregular" in args.parts:
        print(f"\nirregular nets (k = 3e4, 4-12 random supports), {args.seeds} seeds per size")
    for n in sizes if "irregular" in args.parts else []:
        seeds = range(args.seeds) if n < MILLION else range(1)
        worst = None
        for seed in seeds:
            chosen = backends[:1] if n >= 317 else backends
            if n >= 317 and SAG in backends and chosen != [SAG]:
                chosen = chosen + [SAG]
            for backend in chosen:
                f = solve_in_child("irregular", n, 3e4, backend, seed, progress=n >= MILLION)
                if f is None:
                    continue
                keep({"kind": "irregular", "n": n * n, "seed": seed, "backend": backend, **f})
                label = f"{n * n:>8} seed {seed} ({f['supports']:2d} supports) {backend:>14}"
                if backend == SAG:
                    print(row(compared(label, f, flat.get(("irregular", n, seed))), f), flush=True)
                    continue
                if backend == "pardiso":
                    flat["irregular", n, seed] = f
                print(row(label, f), flush=True)
                if worst is None or f["seconds"] > worst[1]["seconds"]:
                    worst = (seed, f)
        if worst is not None:
            seed, f = worst
            print(f"{'':>8} worst at {n * n} particles: seed {seed}, {f['seconds']:.2f} s")
    if "process" in args.parts:
        model = irregular_net(317, 0)
        wall, peak, summary = whole_process(model)
        keep({"kind": "process", "n": 317 * 317, "seconds": wall, "peak_gb": peak})
        print(
            f"\nfunicular solve process, {model.name}, file read and written: {wall:.2f} s, "
            f"peak {peak:.2f} GB\n  {summary}"
        )
    if args.plot:
        plot(records, args.plot)


def plot(records: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    series: dict[str, list[tuple[int, float]]] = {}
    for r in records:
        if r.get("backend") == SAG:  # the figure is the flat start's
            continue
        if r["kind"] == "grid":
            series.setdefault(f"grid k={r['k']:.0e}, {r['backend']}", []).append(
                (r["n"], r["seconds"])
            )
        elif r["kind"] == "irregular":
            key = f"irregular (worst seed), {r['backend']}"
            points = dict(series.get(key, []))
            points[r["n"]] = max(points.get(r["n"], 0.0), r["seconds"])
            series[key] = sorted(points.items())
    for label, points in sorted(series.items()):
        n, t = zip(*sorted(points), strict=True)
        ax.loglog(n, t, "o-", label=label)
    ax.set_xlabel("particles")
    ax.set_ylabel("solve time to 1e-9 (s)")
    ax.set_title("static equilibrium from the flat start")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
