"""A spring split into n in series (k·n, c·n, L/n each) holds a weight where the spring held it
and damps its fall as the spring did; the session, the remedies and Model.subdivided share it."""

import numpy as np
import pytest

from funicular import ModelBuilder, solve
from funicular.io.model_file import model_document
from funicular.session import Session
from funicular.solvers.dynamics import StopRules, simulate
from funicular.statics.remedies import _subdivide

K, M, G, L = 100.0, 1.0, 9.81, 1.0


def hanging(stiffness=K, EA=None, damping=0.0, stretch=0.0):
    """A mass M hung from a support by one vertical spring of rest length L."""
    builder = ModelBuilder(gravity=[0.0, 0.0, -G])
    top = builder.add_particle([0.0, 0.0, 0.0], mass=0.0, fixed=True)
    bottom = builder.add_particle([0.0, 0.0, -(L + stretch)], mass=M)
    kw = {"stiffness": stiffness} if EA is None else {"EA": EA}
    builder.add_spring(top, bottom, rest_length=L, damping=damping, **kw)
    return builder.build()


@pytest.mark.parametrize("n", [2, 3, 5])
@pytest.mark.parametrize("ea", [None, K * L])
def test_the_weight_hangs_where_hookes_law_puts_it(n, ea):
    model = hanging(EA=ea) if ea else hanging()
    exact = -(L + M * G / K)  # the spring stretches by Mg / k
    assert solve(model).positions[1, 2] == pytest.approx(exact, rel=1e-9)
    split = model.subdivided(0, n)
    result = solve(split)
    assert result.converged
    assert result.positions[1, 2] == pytest.approx(exact, rel=1e-9)
    # massless joints: each piece carries the whole weight
    np.testing.assert_allclose(result.forces, M * G, rtol=1e-9)


def trajectory(model, steps=400, dt=0.005):
    run = simulate(model, dt=dt, stop=StopRules(max_steps=steps), record_every=1)
    return run.frames.positions[:, 1, 2]


def test_the_damped_fall_is_the_same_and_the_old_rule_damps_half_as_much():
    # ζ = 0.2; the mass starts 0.05 below its rest point, so every piece stays in tension
    c = 2 * 0.2 * np.sqrt(K * M)
    model = hanging(damping=c, stretch=M * G / K + 0.05)
    reference = trajectory(model)
    amplitude = 0.05
    assert np.ptp(reference[-100:]) < 0.2 * amplitude  # it does settle
    for n in (2, 3):
        split = trajectory(model.subdivided(0, n))
        # the joints carry the dynamics' mass floor (1e-3 of the mean mass): nearly massless
        assert np.abs(split - reference).max() < 0.005 * amplitude
    old = model.subdivided(0, 2)
    old = old.replace(springs_damping=np.full(old.n_springs, c))  # damping kept per piece:
    # the pair damps with c / 2
    assert np.abs(trajectory(old) - reference).max() > 0.1 * amplitude


def test_session_remedies_and_model_subdivide_alike():
    builder = ModelBuilder.from_model(hanging(damping=3.0))
    builder.add_particle([1.0, 0.0, -1.0], mass=0.0, fixed=True)
    builder.add_spring(1, 2, EA=50.0, damping=1.5, behavior="tension_only", group="g")
    model = builder.build()
    session = Session(model)
    j = session.subdivide_spring(1, mass=0.25)
    session.flush()
    assert j == 3
    expected = model.subdivided(1, 2, mass=0.25)
    assert model_document(session.model) == model_document(expected)
    remedied = _subdivide(model, 1, 0.0, 0.25)  # mass 0.25 × the mean positive mass (1)
    assert model_document(remedied) == model_document(expected)
    assert session.model.springs_damping[[1, 2]].tolist() == [3.0, 3.0]
