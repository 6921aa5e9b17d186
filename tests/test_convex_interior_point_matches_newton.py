"""The convex interior point finds the damped Newton's tension-only form, and its bound holds.

Oracles: the discrete elastic chain's exact form (``oracles.discrete_elastic_chain``), the
damped Newton's answer on the same tension-only net (its energy is convex, so both must
reach the one minimum), and SciPy's general minimiser on tiny nets for the bound.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from funicular import ModelBuilder, solve
from funicular.errors import ModelError
from funicular.examples import build, chain, grid
from funicular.linalg import Factorizer
from funicular.model import COMPRESSION_ONLY, ELASTIC, TENSION_ONLY
from funicular.options import NewtonOptions
from funicular.solvers.convex import IPM_TOLERANCE, convex_minimum
from funicular.structure import structure_of
from oracles import discrete_elastic_chain

G = 9.81
REFERENCE_NETS = ("chain-40", "catenary-7", "chains", "three-bar", "cone-dome", "cathedral")


def cables(model):
    return model.replace(springs_behavior=np.full(model.n_springs, TENSION_ONLY))


def span_of(model) -> float:
    return float(np.ptp(model.positions, axis=0).max())


@pytest.mark.parametrize("name", [*REFERENCE_NETS, "gridshell", "grid-25"])
def test_interior_point_reaches_the_damped_newtons_tension_only_form(name):
    model = cables(build(name))
    newton = solve(model)
    convex = solve(model, method="convex")
    assert convex.converged and newton.converged, convex.reason
    assert convex.report.method == "convex"
    assert np.abs(convex.positions - newton.positions).max() <= 1e-9 * span_of(model)
    assert convex.relative_residual <= 1e-9
    assert convex.stable and convex.least_energy
    assert convex.report.certificate.startswith("least energy: proved")
    # the supports carry the loads
    total = convex.reactions.sum(axis=0) + model.external_forces.sum(axis=0)
    assert np.abs(total).max() <= 1e-8 * np.abs(model.external_forces).sum()


@pytest.mark.parametrize("rise", [0.0, 2.5])
def test_interior_point_matches_the_exact_discrete_chain(rise):
    n, span, mass, k = 12, 10.0, 1.5, 1e3
    a = 1.3 * span / n
    model = chain(n, rest_length=a, span=span, rise=rise, mass=mass, stiffness=k)
    result = solve(cables(model), method="convex", tolerance=1e-12)
    nodes, _, _ = discrete_elastic_chain(n, a, k, mass * G, span, rise)
    assert np.abs(result.positions[:, [0, 2]] - nodes).max() <= 1e-9 * span


@pytest.mark.parametrize("name", ["chain-40", "cathedral", "gridshell"])
def test_the_interior_points_kkt_residual_is_below_its_tolerance(name):
    model = cables(build(name))
    structure = structure_of(model)
    minimum = convex_minimum(model, structure, Factorizer())
    assert minimum.converged, minimum.reason
    assert minimum.kkt <= IPM_TOLERANCE
    assert minimum.history[-1] == minimum.kkt and minimum.history[0] > minimum.kkt
    # one factorisation per interior-point iteration, one per polish iteration
    assert minimum.factorizations == minimum.iterations + minimum.polish_iterations
    assert minimum.iterations <= 40


def test_progress_is_called_once_per_iteration():
    calls = []
    result = solve(
        cables(build("cathedral")), method="convex", progress=lambda i, r: calls.append(i)
    )
    # each interior-point iteration, then the Newton's, numbered on from them (the
    # Newton reports the form it stops at too)
    assert calls == sorted(calls)
    assert sorted(set(calls)) == list(range(result.iterations + 1))


@st.composite
def small_nets(draw):
    n = draw(st.integers(3, 7))
    spacing = draw(st.floats(0.3, 2.0))
    k = draw(st.sampled_from([1e1, 1e3, 1e5]))
    mass = draw(st.floats(0.05, 5.0))
    count = draw(st.integers(2, 4))
    cells = draw(st.lists(st.integers(0, n * n - 1), min_size=count, max_size=count, unique=True))
    supports = [(c // n, c % n) for c in cells]
    model = grid(n, spacing=spacing, mass=mass, stiffness=k, supports=supports)
    return model


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_nets())
def test_random_small_tension_nets_agree_with_the_damped_newton(model):
    model = cables(model)
    newton = solve(model)
    convex = solve(model, method="convex")
    assert convex.converged, convex.reason
    assert convex.relative_residual <= 1e-9
    scale = abs(newton.energy) + np.abs(model.external_forces).sum() * span_of(model)
    # the energy is convex: both reach its one minimum value
    assert abs(convex.energy - newton.energy) <= 1e-9 * scale
    assert convex.report.energy_bound <= newton.energy + 1e-9 * scale


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_nets(), st.sampled_from(["elastic", "mixed"]))
def test_the_bound_is_below_every_equilibrium_found(model, kind):
    if kind == "mixed":
        behavior = np.where(np.arange(model.n_springs) % 3 == 0, TENSION_ONLY, ELASTIC)
        model = model.replace(springs_behavior=behavior.astype(np.int8))
    auto = solve(model, method="auto")
    newton = solve(model)
    scale = abs(newton.energy) + np.abs(model.external_forces).sum() * span_of(model)
    bound = auto.report.energy_bound
    assert bound is not None
    for found in (auto, newton):
        if found.converged:
            assert bound <= found.energy + 1e-9 * scale
    if auto.converged:
        assert auto.report.certificate.startswith("least energy: ")


def test_gridshell_reports_the_interval_and_ends_no_higher_than_newton():
    model = build("gridshell")
    auto = solve(model, method="auto")
    newton = solve(model)
    assert auto.converged and auto.stable
    assert auto.energy <= newton.energy + 1e-9 * abs(newton.energy)
    assert auto.report.energy_bound < auto.energy
    assert not auto.least_energy
    assert auto.report.certificate == (
        f"least energy: between {auto.report.energy_bound:.10g} and {auto.energy:.10g} "
        "(6 springs that push slack at the convex minimum)"
    )


def test_an_elastic_net_taut_at_the_convex_minimum_is_proved_least():
    model = build("grid-25")
    auto = solve(model, method="auto")
    assert auto.converged and auto.least_energy
    assert auto.report.certificate.startswith("least energy: proved (the convex minimum ")
    assert abs(auto.report.energy_bound - auto.energy) <= 1e-9 * abs(auto.energy)


def test_compression_only_members_contribute_nothing_to_the_relaxation():
    def hung(strut: bool):
        b = ModelBuilder()
        a = b.add_particle([0, 0, 0], fixed=True)
        c = b.add_particle([1, 0, 0], mass=1.0)
        d = b.add_particle([2, 0, 0], fixed=True)
        b.add_spring(a, c, stiffness=1e3, behavior=TENSION_ONLY)
        b.add_spring(c, d, stiffness=1e3, behavior=TENSION_ONLY)
        if strut:
            b.add_spring(a, d, stiffness=1e3, behavior=COMPRESSION_ONLY)
        return b.build()

    auto = solve(hung(True), method="auto")
    bare = solve(hung(False), method="convex")
    assert auto.converged and bare.converged
    assert np.abs(auto.positions - bare.positions).max() <= 1e-9 * 2.0
    assert auto.report.energy_bound == pytest.approx(bare.energy, rel=1e-12)


def test_a_bad_method_is_refused_by_name():
    with pytest.raises(ModelError) as error:
        NewtonOptions(method="ipm")
    assert str(error.value) == "method must be one of 'newton', 'convex', 'auto', got 'ipm'"


def test_convex_refuses_a_spring_that_pushes():
    with pytest.raises(ModelError) as error:
        solve(build("gridshell"), method="convex")
    assert str(error.value) == (
        "method 'convex' solves tension-only nets, and spring 0 is elastic (it pushes when "
        "shorter than its rest length): use method 'auto' (the convex relaxation, then the "
        "damped Newton on the model)"
    )


def test_the_command_takes_the_method_and_writes_the_bound(tmp_path, capsys):
    import json

    from funicular.cli import main

    out = tmp_path / "r.json"
    assert main(["solve", "gridshell", "--method", "auto", "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["method"] == "auto"
    assert doc["energy_bound"] < doc["energy"]
    assert doc["certificate"].startswith("least energy: between ")
    assert doc["certificate"] in capsys.readouterr().out
    assert main(["solve", "gridshell", "--method", "convex"]) == 2
    assert "method 'convex' solves tension-only nets" in capsys.readouterr().err


def test_a_stiff_nets_polish_takes_a_few_newton_steps():
    # many springs of a stiff net are within round-off of taut: the polish fixes which
    # are taut from the interior point's forces instead of crawling along the kinks
    model = cables(grid(32, stiffness=1e6))
    minimum = convex_minimum(model, structure_of(model), Factorizer())
    assert minimum.converged, minimum.reason
    assert minimum.polish_iterations <= 8
    newton = solve(model)
    assert np.abs(minimum.positions - newton.positions).max() <= 1e-9 * span_of(model)


def test_auto_goes_to_the_damped_newton_where_the_relaxation_has_no_minimum():
    # particle 2 can move along x only, pushed towards a support by its load and held
    # there by a strut alone: dropping the strut leaves nothing against that load, so
    # the relaxation is unbounded (a cable elsewhere keeps the model a net)
    b = ModelBuilder()
    a = b.add_particle([0, 0, 1], fixed=True)
    c = b.add_particle([1, 0, 0], fixed=True)
    p = b.add_particle([0, 0, 0], mass=1.0, fixed="yz", load=[1.0, 0.0, 0.0])
    q = b.add_particle([0, 0, 0.5], mass=1.0)
    b.add_spring(a, q, stiffness=1e3, behavior=TENSION_ONLY)
    b.add_spring(c, p, stiffness=1e3, behavior=COMPRESSION_ONLY)
    model = b.build()
    auto = solve(model, method="auto")
    newton = solve(model)
    assert auto.converged and auto.report.energy_bound is None
    # the damped Newton's own route, stages and all: no interior-point iteration
    assert auto.report.method == "newton"
    assert (auto.iterations, auto.factorizations) == (newton.iterations, newton.factorizations)
    assert np.array_equal(auto.positions, newton.positions)
    with pytest.raises(ModelError) as error:
        solve(model, method="convex")
    assert str(error.value).startswith(
        "method 'convex' solves tension-only nets, and spring 1 is compression-only"
    )


def test_a_compressed_force_density_member_has_no_convex_relaxation():
    model = build("cable-net")
    q = model.springs_force_density.copy()
    q[0] = -1.0
    model = model.replace(springs_force_density=q)
    with pytest.raises(ModelError) as error:
        convex_minimum(model, structure_of(model), Factorizer())
    assert str(error.value) == (
        "the convex solver needs force densities q > 0: spring 0 has q = -1 (a compressed "
        "force-density member has no convex relaxation)"
    )
