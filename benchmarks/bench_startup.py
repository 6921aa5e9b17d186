"""Start-up benchmark: what a command-line user waits for before any work.

    python benchmarks/bench_startup.py            # median of 5 runs of each, interleaved
    python benchmarks/bench_startup.py --repeat 9

Whole processes, timed side by side in rounds (one of each per round, so that a busy
moment of a shared machine hits every row alike):

- ``python -c "import numpy, scipy.sparse"`` — the floor any funicular command stands on;
- ``python -c "import funicular"``;
- ``funicular --help``;
- ``funicular solve`` of a one-spring model file, writing the result file;
- the same solve compiling funicular's sources in every run.

Every process but the last reads compiled bytecode, as an installed package does (pip
compiles it at install): the rows get a bytecode cache of their own in a temporary
folder (``PYTHONPYCACHEPREFIX``), filled by a first, untimed round, whatever
``PYTHONDONTWRITEBYTECODE`` says. The last row runs with ``PYTHONDONTWRITEBYTECODE=1``
and no cache for funicular: what a source checkout costs where bytecode is never
written.

Targets: ``funicular --help`` under 0.2 s; the one-spring solve at most 1.3× the floor.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from funicular import ModelBuilder  # noqa: E402
from funicular.io.model_file import write_model  # noqa: E402


def one_spring(path: str) -> None:
    builder = ModelBuilder()
    a = builder.add_particle([0, 0, 0], fixed=True)
    b = builder.add_particle([1, 0, 0])
    builder.add_spring(a, b, stiffness=100.0)
    write_model(path, builder.build())


def wall(command: list[str], env: dict) -> float:
    start = time.perf_counter()
    subprocess.run(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, check=True
    )
    return time.perf_counter() - start


FLOOR = 'python -c "import numpy, scipy.sparse"'
SOLVE = "funicular solve one-spring.json -o r.json"
COMPILING = "the same solve, compiling funicular's sources"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs of each (default 5)")
    args = parser.parse_args()
    src = str(Path(__file__).resolve().parents[1] / "src")
    path = src + os.pathsep + os.environ.get("PYTHONPATH", "")
    base = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    python = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        model, result = os.path.join(tmp, "one.json"), os.path.join(tmp, "r.json")
        cached = {**base, "PYTHONPATH": path, "PYTHONPYCACHEPREFIX": os.path.join(tmp, "pyc")}
        compiling = {**base, "PYTHONPATH": path, "PYTHONDONTWRITEBYTECODE": "1"}
        compiling.pop("PYTHONPYCACHEPREFIX", None)
        one_spring(model)
        solve = [python, "-m", "funicular", "solve", model, "-o", result]
        rows = {
            FLOOR: ([python, "-c", "import numpy, scipy.sparse"], cached),
            'python -c "import funicular"': ([python, "-c", "import funicular"], cached),
            "funicular --help": ([python, "-m", "funicular", "--help"], cached),
            SOLVE: (solve, cached),
            COMPILING: (solve, compiling),
        }
        for command, env in rows.values():  # fill the bytecode cache and the file cache
            wall(command, env)
        times: dict[str, list[float]] = {label: [] for label in rows}
        for _ in range(args.repeat):
            for label, (command, env) in rows.items():
                times[label].append(wall(command, env))
    medians = {label: statistics.median(t) for label, t in times.items()}
    floor = medians[FLOOR]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"start-up, median of {args.repeat} whole processes each, interleaved ({python}, "
        f"load average {load:.2f} at the end)"
    )
    for label, median in medians.items():
        spread = f"{min(times[label]):.3f}-{max(times[label]):.3f}"
        print(f"  {label:<46} {median:6.3f} s  ({spread})  {median / floor:4.2f}x the floor")
    helped = medians["funicular --help"]
    met = {True: "met", False: "NOT met"}
    print(
        f"targets: --help {helped:.3f} s (< 0.2 s: {met[helped < 0.2]}); "
        f"solve {medians[SOLVE] / floor:.2f}x the floor (<= 1.3x: "
        f"{met[medians[SOLVE] <= 1.3 * floor]}); compiling the sources "
        f"{medians[COMPILING] / floor:.2f}x"
    )


if __name__ == "__main__":
    main()
