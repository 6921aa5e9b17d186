"""Goals, parameters and constraints built in Python optimise exactly as the goals file.

``optimize(model, [TargetHeight(...), ...], parameters=[...])`` binds each object with
its place in its list, as the goals file's reader does with each entry: the same
index and target arrays, so the same iterates to the last bit, for every kind and
method. Bad objects are refused with a message naming them.
"""

import numpy as np
import pytest

from funicular import solve
from funicular.design import (
    EqualForce,
    EqualLength,
    ForceConstraint,
    ForceDensity,
    LengthConstraint,
    Load,
    LoadPath,
    PositionConstraint,
    RestLength,
    Stiffness,
    SupportPosition,
    TargetForce,
    TargetHeight,
    TargetLength,
    TargetPosition,
    TargetReaction,
    design_from_dict,
    loss_and_gradient,
    optimize,
)
from funicular.design.goals_file import shipped_goals_path
from funicular.errors import ModelError
from funicular.examples import build, grid


def document(objects, parameters, constraints=()):
    doc = {"format": "funicular-goals", "version": 1,
           "parameters": [p.entry() for p in parameters],
           "goals": [g.entry() for g in objects]}  # fmt: skip
    if constraints:
        doc["constraints"] = [c.entry() for c in constraints]
    return doc


def same_run(a, b):
    assert a.iterations == b.iterations and a.evaluations == b.evaluations
    assert np.array_equal(a.history, b.history)  # to the last bit
    assert np.array_equal(a.parameters, b.parameters)
    assert np.array_equal(a.equilibrium.positions, b.equilibrium.positions)
    assert a.goals == b.goals and a.constraints == b.constraints
    assert a.parameter_table == b.parameter_table and a.reason == b.reason


@pytest.fixture(scope="module")
def net():
    return build("cable-net", n=5)


@pytest.fixture(scope="module")
def elastic():
    return grid(6, supports=((1, 1), (1, 5), (5, 1), (5, 5)))


NET_GOALS = [
    TargetForce(springs={"group": "boundary"}, target=20.0),
    TargetLength(springs=[0, 1, 2], target=1.0, weight=0.5),
    EqualForce(springs=[3, 4, 5]),
    EqualLength(springs=np.array([6, 7, 8]), weight=2.0),
    TargetHeight(particles=[12], target=-1.0),
    TargetPosition(particles=[13, 14], target=[[0.1, 0.2, -0.5], [0.3, 0.1, -0.4]], weight=0.1),
    TargetReaction(axes="z", target=2.0, weight=0.01),
]


@pytest.mark.parametrize("method", ["L-BFGS-B", "least-squares", "trust-constr"])
def test_every_goal_kind_on_a_force_density_net(net, method):
    parameters = [ForceDensity(springs="all", min=0.1)]
    a = optimize(net, NET_GOALS, parameters=parameters, method=method, max_iterations=12)
    b = optimize(net, document(NET_GOALS, parameters), method=method, max_iterations=12)
    same_run(a, b)
    assert a.iterations == 12 or a.converged


def test_load_path_shared_entries_and_loads(net):
    goals = [*NET_GOALS[:3], LoadPath(weight=1e-3)]
    inner = np.flatnonzero(net.springs_groups != "boundary")
    parameters = [ForceDensity(group="boundary", shared=True, min=0.1),
                  ForceDensity(springs=inner, min=0.1, max=50.0),
                  Load(particles="free", axes="z", min=-5.0, max=0.0)]  # fmt: skip
    same_run(optimize(net, goals, parameters=parameters, max_iterations=15),
             optimize(net, document(goals, parameters), max_iterations=15))  # fmt: skip


def test_elastic_values_supports_and_constraints(elastic):
    supports = np.flatnonzero(elastic.fixed.all(axis=1)).tolist()
    free = np.flatnonzero(~elastic.fixed.all(axis=1)).tolist()
    goals = [
        TargetHeight(particles=free[:3], target=-0.5),
        TargetForce(springs=[0, 1], target=5.0, weight=0.1),
        EqualLength(springs=[2, 3, 4]),
        TargetReaction(particles=supports[:2], axes="z", target=3.0, weight=0.01),
    ]
    parameters = [
        RestLength(springs=list(range(30)), min=0.2, max=3.0),
        Stiffness(springs=list(range(30, 60))),
        SupportPosition(particles=supports, axes="z", min=-1.0, max=1.0),
    ]
    constraints = [ForceConstraint(springs="all", min=0.0),
                   LengthConstraint(springs=[0, 1], max=3.0),
                   PositionConstraint(particles="free", axes="z", min=-10.0, max=0.0)]  # fmt: skip
    a = optimize(elastic, goals, parameters=parameters, constraints=constraints,
                 max_iterations=10)  # fmt: skip
    b = optimize(elastic, document(goals, parameters, constraints), max_iterations=10)
    assert a.method == "SLSQP"  # the default with constraints
    same_run(a, b)
    doc = document(goals, parameters)
    la, ga = loss_and_gradient(elastic, goals, parameters=parameters)
    lb, gb = loss_and_gradient(elastic, doc)
    assert la == lb and np.array_equal(ga, gb)


def test_shape_matching_takes_the_same_target_start(elastic):
    free = np.flatnonzero(~elastic.fixed.all(axis=1))
    shorter = elastic.replace(springs_rest_lengths=0.9 * elastic.springs_rest_lengths)
    target = solve(shorter).positions[free]  # a reachable form
    goals = [TargetPosition(particles=free, target=target)]
    parameters = [RestLength(min=0.05)]
    a = optimize(elastic, goals, parameters=parameters, max_iterations=20)
    b = optimize(elastic, document(goals, parameters), max_iterations=20)
    same_run(a, b)
    assert a.report.start == "target form"


def test_cathedral_crowns_from_goal_objects_match_the_shipped_file():
    """The crown heights of the shipped goals file, written as goal objects."""
    model = build("cathedral")
    crowns = TargetHeight(particles=[9, 26, 43, 60, 77], target=[-3.0, -3.75, -4.5, -3.75, -3.0])
    arches = [RestLength(group=f"arch {i}", shared=True, min=0.3, max=1.5) for i in range(5)]
    a = optimize(model, [crowns], parameters=arches, method="L-BFGS-B", max_iterations=200,
                 tolerance=1e-14)  # fmt: skip
    same_run(a, optimize(model, shipped_goals_path("cathedral-crowns")))
    assert a.converged, a.reason
    np.testing.assert_allclose(a.equilibrium.positions[crowns.particles, 2], crowns.target,
                               atol=1e-8)  # fmt: skip


def test_an_object_binds_to_the_arrays_its_entry_reads(net):
    goal = TargetHeight(particles=[12, 13], target=[-1.0, -2.0], weight=3.0)
    assert goal.entry() == {"kind": "position", "particles": [12, 13], "axes": "z",
                            "target": [-1.0, -2.0], "weight": 3.0}  # fmt: skip
    bound = goal.bind(net, 4)
    read = design_from_dict(document([goal], [ForceDensity()]), net).goals[0]
    assert bound.label == "goal 4 (position)" and read.label == "goal 1 (position)"
    for a, b in ((bound.index, read.index), (bound.axis_index, read.axis_index),
                 (bound.target, read.target)):  # fmt: skip
        assert np.array_equal(a, b)
    assert np.array_equal(bound.target, [[-1.0], [-2.0]]) and bound.axis_index.tolist() == [2]
    assert goal.target == [-1.0, -2.0]  # the object itself is left as it was built


@pytest.mark.parametrize(
    "goals, parameters, message",
    [
        ([TargetForce(springs=[999], target=1.0)], [ForceDensity()],
         r"^goal 1 \(force\): spring 999 is out of range \(the model has \d+ springs\)$"),
        ([LoadPath(), "force"], [ForceDensity()],
         r"^goal 2: expected a goal object or entry, got str$"),
        ([LoadPath()], None,
         r"^parameters: a list of goals needs parameters=\[\.\.\.\] beside it"),
        ([LoadPath()], [], r"^'parameters' is empty: name at least one value"),
        ([], [ForceDensity()], r"^'goals' is empty: state at least one goal$"),
        ([LoadPath()], [ForceDensity(springs=[1, 2]), ForceDensity(springs=[2])],
         r"^parameter 2 \(force_density\): spring 2 is already a parameter of parameter 1$"),
        ([LoadPath()], [RestLength()],
         r"^parameter 1 \(rest_length\): spring 0 is a force-density spring"),
        ([TargetLength(target=-1.0)], [ForceDensity()],
         r"^goal 1 \(length\): a target length must be >= 0$"),
        ([EqualForce(springs=[3])], [ForceDensity()],
         r"^goal 1 \(equal_force\): equal forces need two or more springs$"),
        ([TargetForce(target=1.0, weight=-2.0)], [ForceDensity()],
         r"^goal 1 \(force\): 'weight' must be a finite number >= 0, got -2.0$"),
        ([TargetForce(target="forces.json")], [ForceDensity()],
         r"^goal 1 \(force\): target 'forces.json' names a file, which only a goals file"),
        ([LoadPath()], [ForceDensity(shared="yes")],
         r"^parameter 1 \(force_density\): 'shared' must be true or false, got 'yes'$"),
        ([LoadPath()], ForceDensity(), r"^'parameters' must be a list, got ForceDensity$"),
    ],
)  # fmt: skip
def test_bad_objects_are_refused_by_name(net, goals, parameters, message):
    with pytest.raises(ModelError, match=message):
        optimize(net, goals, parameters=parameters)


def test_constraints_need_a_list_of_goals_and_an_unbound_goal_says_so(net):
    with pytest.raises(ModelError, match="^parameters and constraints go with a list of goal"):
        optimize(net, shipped_goals_path("cable-net"), parameters=[ForceDensity()])
    with pytest.raises(ModelError, match=r"^TargetForce: bind the goal to a model first"):
        TargetForce(target=1.0).index  # noqa: B018
    with pytest.raises(ModelError, match=r"^ForceConstraint: bind the constraint to a model"):
        ForceConstraint(min=0.0).index  # noqa: B018


def test_the_classes_are_top_level_names():
    import funicular
    import funicular.design as design

    for name in ("TargetHeight", "TargetForce", "EqualForce", "LoadPath", "RestLength",
                 "ForceDensity", "SupportPosition", "Load", "ForceConstraint"):  # fmt: skip
        assert getattr(funicular, name) is getattr(design, name)
        assert name in funicular.__all__ and name in design.__all__
