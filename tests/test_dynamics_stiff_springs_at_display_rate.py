"""k·dt²/m = 1e6 at dt = 1/30 s: implicit Euler stays stable; RK4 sub-steps, or says it cannot."""

import numpy as np
import pytest

from funicular import SolverError, State, solve
from funicular.assembly import springs_energy, springs_of, springs_vectors
from funicular.examples import chain
from funicular.solvers.dynamics import StopRules, simulate, stable_step

DT = 1 / 30
K = 1e6 / DT**2  # with unit masses


@pytest.fixture(scope="module")
def stiff_chain():
    # drawn a little slack: the elastic energy at the start is small
    return chain(6, span=5.0, rest_length=5.0 / 6 * 1.001, stiffness=K)


def test_implicit_is_stable_and_settles_at_display_rate(stiff_chain):
    run = simulate(stiff_chain, dt=DT, drag=2.0, stop=StopRules(max_speed=1e-6, max_time=60.0))
    assert run.settled, run.reason
    x = run.state.positions
    assert np.isfinite(x).all()
    expected = solve(stiff_chain).positions
    assert np.abs(x - expected).max() < 1e-6


def total_energy(model, state, kinetic):
    springs = springs_of(model)
    lengths = springs_vectors(np.asarray(state.positions), springs.ends)[1]
    weights = model.external_forces
    return kinetic + springs_energy(lengths, springs) - float(np.sum(weights * state.positions))


def energies_of(model, integrator, steps):
    energies = []
    run = simulate(
        model,
        integrator=integrator,
        dt=DT,
        stop=StopRules(max_steps=steps),
        progress=lambda s, info: energies.append(total_energy(model, s, info.kinetic_energy)),
    )
    return run, total_energy(model, State.of(model.positions), 0.0), np.array(energies)


def test_implicit_total_energy_never_grows(stiff_chain):
    run, start, energies = energies_of(stiff_chain, "implicit", 90)
    # backward Euler only dissipates: the total energy falls from its start
    assert energies.max() <= start
    assert energies[-1] < start - 1.0


def test_rk4_sub_steps_instead_of_blowing_up(stiff_chain):
    h = stable_step(stiff_chain, "rk4")
    assert h < DT / 300  # ω_max·dt ≈ 2000 here
    run, start, energies = energies_of(stiff_chain, "rk4", 2)
    assert run.substeps == pytest.approx(DT / h, rel=0.05)
    assert np.isfinite(run.state.positions).all()
    # the cable snaps taut and rings; within its stable step RK4 only loses a little energy
    assert energies.max() <= start
    assert start - energies.min() <= 1e-3 * start


def test_rk4_says_when_the_step_needs_too_many_sub_steps(stiff_chain):
    message = (
        r"rk4: the step dt = 0\.03333 s is \d+(\.\d+)? times the stable step \S+ s .* "
        r"more than max_substeps = 10; use a smaller dt"
    )
    with pytest.raises(SolverError, match=message):
        simulate(stiff_chain, integrator="rk4", dt=DT, max_substeps=10, stop=StopRules(max_steps=1))


def test_stable_step_of_a_chain_is_the_textbook_bound():
    # equal masses m, springs k: ω_max = 2√(k/m) (geometric stiffness is zero at rest)
    model = chain(4, stiffness=100.0, rest_length=2.5)
    assert stable_step(model, "rk4") == pytest.approx(0.9 * 2.78 / (2 * np.sqrt(100.0)))
    assert stable_step(model, "implicit") == np.inf
