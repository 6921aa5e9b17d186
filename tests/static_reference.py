"""The nets of the static solver's recorded reference, and how to record it.

``tests/data/static_newton_reference.npz`` holds, for each net below solved from its
flat (drawn) start on each fast back end, the Newton iterations, factorisations,
residual history, positions and energy. ``python tests/static_reference.py record``
rewrites it (only after a change that is meant to alter the iterations).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from funicular import solve
from funicular.examples import build, grid, gridshell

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


def solve_case(name: str, backend: str):
    return solve(CASES[name](), backend=backend, factor_threads=1)


def record() -> None:
    data = {}
    for backend in BACKENDS:
        for name in CASES:
            r = solve_case(name, backend)
            key = f"{backend}/{name}"
            data[f"{key}/counts"] = np.array([r.iterations, r.factorizations, int(r.converged)])
            data[f"{key}/history"] = np.array(r.history)
            data[f"{key}/positions"] = r.positions
            data[f"{key}/energy"] = np.array(r.energy)
            print(key, r.iterations, r.factorizations, r.converged, r.reason)
    np.savez_compressed(REFERENCE, **data)


if __name__ == "__main__":
    if sys.argv[1:] != ["record"]:
        raise SystemExit("usage: python tests/static_reference.py record")
    record()
