"""Steps per second of the implicit integrator with a live session running (grid nets).

Run:  python benchmarks/bench_dynamics.py [--sizes 1000 10000 100000] [--steps 150]
      [--repeat 3] [--backends pardiso cholmod] [--factor-threads 1] [--kernels numpy]

For each size a square grid hung at four nodes (the paper's Fig. 7 family) runs in a
session's background thread at dt = 1/30 s, as fast as it can (not paced to the clock),
from its flat drawn state: the first steps (structure, symbolic analysis) are a warm-up,
then the next steps are timed — by default 150 steps, the first 5 s of simulated time
at every size, so that the timed window holds several refactorisations of the step
matrix (one every 30–40 steps) and their cost is in the rate (a window of a few steps
between two refactorisations would show the rate of the solves alone). The rate
depends on the window: the violent first second of the fall costs more conjugate-
gradient iterations per step than the settling that follows. Each
size is run twice: with the BLAS thread pools as they are (``blas_threads=None``) and
limited to one thread during the steps (the default, ``blas_threads=1``, through
``threadpoolctl`` when installed), because two OpenBLAS pools (NumPy's and CHOLMOD's)
spinning on a small, shared machine can cost an order of magnitude.

Printed per size: steps/s, the time of one step, factorisations and conjugate-gradient
iterations per step, and the particles that run in real time at 30 steps/s relative to
the paper's "about 1,000 particles in real time" (2005). With ``--repeat`` each row is
the median run of that many (by steps/s): on a shared machine single runs scatter. With
``--backends`` the further sparse back ends run beside the first (default BLAS limit),
and the ratio column says how much faster the first one is. ``--factor-threads`` sets the
session's ``factor_threads`` (default: every core); ``--kernels`` the spring kernels
(:mod:`funicular.kernels`: compiled by numba when installed, or NumPy). With PARDISO
first, a last row per size runs its step factorisation in double precision (the default
makes it in single precision from ``SINGLE_FROM`` free unknowns: it only preconditions
the step's conjugate gradients), and its ratio column says how much faster the default is.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import platform
import time

from funicular.examples import grid
from funicular.linalg import available_backends, default_backend
from funicular.session import Session
from funicular.solvers.dynamics import StopRules

PAPER_PARTICLES = 1000
REALTIME_RATE = 30.0


def have_threadpoolctl() -> bool:
    try:
        import threadpoolctl  # noqa: F401
    except ImportError:
        return False
    return True


def session_integrator(session: Session):
    """The integrator a session steps with (for its factorisation and CG counters)."""
    for attribute in ("integrator", "_integrator", "_stepper"):  # newest name first
        found = getattr(session, attribute, None)
        if found is not None and hasattr(found, "factorizations"):
            return found
    raise AttributeError("this Session does not expose its integrator")


def measure(
    particles: int,
    steps: int,
    threads: int | None,
    repeat: int = 1,
    backend: str | None = None,
    double: bool = False,
) -> dict | None:
    """The median (by steps/s) of ``repeat`` runs of :func:`run`; ``double``: the step's
    factorisation in double precision at every size."""
    rows = []
    for _ in range(max(1, repeat)):
        with double_factorisation(double):
            rows.append(run(particles, steps, threads, backend))
    if rows[0] is None:
        return None
    return sorted(rows, key=lambda row: row["steps_per_s"])[len(rows) // 2]


FACTOR_THREADS: int | None = None  # the session's factor_threads (--factor-threads)


@contextlib.contextmanager
def double_factorisation(double: bool):
    """With ``double``, no step factorisation is made in single precision (none is in
    releases without ``SINGLE_FROM``)."""
    try:
        from funicular.solvers.dynamics import step_system
    except ImportError:
        yield
        return
    kept = getattr(step_system, "SINGLE_FROM", None)
    if double and kept is not None:
        step_system.SINGLE_FROM = 2**62
    try:
        yield
    finally:
        if kept is not None:
            step_system.SINGLE_FROM = kept


def kernels_in_use(choice: str | None) -> str:
    """Select and name the spring kernels (NumPy in releases without funicular.kernels)."""
    try:
        from funicular import kernels
    except ImportError:
        if choice not in (None, "numpy"):
            raise SystemExit("this funicular has no compiled kernels") from None
        return "numpy (no funicular.kernels)"
    active = kernels.use_kernels(choice)
    if kernels.compiled(0) is None and active == "numba":  # auto: by size
        return f"numba (NumPy below {kernels.AUTO_MIN_SPRINGS} springs)"
    return active


def run(particles: int, steps: int, threads: int | None, backend: str | None = None) -> dict | None:
    n = max(2, round(math.sqrt(particles)))
    model = grid(n, inset=max(1, n // 6))
    if threads is not None and not have_threadpoolctl():
        return None
    started = time.perf_counter()
    session = Session(
        model,
        dt=1 / 30,
        drag=1.0,
        blas_threads=threads,
        backend=backend,
        factor_threads=FACTOR_THREADS,
    )
    session.step(2)  # warm-up: structure, symbolic analysis, first factorisation
    ready = time.perf_counter() - started
    integrator = session_integrator(session)
    f0, c0 = integrator.factorizations, integrator.pcg_iterations
    t0 = time.perf_counter()
    session.start(StopRules(max_steps=steps), realtime=False)
    session.wait()
    seconds = time.perf_counter() - t0
    report = session.last_report
    assert report is not None and report.steps == steps, report
    rate = steps / seconds
    return {
        "particles": model.n_particles,
        "springs": model.n_springs,
        "setup_s": ready,
        "steps_per_s": rate,
        "ms_per_step": 1e3 * seconds / steps,
        "factorizations_per_step": (integrator.factorizations - f0) / steps,
        "pcg_per_step": (integrator.pcg_iterations - c0) / steps,
        "realtime_ratio": model.n_particles * rate / REALTIME_RATE / PAPER_PARTICLES,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    parser.add_argument("--steps", type=int, nargs="+", default=[150])
    parser.add_argument("--repeat", type=int, default=1, help="runs per row (the median)")
    parser.add_argument(
        "--backends",
        nargs="+",
        choices=available_backends(),
        default=[default_backend()],
        help="sparse back ends; the others run with the default BLAS limit beside the first",
    )
    parser.add_argument(
        "--factor-threads", type=int, default=None, help="the factorisation's threads (all)"
    )
    parser.add_argument("--kernels", choices=["auto", "numba", "numpy"], default=None)
    args = parser.parse_args()
    global FACTOR_THREADS
    FACTOR_THREADS = args.factor_threads
    kernels = kernels_in_use(args.kernels)
    steps = (args.steps + args.steps[-1:] * len(args.sizes))[: len(args.sizes)]
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}")
    print(
        f"CPUs: {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}, "
        f"python {platform.python_version()}, sparse back ends: {', '.join(args.backends)}"
    )
    print(
        "implicit Euler, dt = 1/30 s, session background thread, grid hung at 4 nodes, "
        f"spring kernels: {kernels}, factor threads: {FACTOR_THREADS or 'all'}"
    )
    header = (
        f"{'particles':>9} {'springs':>8} {'back end':>8} {'BLAS':>5} {'setup s':>8} "
        f"{'steps/s':>8} {'ms/step':>8} {'fact/step':>9} {'cg/step':>7} {'x paper':>8} "
        f"{'ratio':>22}"
    )
    print(header)
    first = args.backends[0]
    for size, count in zip(args.sizes, steps, strict=True):
        rows = {}
        runs = [(first, None, False), (first, 1, False)]
        runs += [(b, 1, False) for b in args.backends[1:]]
        if first == "pardiso":
            runs.append((first, 1, True))
        for backend, threads, double in runs:
            row = measure(size, count, threads, args.repeat, backend, double)
            if row is None:
                print(f"{size:>9} (threadpoolctl not installed: no single-thread run)")
                continue
            rows[backend, threads, double] = row
            ratio, blas = "", "pool" if threads is None else "1"
            mine = rows.get((first, 1, False))
            if double and mine is not None:
                ratio = f"{mine['steps_per_s'] / row['steps_per_s']:.2f}x double"
                blas = "1 d"
            elif backend == first and threads == 1 and (first, None, False) in rows:
                pool = rows[first, None, False]["steps_per_s"]
                ratio = f"{row['steps_per_s'] / pool:.2f}x of pool"
            elif backend != first and mine is not None:
                ratio = f"{mine['steps_per_s'] / row['steps_per_s']:.2f}x for {first}"
            print(
                f"{row['particles']:>9} {row['springs']:>8} {backend:>8} {blas:>5} "
                f"{row['setup_s']:>8.2f} {row['steps_per_s']:>8.2f} {row['ms_per_step']:>8.1f} "
                f"{row['factorizations_per_step']:>9.2f} {row['pcg_per_step']:>7.2f} "
                f"{row['realtime_ratio']:>8.2f} {ratio:>22}",
                flush=True,
            )
    print(
        "x paper: particles that run in real time (30 steps/s) at this rate, "
        f"over the paper's {PAPER_PARTICLES}; BLAS '1 d': the step factorised in double"
    )


if __name__ == "__main__":
    main()
