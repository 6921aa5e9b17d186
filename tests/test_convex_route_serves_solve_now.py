"""Where a net is tension-only, the session's "solve now" takes the convex route (and so
do the sweeps and the design's forward solves, by the same test); elsewhere it keeps the
damped Newton."""

from __future__ import annotations

import numpy as np

from funicular.examples import grid
from funicular.model import TENSION_ONLY
from funicular.session import Session
from funicular.solvers.convex import applies


def cables(model):
    return model.replace(springs_behavior=np.full(model.n_springs, TENSION_ONLY))


def test_the_convex_route_applies_to_tension_only_nets_only():
    assert applies(cables(grid(5, inset=1)))
    assert not applies(grid(5, inset=1))


def test_solve_now_on_a_tension_only_net_takes_the_convex_route_and_proves_it_least():
    s = Session(cables(grid(6, inset=1)))
    s.solve_static()
    s.step(1)
    result = s.last_equilibrium
    assert result.converged and result.report.method == "auto"
    assert result.report.certificate.startswith("least energy: proved")
    assert result.report.energy_bound is not None


def test_solve_now_on_an_elastic_net_keeps_the_damped_newton():
    s = Session(grid(6, inset=1))
    s.solve_static()
    s.step(1)
    result = s.last_equilibrium
    assert result.converged and result.report.method == "newton"
    assert result.report.energy_bound is None


def test_solve_now_takes_a_method_given_by_name():
    s = Session(grid(6, inset=1))
    s.solve_static(method="auto")
    s.step(1)
    result = s.last_equilibrium
    assert result.converged and result.report.method == "auto"
    assert result.report.energy_bound <= result.energy
