"""catenary-7 (paper, Fig. 6): distance from the catenary = lumping + spring stretch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from funicular import solve
from funicular.examples import build
from funicular.statics.catenary import catenary_comparison, catenary_study
from oracles import discrete_elastic_chain


def test_particles_match_the_exact_discrete_elastic_chain():
    model = build("catenary-7")
    result = solve(model)
    assert result.converged
    nodes, _, _ = discrete_elastic_chain(8, 1.5, 1e6, 9.81, 10.0, 0.0)
    assert np.abs(result.positions[:, [0, 2]] - nodes).max() < 1e-9


def test_reference_catenary_has_the_chain_s_length_and_span():
    model = build("catenary-7")
    c = catenary_comparison(model, solve(model).positions)
    a, span = c["a"], 10.0
    assert 2 * a * math.sinh(span / (2 * a)) == pytest.approx(12.0, rel=1e-13)
    assert c["sag"] == pytest.approx(a * (math.cosh(span / (2 * a)) - 1), rel=1e-13)
    assert c["total"] == pytest.approx(c["discretisation"] + c["extension"], abs=1e-12)


def test_seven_masses_sit_within_one_percent_of_sag_mostly_from_lumping():
    model = build("catenary-7")
    c = catenary_comparison(model, solve(model).positions)
    assert np.abs(c["total"]).max() < 1.0
    assert np.abs(c["extension"]).max() < 0.02 * np.abs(c["discretisation"]).max()
    # the chain hangs symmetrically
    assert c["total"] == pytest.approx(c["total"][::-1], abs=1e-7)


def test_both_parts_vanish_as_the_masses_grow_and_EA_rises():
    rows = catenary_study(masses=(7, 15, 31), EA=(1.5e4, 1.5e6))
    assert all(r["converged"] for r in rows)
    lumping = [r["discretisation"] for r in rows if r["EA"] == 1.5e6]
    assert lumping[1] / lumping[0] == pytest.approx(0.25, rel=0.05)  # second order in 1 / n
    assert lumping[2] / lumping[1] == pytest.approx(0.25, rel=0.05)
    for n in (7, 15, 31):
        soft, stiff = (r["extension"] for r in rows if r["masses"] == n)
        assert stiff / soft == pytest.approx(0.01, rel=0.05)  # first order in 1 / EA
