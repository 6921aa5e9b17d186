"""Model and result files of large nets: writing and reading, new path beside old.

    python benchmarks/bench_io.py                 # 10⁴ and 10⁵ particles
    python benchmarks/bench_io.py --sizes 1000    # a 10⁶-particle file (about 0.3 GB)

For an n×n net (the benchmark's irregular net: springs by stiffness, four-node faces)
it times, best of ``--repeat`` in one run:

- writing the model file: the layout with one entry per line, each line made by the
  json module's compiled encoder (what ``Model.to_file`` does), beside the same
  document dumped with ``indent=1`` (the pure-Python encoder, the layout before);
- reading it: the whole-part readers, beside the entry-by-entry particle and spring
  readers (what every file went through before, and what a file with an odd entry
  still goes through, for its message; faces and the model's checks as now in both);
- writing the result file of a solve (positions, reactions, forces, lengths, states and
  the model), both layouts;
- parsing the model file's JSON alone (``json.loads``), the floor under any reader.

Printed: seconds of each and the ratio old / new, with the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_static import irregular_net  # noqa: E402

from funicular.io import model_file  # noqa: E402
from funicular.io.atomic import write_text_atomic  # noqa: E402
from funicular.io.model_file import write_model  # noqa: E402
from funicular.io.result import StateResult, result_document, write_result  # noqa: E402
from funicular.model import Model  # noqa: E402


def machine() -> str:
    cpu = platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(
                line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")
            )
    except (OSError, StopIteration):
        pass
    load = ", load average {:.1f} {:.1f} {:.1f}".format(*os.getloadavg())
    return (
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}, "
        f"{os.cpu_count()} CPUs ({cpu}){load}"
    )


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def entry_by_entry(path: str) -> Model:
    fast = model_file._particles_fast, model_file._springs_fast
    model_file._particles_fast = lambda particles: None
    model_file._springs_fast = lambda springs, n: None
    try:
        return model_file.read_model(path)
    finally:
        model_file._particles_fast, model_file._springs_fast = fast


def fake_result(model: Model) -> StateResult:
    """A result with every field filled (values need not be an equilibrium to be written)."""
    x = model.positions
    d = x[model.springs_ends[:, 1]] - x[model.springs_ends[:, 0]]
    lengths = np.sqrt(np.einsum("ij,ij->i", d, d))
    return StateResult(
        positions=x,
        forces=model.springs_k * (lengths - model.springs_rest_lengths),
        lengths=lengths,
        reactions=np.where(model.fixed, 1.0, 0.0),
        converged=True,
        iterations=1,
        residual=0.0,
        relative_residual=0.0,
        reason="converged",
    )


def row(what: str, new: float, old: float) -> str:
    return f"  {what:<28} {new:8.2f} s  {old:8.2f} s   {old / new:5.1f}x"


def measure(n: int, repeat: int) -> None:
    """Print the three rows for an n×n net."""
    model = irregular_net(n, 0)
    model = model.replace(
        faces=[
            (i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j)
            for i in range(n - 1)
            for j in range(n - 1)
        ]
    )
    result = fake_result(model)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "model.json")
        out = os.path.join(tmp, "result.json")
        document = model_file.model_document(model)

        def indented(doc, target):
            write_text_atomic(target, json.dumps(doc, indent=1, allow_nan=False) + "\n")

        write_new = best(lambda: write_model(path, model), repeat)
        write_old = best(lambda: indented(model_file.model_document(model), path), repeat)
        write_model(path, model)
        size = os.path.getsize(path) / 1e6
        read_new = best(lambda: model_file.read_model(path), repeat)
        read_old = best(lambda: entry_by_entry(path), repeat)
        parse = best(lambda: json.loads(Path(path).read_text(encoding="utf-8")), repeat)
        back = model_file.read_model(path)
        assert np.array_equal(back.positions, model.positions)
        assert (
            back.faces == model.faces
            and document["springs"] == (model_file.model_document(back)["springs"])
        )
        result_new = best(lambda: write_result(out, model, result), repeat)
        result_old = best(lambda: indented(result_document(model, result), out), repeat)
    print(
        f"{n * n} particles, {model.n_springs} springs, {len(model.faces)} faces "
        f"(model file {size:.1f} MB)"
    )
    print(row("write the model file", write_new, write_old))
    print(row("read the model file", read_new, read_old))
    print(row("write the result file", result_new, result_old))
    print(f"  {'parse the JSON alone':<28} {parse:8.2f} s", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 317], help="net sides")
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure (the best)")
    args = parser.parse_args()
    print(f"machine: {machine()}")
    print(f"  {'':<28} {'new':>10}  {'before':>10}   ratio")
    for n in args.sizes:
        measure(n, args.repeat)


if __name__ == "__main__":
    main()
