"""A back end whose library loads late gets the same thread limits and the same answers.

The sparse back ends load their libraries when first used, not at import, and so often
inside the thread limit a solve holds (:func:`funicular.linalg.blas_limit`). The
limit must hold for those late pools as for the ones loaded before it began, and be
undone with it; and which back end happened to load first must not change an answer
(MKL fixes its OpenMP runtime at its first call, and PARDISO's rounding follows it).
Each check runs fresh interpreters, where nothing has been loaded yet.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from funicular.linalg import available_backends

SRC = str(Path(__file__).resolve().parents[1] / "src")
LIBRARIES = [b for b in available_backends() if b != "superlu"]  # SuperLU is SciPy's own

POOLS = """
import threadpoolctl
def pools():
    return {p["filepath"]: p["num_threads"] for p in threadpoolctl.threadpool_info()}
"""


def run_fresh(code: str):
    """The JSON a fresh interpreter prints last after running ``code``."""
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_library_loaded_inside_a_limit_is_limited_and_given_back():
    names = repr(LIBRARIES)
    free = run_fresh(
        f"{POOLS}from funicular.linalg import Factorizer\nbefore = pools()\n"
        f"for name in {names}:\n    Factorizer(name)\n"
        "import json\nprint(json.dumps([before, pools()]))"
    )
    limited = run_fresh(
        f"{POOLS}from funicular.linalg import Factorizer, blas_limit\n"
        f"with blas_limit(1, 3):\n    for name in {names}:\n        Factorizer(name)\n"
        "    inside = pools()\n"
        "import json\nprint(json.dumps([inside, pools()]))"
    )
    before, loaded = free
    inside, after = limited
    late = set(loaded) - set(before)  # MKL's and CHOLMOD's BLAS and OpenMP pools
    assert bool(late) == bool(LIBRARIES)
    assert set(inside) == set(loaded) == set(after)
    for path in late:  # system libraries: the factorisation's share
        assert inside[path] == 3, path
    for path in before:  # the wheels' pools (NumPy's, SciPy's): one thread
        assert inside[path] == 1, path
    assert after == loaded  # each pool back as it was, those loaded late included


SOLVE = """
import hashlib, json
from funicular.examples import chain
from funicular.solvers.static import solve
r = solve(chain(40))
layers = sorted(p.get("threading_layer", "") for p in threadpoolctl.threadpool_info()
                if p["internal_api"] == "mkl")
print(json.dumps([r.backend, hashlib.sha256(r.positions.tobytes()).hexdigest(), layers]))
"""


def test_the_answer_does_not_depend_on_which_back_end_loaded_first():
    default_first = run_fresh(f"{POOLS}{SOLVE}")
    all_first = run_fresh(
        f"{POOLS}from funicular.linalg import available_backends\n"
        f"assert available_backends() == {available_backends()!r}\n{SOLVE}"
    )
    backend, digest, layers = default_first
    assert backend == available_backends()[0]
    assert default_first == all_first  # the same back end, bits and MKL threading layer
    if {"pardiso", "cholmod"} <= set(LIBRARIES):  # one OpenMP runtime: GNU's, CHOLMOD's
        assert layers == ["gnu"]


def test_scipy_blas_imported_after_a_limit_looked_is_limited_by_the_next_one():
    """SciPy's OpenBLAS arrives with scipy.linalg, which the solvers import late (the
    stability check's eigen-solver): a limit after that import holds it too, although an
    earlier limit had already looked at the pools without it."""
    loaded, inside, after = run_fresh(
        f"{POOLS}import numpy, scipy.sparse\nfrom funicular.linalg import blas_limit\n"
        "with blas_limit(1):\n    pass\n"
        "import scipy.sparse.linalg\nloaded = pools()\n"
        "with blas_limit(1):\n    inside = pools()\n"
        "import json\nprint(json.dumps([loaded, inside, pools()]))"
    )
    scipy_blas = [path for path in inside if "scipy.libs" in path or "scipy/.libs" in path]
    assert scipy_blas, inside  # it was loaded by the import
    for path in scipy_blas:
        assert inside[path] == 1, path
    assert after == loaded  # and given back when the limit ends
