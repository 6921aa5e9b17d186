"""``least_energy``: an answer with no compressed spring is the lowest equilibrium of all.

Where no spring that resists compression is shorter than its rest length, the energy
equals its convex relaxation, so an equilibrium there is the global minimum. Checked
against independent evidence: other starts end in the same form, no perturbed form
has less energy, a snap-through arch has a higher equilibrium that is not marked,
and the linear force-density nets are marked when every q > 0.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from funicular import Model, ModelBuilder, solve
from funicular.examples import build
from funicular.solvers._newton import Problem
from funicular.structure import build_structure


def arch(z: float, stiffness: float = 1e3) -> Model:
    """Two springs from (±1, 0, 0) to a unit mass at height ``z`` (held in y), rest √2.

    It has two stable equilibria: hanging below (tension) and standing above (a
    compressed shallow arch that has not snapped through).
    """
    m = ModelBuilder()
    a = m.add_particle([-1, 0, 0], fixed=True)
    b = m.add_particle([1, 0, 0], fixed=True)
    c = m.add_particle([0, 0, z], mass=1.0, fixed=[False, True, False])
    for i, j in ((a, c), (c, b)):
        m.add_spring(i, j, stiffness=stiffness, rest_length=np.sqrt(2.0))
    return m.build()


def membrane(n: int, seed: int) -> Model:
    """An n×n net held along its whole edge, pre-stretched, random stiffnesses and masses."""
    rng = np.random.default_rng(seed)
    m = ModelBuilder()
    ids = {}
    for i in range(n):
        for j in range(n):
            edge = i in (0, n - 1) or j in (0, n - 1)
            ids[i, j] = m.add_particle([i, j, 0.0], mass=float(rng.uniform(0.5, 2.0)), fixed=edge)
    for i in range(n):
        for j in range(n):
            for di, dj in ((1, 0), (0, 1)):
                if i + di < n and j + dj < n:
                    m.add_spring(
                        ids[i, j],
                        ids[i + di, j + dj],
                        stiffness=float(10 ** rng.uniform(1, 4)),
                        rest_length=0.8,
                    )
    return m.build()


def energy_at(model: Model, x: np.ndarray) -> float:
    return Problem(model, build_structure(model.springs_ends, model.fixed)).evaluate(x)[0]


@pytest.mark.parametrize("name", ["chain-40", "catenary-7", "three-bar", "cone-dome", "chains"])
def test_nets_in_tension_are_marked_lowest(name):
    r = solve(build(name))
    assert r.converged and r.stable
    assert np.all(r.forces >= 0)
    assert r.least_energy


@pytest.mark.parametrize("name", ["gridshell"])
def test_nets_with_compressed_springs_are_not_marked(name):
    r = solve(build(name))
    assert r.converged and np.any(r.forces < 0)
    assert not r.least_energy


def test_the_standing_arch_is_a_higher_equilibrium_and_not_marked():
    up = solve(arch(1.0))
    down = solve(arch(-1.0))
    assert up.converged and up.stable and down.converged and down.stable
    assert up.positions[2, 2] > 0.9 and down.positions[2, 2] < -0.9
    assert np.all(up.forces < 0) and np.all(down.forces > 0)
    assert not up.least_energy and down.least_energy
    assert down.energy < up.energy  # the marked one is the lower, as proved


def test_cables_may_be_slack_and_struts_must_be():
    m = ModelBuilder.from_model(arch(-1.0))
    slack = m.add_particle([0, 0, -3], fixed=True)
    m.add_spring(2, slack, stiffness=1e3, rest_length=5.0, behavior="tension_only")
    r = solve(m.build())
    assert r.converged and r.forces[2] == 0 and r.least_energy
    strut = ModelBuilder.from_model(arch(-1.0))
    below = strut.add_particle([0, 0, -1.5], fixed=True)
    strut.add_spring(2, below, stiffness=1e3, rest_length=1.0, behavior="compression_only")
    r = solve(strut.build())
    assert r.converged and r.forces[2] < 0  # the strut props the mass up
    assert not r.least_energy


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(3, 6), seed=st.integers(0, 10_000))
def test_a_net_marked_lowest_is_found_from_any_start_and_nothing_is_lower(n, seed):
    model = membrane(n, seed)
    r = solve(model)
    assert r.converged
    assume(r.least_energy)  # (a stiff spring can still squeeze a soft one short)
    assert np.all(r.forces >= 0)
    rng = np.random.default_rng(seed)
    start = model.positions + rng.normal(scale=0.5, size=model.positions.shape) * ~model.fixed
    other = solve(model, warm_start=start)
    assert other.converged
    assert other.energy == pytest.approx(r.energy, rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(other.positions, r.positions, atol=1e-6 * n)
    for scale in (1e-3, 1e-1, 1.0):  # nothing nearby or far away has less energy
        moved = r.positions + rng.normal(scale=scale, size=r.positions.shape) * ~model.fixed
        assert energy_at(model, moved) >= r.energy - 1e-9 * abs(r.energy)


def test_force_density_nets_are_marked_when_every_q_is_positive():
    def net(q):
        m = ModelBuilder()
        a = m.add_particle([0, 0, 0], fixed=True)
        b = m.add_particle([1, 0, 0], mass=1.0)
        c = m.add_particle([2, 0, 0], fixed=True)
        m.add_spring(a, b, force_density=q)
        m.add_spring(b, c, force_density=q)
        return m.build()

    assert solve(net(10.0)).least_energy
    assert not solve(net(-10.0)).least_energy


def test_a_result_file_says_it(tmp_path):
    from funicular.io.result import result_document

    m = build("chain-40")
    assert result_document(m, solve(m))["least_energy"] is True
    g = build("gridshell")
    assert result_document(g, solve(g))["least_energy"] is False
