"""Each goal's error enters the loss divided by a scale of the model (span, mean force).

A weight then means relative importance: a height goal beside an equal-force goal is
not swamped by the forces' larger numbers, and a model drawn in other units (mm
instead of m, N instead of kN) is the same problem, iterate by iterate.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import funicular
from funicular.design import optimize
from funicular.design.goals import EqualForce, TargetForce, TargetHeight, force_scale, span
from funicular.design.parameters import RestLength
from funicular.examples.nets import grid_net

CROWN = 40  # the centre of a 9 × 9 grid


def heavy_net():
    """A 9 × 9 net on its corners whose member forces run to thousands (kN)."""
    return grid_net(9, 9, 2.0, supports="corners", mass=50.0, stiffness=5e4)


def test_span_is_the_supports_extent_and_force_scale_the_mean_member_force():
    model = heavy_net()
    assert span(model) == pytest.approx(16.0)  # corners 16 apart along x and y
    forces = funicular.solve(model).forces
    assert force_scale(model) == pytest.approx(float(np.abs(forces).mean()), rel=1e-9)
    # fewer than two supports: every particle's box
    free = funicular.examples.chain(4).replace(fixed=np.zeros((5, 3), bool))
    assert span(free) == pytest.approx(10.0)


def test_a_height_goal_beside_equal_forces_gets_nearer_its_target():
    model = heavy_net()
    z0 = float(funicular.solve(model).positions[CROWN, 2])
    goals = [TargetHeight(particles=[CROWN], target=z0 - 2.0), EqualForce(springs="all")]
    result = optimize(model, goals, parameters=[RestLength(springs="all")], max_iterations=200)
    height = result.goals[0]
    assert height["worst_initial"] == pytest.approx(2.0)
    # the forces cannot all be equal on four corners; the height must not pay for it
    assert height["worst"] < 0.5 * height["worst_initial"], result.goals


def scaled(model, length: float, force: float):
    """The same model in other units: lengths × ``length``, forces × ``force``."""
    return model.replace(
        positions=model.positions * length,
        springs_rest_lengths=model.springs_rest_lengths * length,
        springs_stiffness=model.springs_stiffness * force / length,
        masses=model.masses * force,
        loads=model.loads * force,
    )


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    length=st.sampled_from([1e-3, 0.3, 1.0, 25.0, 1e3]),
    force=st.sampled_from([1e-3, 1.0, 7.0, 1e3]),
)
def test_changing_units_leaves_every_iterate_the_same(length, force):
    base = grid_net(5, 5, 1.0, supports="corners", mass=2.0, stiffness=300.0)
    z0 = float(funicular.solve(base).positions[12, 2])

    def run(model, unit_l, unit_f):
        goals = [
            TargetHeight(particles=[12], target=(z0 - 0.4) * unit_l),
            TargetForce(springs=[0, 1, 2], target=5.0 * unit_f, weight=0.5),
        ]
        return optimize(model, goals, parameters=[RestLength(springs="all")], max_iterations=12)

    ours = run(base, 1.0, 1.0)
    theirs = run(scaled(base, length, force), length, force)
    a, b = np.array(ours.history), np.array(theirs.history)
    assert len(a) == len(b)
    np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-14)
    for g0, g1, unit in zip(ours.goals, theirs.goals, (length, force), strict=True):
        assert g1["worst"] == pytest.approx(g0["worst"] * unit, rel=1e-5, abs=1e-12 * unit)


def test_the_command_and_result_file_give_errors_in_their_unit_and_relative(tmp_path, capsys):
    import json
    import re

    from funicular.cli import main

    out = tmp_path / "r.json"
    code = main(["optimize", "cable-net", "--goals", "cable-net", "--max-iterations", "3",
                 "-o", str(out)])  # fmt: skip
    text = capsys.readouterr().out
    assert code == 1, text  # three iterations do not converge
    lines = json.loads(out.read_text())["optimization"]["goals"]
    assert [g["goal"] for g in lines] == [1, 2]  # numbered from 1, as the page does
    model = funicular.examples.build("cable-net")
    assert lines[0]["scale"] == pytest.approx(force_scale(model))
    assert lines[1]["scale"] == pytest.approx(span(model))
    for g, unit, name in zip(lines, ("kN", "m"), ("mean member force", "span"), strict=True):
        assert g["scale_name"] == name
        assert g["relative_worst"] == pytest.approx(g["worst"] / g["scale"], rel=1e-12)
        shown = re.search(
            rf"^goal {g['goal']} \({g['kind']}, {g['items']} items\): worst error (\S+) {unit} "
            rf"= (\S+) % of the {name} (\S+) {unit} \(was (\S+) {unit}\)",
            text,
            re.M,
        )
        assert shown, text
        assert float(shown.group(1)) == pytest.approx(g["worst"], rel=1e-5)
        assert float(shown.group(2)) == pytest.approx(100 * g["relative_worst"], rel=1e-2)
    assert "iteration limit 3 reached: the loss was still falling by" in text
