"""The static solver takes the same iterations to the same answers as the recorded reference.

``tests/data/static_newton_reference.npz`` holds, for a set of nets from the flat
(drawn) start, the Newton iterations, factorisations, residual history and positions
the solver gave when the reference was recorded. Any rewrite of the iteration
(named steps, new checks) must reproduce them: the same counts exactly and the same
positions to round-off. Run this module as a script to re-record after a change
that is *meant* to alter the iterations.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from funicular import solve
from funicular.examples import build, grid, gridshell
from funicular.linalg import available_backends

REFERENCE = Path(__file__).parent / "data" / "static_newton_reference.npz"
BACKENDS = ("pardiso", "cholmod")


def irregular(seed: int, n: int = 30):
    """A designer's net: spacing 0.4, k = 3e4, masses 0.1, six random supports."""
    rng = np.random.default_rng(seed)
    cells = rng.choice(n * n, size=6, replace=False)
    supports = [(int(c) // n, int(c) % n) for c in cells]
    return grid(n, spacing=0.4, mass=0.1, stiffness=3e4, supports=supports)


CASES = {
    "grid26-k1e2": lambda: grid(26, stiffness=1e2),
    "grid26-k1e4": lambda: grid(26, stiffness=1e4),
    "grid26-k1e6": lambda: grid(26, stiffness=1e6),
    "gridshell": lambda: gridshell(),
    "gridshell-k1e3": lambda: gridshell(stiffness=1e3),
    "chain-40": lambda: build("chain-40"),
    "catenary-7": lambda: build("catenary-7"),
    "chains": lambda: build("chains"),
    "three-bar": lambda: build("three-bar"),
    "cone-dome": lambda: build("cone-dome"),
    "cathedral": lambda: build("cathedral"),
    "irregular-1": lambda: irregular(1),
    "irregular-2": lambda: irregular(2),
}


def _solve(name: str, backend: str):
    return solve(CASES[name](), backend=backend, factor_threads=1)


def _record() -> None:
    data = {}
    for backend in BACKENDS:
        for name in CASES:
            r = _solve(name, backend)
            key = f"{backend}/{name}"
            data[f"{key}/counts"] = np.array([r.iterations, r.factorizations, int(r.converged)])
            data[f"{key}/history"] = np.array(r.history)
            data[f"{key}/positions"] = r.positions
            data[f"{key}/energy"] = np.array(r.energy)
            print(key, r.iterations, r.factorizations, r.converged, r.reason)
    np.savez_compressed(REFERENCE, **data)


@pytest.mark.parametrize("backend", [b for b in BACKENDS if b in available_backends()])
@pytest.mark.parametrize("name", list(CASES))
def test_same_iterations_factorisations_and_positions(name: str, backend: str) -> None:
    reference = np.load(REFERENCE)
    key = f"{backend}/{name}"
    r = _solve(name, backend)
    iterations, factorizations, converged = reference[f"{key}/counts"].tolist()
    assert (r.iterations, r.factorizations, r.converged) == (
        iterations,
        factorizations,
        bool(converged),
    )
    positions = reference[f"{key}/positions"]
    span = float(np.ptp(positions, axis=0).max())
    np.testing.assert_allclose(r.positions, positions, rtol=0, atol=1e-9 * span)
    np.testing.assert_allclose(r.history, reference[f"{key}/history"], rtol=1e-6, atol=1e-15)


if __name__ == "__main__":
    if sys.argv[1:] != ["record"]:
        raise SystemExit(
            "usage: python tests/test_static_solver_steps_keep_iterations_and_answers.py record"
        )
    _record()
