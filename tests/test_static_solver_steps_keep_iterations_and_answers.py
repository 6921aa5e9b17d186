"""The static solver takes the same iterations to the same answers as the recorded reference.

Any rewrite of the iteration (named steps, new checks) must reproduce the flat-start
solves recorded in ``tests/data/static_newton_reference.npz`` (see
``tests/static_reference.py``): the same counts exactly and the same positions to
round-off.
"""

from __future__ import annotations

import numpy as np
import pytest

from funicular.linalg import available_backends
from static_reference import BACKENDS, CASES, REFERENCE, solve_case


@pytest.mark.parametrize("backend", [b for b in BACKENDS if b in available_backends()])
@pytest.mark.parametrize("name", list(CASES))
def test_same_iterations_factorisations_and_positions(name: str, backend: str) -> None:
    reference = np.load(REFERENCE)
    key = f"{backend}/{name}"
    r = solve_case(name, backend)
    iterations, factorizations, converged = reference[f"{key}/counts"].tolist()
    assert (r.iterations, r.factorizations, r.converged) == (
        iterations,
        factorizations,
        bool(converged),
    )
    positions = reference[f"{key}/positions"]
    span = float(np.ptp(positions, axis=0).max())
    np.testing.assert_allclose(r.positions, positions, rtol=0, atol=1e-9 * span)
    # the residuals to 1e-4 of themselves down to 1e-12 of the load (round-off below):
    # MKL and OpenBLAS pick their kernels by processor (AVX2, AVX-512), which moves the
    # last bits of every factorisation, and on the irregular nets (compressed flaps) the
    # iteration carries such a difference up to 1e-5 of a late residual
    np.testing.assert_allclose(r.history, reference[f"{key}/history"], rtol=1e-4, atol=1e-12)
