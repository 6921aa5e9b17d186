"""As EI → 0 a heavy rod hangs as the chain of its springs: the discrete catenary.

The oracle is the exact equilibrium of n springs with n − 1 equal weights
(``oracles.discrete_elastic_chain``, section 1 of the reference), solved apart from the
package. The rod's centreline is those springs and particles; its bending stiffness
adds a moment the chain lacks, so the form departs from the chain's by O(EI).
"""

from __future__ import annotations

import numpy as np

from funicular import solve
from funicular.elements.rods import place_rod
from oracles import discrete_elastic_chain
from rod_models import straight_rod

N, EDGE, EA, WEIGHT, SPAN, G = 12, 0.1, 1e4, 0.5, 0.9, 9.81


def departure(EI: float, chain: np.ndarray) -> float:
    """The largest distance of the heavy rod's particles from the chain's."""
    model, rod = straight_rod(
        N,
        N * EDGE,
        EI=EI,
        GJ=EI,
        EA=EA,
        mass=WEIGHT / G,
        start="fork",
        end="fork",
        normal=[0.0, 1.0, 0.0],
    )
    model = place_rod(model, rod, np.c_[chain[:, 0], 0 * chain[:, 0], chain[:, 1]])
    result = solve(model)
    assert result.converged
    return float(np.abs(result.positions[rod.nodes][:, [0, 2]] - chain).max())


def test_the_rod_tends_to_the_discrete_catenary_linearly_in_ei():
    chain, _, _ = discrete_elastic_chain(N, EDGE, EA / EDGE, WEIGHT, SPAN, 0.0)
    gaps = [departure(EI, chain) for EI in (1e-3, 1e-4, 1e-5)]
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 1e-5 * SPAN
    for coarse, fine in zip(gaps, gaps[1:], strict=False):
        assert 5 < coarse / fine < 15  # ten times softer, about ten times closer
