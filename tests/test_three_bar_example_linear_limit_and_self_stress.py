"""The three-bar example (paper, Fig. 4): linear elastic limit and the self-stress variant."""

from __future__ import annotations

import numpy as np

from funicular import solve
from funicular.examples import build
from funicular.plots.figures import three_bar_forces


def _linear_forces(model):
    """Small-displacement bar forces: K = sum EA/L u u^T, d = K^-1 F, N = EA/L u.d (x-z plane)."""
    node = 0
    q = model.positions[1:][:, [0, 2]]
    p = model.positions[node, [0, 2]]
    lengths = np.linalg.norm(p - q, axis=1)
    u = (p - q) / lengths[:, None]
    ea = model.springs_EA
    K = sum(ea[b] / lengths[b] * np.outer(u[b], u[b]) for b in range(3))
    d = np.linalg.solve(K, model.loads[node, [0, 2]])
    return ea / lengths * (u @ d)


def test_bar_forces_tend_to_the_linear_formula_as_load_over_EA_falls():
    errors = []
    for ea in (1e5, 1e6, 1e7):  # load / EA = 1e-4, 1e-5, 1e-6
        model = build("three-bar", EA=ea)
        result = solve(model)
        assert result.converged, result.reason
        linear = _linear_forces(model)
        errors.append(float(np.abs(result.forces - linear).max() / np.abs(linear).max()))
    assert errors[-1] < 1e-5
    assert errors[1] < 0.2 * errors[0] and errors[2] < 0.2 * errors[1]  # first order in load/EA


def test_the_paper_s_ordering_cd_largest_ad_smallest_all_tension():
    result = solve(build("three-bar"))
    bc, cd, ad = result.forces
    assert cd > bc > ad > 0


def test_cd_too_long_is_compressed_and_raises_the_tension_in_bc_and_ad():
    plain = three_bar_forces(m := build("three-bar"), solve(m).forces)
    stressed_model = build("three-bar", cd_extra_length=0.001)
    stressed = solve(stressed_model)
    assert stressed.converged and stressed.stable
    forces = three_bar_forces(stressed_model, stressed.forces)
    assert forces["CD"] < 0
    assert forces["BC"] > plain["BC"] and forces["AD"] > plain["AD"]


def test_without_load_the_misfit_leaves_a_pure_self_stress_state():
    model = build("three-bar", load=0.0, cd_extra_length=0.001)
    result = solve(model)
    assert result.converged
    # a self-stress state: no net force on the node and reactions that sum to zero
    assert np.abs(result.reactions.sum(axis=0)).max() < 1e-9 * np.abs(result.forces).max()
    bc, cd, ad = result.forces
    assert cd < 0 < bc and ad > 0
