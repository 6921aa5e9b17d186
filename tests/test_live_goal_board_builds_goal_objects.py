"""The viewer's goal board builds the goal, parameter and constraint objects a Python
user writes, and compiles them into the same design as its goals document."""

import json

import numpy as np

from funicular.design import (
    EqualForce,
    EqualLength,
    ForceConstraint,
    LoadPath,
    RestLength,
    SupportPosition,
    TargetForce,
    TargetHeight,
    TargetLength,
    TargetPosition,
    TargetReaction,
    design_from_dict,
)
from funicular.examples.nets import grid_net
from funicular.live.goals import GoalBoard


def test_every_board_goal_is_an_object_and_compiles_as_its_document():
    model = grid_net(6, 6, supports="corners", stiffness=1e3)
    x = model.positions
    b = GoalBoard()
    b.set_parameter(model, "rest_length", "all", low=0.1, high=3.0)
    b.set_parameter(model, "support", "all", low=-2.0, high=2.0, axes="z")
    b.target_height(model, x, [14], -2.0)
    b.pin(model, x, [20])
    b.target_force(model, [0, 1], 5.0)
    b.target_length(model, [2], 1.2)
    b.equal_forces(model, [3, 4, 5])
    b.equal_lengths(model, x, [6, 7])
    b.reaction(model, [0], 25.0, axes="z")
    b.minimise_load_path(model, 1e-4)
    b.set_tension_only(True)
    b.reweight(b.goals[2].id, 3.0)
    kinds = [type(row.goal) for row in b.goals]
    assert kinds == [TargetHeight, TargetPosition, TargetForce, TargetLength, EqualForce,
                     EqualLength, TargetReaction, LoadPath]  # fmt: skip
    assert b.goals[2].goal.weight == 3.0 and b.goals[2].entry["weight"] == 3.0
    assert all(row.entry == row.goal.entry() for row in b.goals)
    design = b.design(model)
    assert [type(p) for p in design.parameters.entries] == [RestLength, SupportPosition]
    assert [type(c) for c in design.constraints] == [ForceConstraint]
    read = design_from_dict(json.loads(json.dumps(b.document())), model)
    for a, r in zip(design.goals, read.goals, strict=True):
        assert a.kind == r.kind and a.label == r.label and a.weight == r.weight
        assert np.array_equal(a.index, r.index)
        assert np.array_equal(getattr(a, "target", 0), getattr(r, "target", 0))
    assert np.array_equal(design.parameters.lower, read.parameters.lower)
    assert design.document == b.document()
    loaded = GoalBoard()
    loaded.load(b.document(), model)
    assert [type(row.goal) for row in loaded.goals][1:] == kinds[1:]
    assert type(loaded.goals[0].goal) is TargetPosition  # a file's position goal along z
    assert loaded.document() == b.document()
