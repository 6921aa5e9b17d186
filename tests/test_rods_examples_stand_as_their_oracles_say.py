"""The rod examples: the cantilever is the elastica's, the pushed strip an elastica
arch, the arch bends only once its load leaves its funicular.

The buckled clamped–clamped elastica is four equal quarter-waves: its moment at the
clamps is minus its moment at the crown. The arch's rest shape is the catenary of its
own equal weights, so without the extra load it stands with next to no bending (the
thrust's shortening of the rib alone).
"""

from __future__ import annotations

import numpy as np
import pytest

from funicular import solve
from funicular.elements import element_sets
from funicular.examples import build
from test_rods_cantilever_matches_the_elastica import elastica


def rods_of(model):
    return [s for s in element_sets(model) if s.kind == "rod"][0]


def test_the_cantilever_example_is_the_elastica():
    model = build("cantilever", n=32, load=1.0, EA=1e6)
    result = solve(model, continuation=False)
    assert (result.converged or result.roundoff_limited) and result.stable
    tip = result.positions[32]
    theta, v, x = elastica(1.0)
    assert -tip[2] == pytest.approx(v, abs=2e-4) and tip[0] == pytest.approx(x, abs=2e-4)


def test_the_pushed_strip_has_minus_its_crown_moment_at_its_clamps():
    model = build("bent-strip", n=32, push=0.3)
    result = solve(model)
    assert result.converged and result.stable
    rods = rods_of(model)
    moments = rods.moments(result.positions)[:, 0]
    crown = moments[15]  # the interior vertex at mid-span (vertex 16 of 0..32)
    clamps = moments[-2:]  # the clamps' elements come after the interior ones
    np.testing.assert_allclose(clamps, -crown, rtol=0.02)
    assert result.positions[rods.nodes, 2].max() > 0.2  # it stands up


def test_the_arch_bends_only_off_its_funicular():
    plain = build("arch-with-bending", offset_load=0.0)
    result = solve(plain)
    assert result.converged and result.stable
    unloaded = np.abs(rods_of(plain).moments(result.positions)).max()
    loaded_model = build("arch-with-bending")
    loaded = solve(loaded_model)
    assert loaded.converged and loaded.stable
    bending = np.abs(rods_of(loaded_model).moments(loaded.positions)[:, 0]).max()
    # the thrust shortens the rib a little, which bends it a little
    assert unloaded < 5e-3 * bending
    assert loaded.positions[rods_of(loaded_model).nodes, 2].max() > 2.5  # it still stands
