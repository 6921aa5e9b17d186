"""A tension-only constraint on a net that starts with compressed members ends with none."""

import numpy as np
import pytest

from funicular import solve
from funicular.design.optimize import optimize
from funicular.examples import grid


@pytest.mark.parametrize("method", ["SLSQP", "trust-constr"])
def test_no_member_is_left_in_compression(method):
    model = grid(6, inset=0, stiffness=60.0)
    # long members are pushed into compression as the net hangs; the goal asks for a deeper
    # sag, which compressed members would also give
    rest = model.springs_rest_lengths.copy()
    rest[::3] *= 1.6
    model = model.replace(springs_rest_lengths=rest)
    before = solve(model)
    assert (before.forces < 0).sum() >= 3
    free = np.flatnonzero(~model.fixed.any(axis=1))
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "rest_length", "springs": "all", "min": 0.2, "max": 3.0}],
        "goals": [
            {
                "kind": "position",
                "particles": free.tolist(),
                "axes": "z",
                "target": (before.positions[free, 2] - 0.5).tolist(),
            }
        ],  # fmt: skip
        "constraints": [{"kind": "force", "springs": "all", "min": 0.0}],
        "optimizer": {"method": method, "max_iterations": 150},
    }
    result = optimize(model, goals)
    forces = result.equilibrium.forces
    assert forces.min() >= -1e-6 * np.abs(forces).max(), forces.min()
    (report,) = result.constraints
    assert report["met"] and report["kind"] == "force", report
    assert report["violation"] <= 1e-6 * np.abs(forces).max()


def test_a_bounds_only_optimiser_refuses_constraints():
    from funicular.errors import ModelError

    model = grid(4, inset=0)
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "rest_length", "springs": "all"}],
        "goals": [{"kind": "load_path"}],
        "constraints": [{"kind": "force", "springs": "all", "min": 0.0}],
    }
    with pytest.raises(ModelError, match="constraints need a constrained optimiser"):
        optimize(model, goals, method="l-bfgs-b")


def test_position_and_length_bounds_hold_at_the_answer():
    """A chain asked for a deep sag may not hang below z = -1.5 nor stretch a link past 1.3."""
    from funicular.examples import chain

    model = chain(10, rest_length=1.0, stiffness=300.0, planar=True)
    free = np.flatnonzero(~model.fixed.all(axis=1))
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "rest_length", "springs": "all", "min": 0.5, "max": 2.0}],
        "goals": [{"kind": "position", "particles": free.tolist(), "axes": "z", "target": -3.0}],
        "constraints": [
            {"kind": "position", "particles": "free", "axes": "z", "min": -1.5},
            {"kind": "length", "springs": "all", "max": 1.3},
        ],
    }
    result = optimize(model, goals)
    x, lengths = result.equilibrium.positions, result.equilibrium.lengths
    assert x[free, 2].min() >= -1.5 - 1e-6 and lengths.max() <= 1.3 + 1e-6
    assert x[free, 2].min() < -1.5 + 1e-3  # the bound is active: the goal pulls against it
    assert [c["met"] for c in result.constraints] == [True, True]
    worst = result.constraints[0]
    assert worst["kind"] == "position" and abs(worst["worst_value"] + 1.5) < 1e-3
