"""``solve(start="force-density")``: the drawn plan plus the unit-q sag, scaled to least energy.

The sag shape is the force-density form of the same network with every q = 1 (for
a chain, the discrete parabola); the start is never higher in energy than the
drawing; from it the solver still finds an equilibrium (on the reference nets, the
flat start's one), in far fewer iterations on a soft net; bad settings are named.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from funicular import Model, ModelBuilder, solve
from funicular.cli import main
from funicular.examples import build, grid
from funicular.solvers._newton import Problem
from funicular.solvers.starts import sag_shape, sag_start
from funicular.structure import build_structure
from static_reference import CASES, REFERENCE


def problem_of(model: Model) -> Problem:
    return Problem(model, build_structure(model.springs_ends, model.fixed))


def chain(segments: int, weight: float, ends=True, loads=None) -> Model:
    m = ModelBuilder(gravity=(0.0, 0.0, -1.0))
    ids = [
        m.add_particle(
            [i, 0, 0],
            mass=weight,
            fixed=ends if i in (0, segments) else False,
            load=(loads or {}).get(i),
        )
        for i in range(segments + 1)
    ]
    for a, b in zip(ids, ids[1:], strict=False):
        m.add_spring(a, b, stiffness=100.0)
    return m.build()


@pytest.mark.parametrize("segments", [2, 5, 12])
def test_a_chain_s_sag_shape_is_the_unit_force_density_parabola(segments):
    weight = 0.7
    phi, factorizations = sag_shape(problem_of(chain(segments, weight)), None)
    i = np.arange(segments + 1)
    np.testing.assert_allclose(phi[:, 2], -weight * i * (segments - i) / 2, atol=1e-12)
    np.testing.assert_array_equal(phi[:, :2], 0.0)
    assert factorizations == 1  # one Laplacian, for the one loaded axis


def test_an_axis_held_by_nothing_gives_no_sag_shape():
    # nothing holds x, and x carries loads (balanced: the model has an equilibrium)
    m = chain(4, 1.0, ends=[False, True, True], loads={1: [1.0, 0, 0], 3: [-1.0, 0, 0]})
    problem = problem_of(m)
    assert sag_shape(problem, None)[0] is None
    x, _ = sag_start(problem, m.positions, None)
    np.testing.assert_array_equal(x, m.positions)  # the drawn start, untouched


@pytest.mark.parametrize("name", list(CASES))
def test_the_start_is_never_above_the_drawing(name):
    model = CASES[name]()
    problem = problem_of(model)
    x, _ = sag_start(problem, model.positions, None)
    assert problem.evaluate(x)[0] <= problem.evaluate(model.positions)[0]
    assert np.array_equal(x[model.fixed], model.positions[model.fixed])  # supports stay


@pytest.mark.parametrize("name", list(CASES))
def test_on_the_reference_nets_it_ends_where_the_flat_start_does(name):
    # a record of these nets, not a promise: a net with several equilibria may end in
    # another one from the sag (the 317×317 grid at k = 1e4 does, by 5e-8 of its energy)
    flat = float(np.load(REFERENCE)[f"pardiso/{name}/energy"])
    r = solve(CASES[name](), start="force-density")
    assert r.converged and r.stable
    assert r.energy <= flat + 1e-9 * abs(flat)


def test_a_soft_net_needs_far_fewer_iterations_from_the_sag():
    model = grid(40, stiffness=1e2)
    drawn, sag = solve(model), solve(model, start="force-density")
    assert sag.converged and sag.stable
    assert sag.energy == pytest.approx(drawn.energy, rel=1e-12)
    assert 2 * sag.iterations <= drawn.iterations, (sag.iterations, drawn.iterations)


def test_bad_starts_are_named():
    m = build("three-bar")
    with pytest.raises(ValueError) as info:
        solve(m, start="sagged")
    assert str(info.value) == "start must be 'drawn' or 'force-density', got 'sagged'"
    with pytest.raises(ValueError) as info:
        solve(m, start="force-density", warm_start=m.positions)
    assert str(info.value) == (
        "start='force-density' and warm_start are two starts: give one of them, not both"
    )


def test_the_command_line_takes_the_start(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["solve", "chain-40", "--start", "force-density", "-o", str(out)]) == 0
    assert "least energy: proved" in capsys.readouterr().out
    document = json.loads(out.read_text())
    assert document["converged"] and document["least_energy"] is True
    assert main(["solve", "chain-40", "--start", "sagged"]) == 2
    assert capsys.readouterr().err.strip() == (
        "funicular: error: --start: invalid choice: 'sagged' (choose from 'drawn', 'force-density')"
    )
