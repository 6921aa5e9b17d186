"""A bad goals file is refused with a message naming the item — never a traceback."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from funicular.design import design_from_dict, read_goals
from funicular.errors import ModelError
from funicular.examples import build, cable_net, grid


@pytest.fixture(scope="module")
def net():
    model = grid(4, inset=0)
    groups = model.springs_groups.copy()
    groups[:6] = "ribs"
    return model.replace(springs_groups=groups)


def doc(parameters=None, goals=None, constraints=None, **extra):
    out = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": parameters or [{"kind": "rest_length", "springs": "all"}],
        "goals": goals or [{"kind": "load_path"}],
    }
    if constraints is not None:
        out["constraints"] = constraints
    out.update(extra)
    return out


@pytest.mark.parametrize(
    "document, message",
    [
        (doc(parameters=[{"kind": "rest_lenght", "springs": "all"}]),
         "parameter 1: unknown kind 'rest_lenght'; expected one of 'rest_length', "
         "'force_density', 'stiffness', 'support', 'load'"),
        (doc(goals=[{"kind": "load_path"}, {"kind": "height"}]),
         "goal 2: unknown kind 'height'; expected one of 'position', 'force', 'length', "
         "'equal_force', 'equal_length', 'reaction', 'load_path'"),
        (doc(constraints=[{"kind": "stress", "min": 0}]),
         "constraint 1: unknown kind 'stress'; expected one of 'force', 'length', 'position'"),
        (doc(goals=[{"kind": "force", "springs": [7, 24], "target": 1.0}]),
         r"goal 1 \(force\): spring 24 is out of range \(the model has 24 springs\)"),
        (doc(goals=[{"kind": "position", "particles": [4, 5], "target": [[1, 2, 3]]}]),
         r"goal 1 \(position\): target must be a number or have shape \(2, 3\), got \(1, 3\)"),
        (doc(goals=[{"kind": "position", "particles": [5], "axes": "z", "target": [1, 2]}]),
         r"goal 1 \(position\): target must be a number or have shape \(1, 1\) or \(1,\), "
         r"got \(2,\)"),
        (doc(parameters=[{"kind": "rest_length", "springs": "all", "min": 2.0, "max": 1.0}]),
         r"parameter 1 \(rest_length\): min 2 > max 1"),
        (doc(parameters=[{"kind": "force_density", "springs": [0, 1]}]),
         r"parameter 1 \(force_density\): spring 0 is not a force-density spring"),
        (doc(parameters=[{"kind": "support", "particles": [5], "axes": "z"}]),
         r"parameter 1 \(support\): particle 5 is not restrained along z"),
        (doc(goals=[{"kind": "reaction", "particles": [5], "target": 1.0}]),
         r"goal 1 \(reaction\): particle 5 is not restrained along x, so it has no reaction"),
        (doc(parameters=[{"kind": "stiffness", "group": "cables"}]),
         r"parameter 1 \(stiffness\): no spring is in group 'cables'"),
        (doc(parameters=[{"kind": "rest_length", "springs": [1, 1]}]),
         r"parameter 1 \(rest_length\): spring 1 is listed twice"),
        (doc(parameters=[{"kind": "rest_length", "springs": [1, 2]},
                         {"kind": "rest_length", "springs": [2]}]),
         r"parameter 2 \(rest_length\): spring 2 is already a parameter of parameter 1"),
        (doc(goals=[{"kind": "force", "springs": "all", "target": 1.0, "wieght": 2}]),
         r"goal 1 \(force\): unknown key 'wieght'"),
        (doc(goals=[{"kind": "force", "springs": "all"}]), r"goal 1 \(force\): missing 'target'"),
        (doc(goals=[{"kind": "length", "target": 1.0, "weight": -1}]),
         r"goal 1 \(length\): 'weight' must be a finite number >= 0, got -1"),
        (doc(constraints=[{"kind": "force", "springs": "all"}]),
         r"constraint 1 \(force\): give 'min', 'max' or both"),
        (doc(goals=[{"kind": "position", "particles": [5], "target": "../secret.json"}]),
         r"goal 1 \(position\): target '../secret.json' names a file"),
        (doc(optimizer={"method": "newton"}),
         "'optimizer': 'method': unknown optimiser 'newton'; expected one of 'L-BFGS-B', "
         "'SLSQP', 'trust-constr', 'least-squares'"),
        (doc(optimizer={"max_iterations": 0}),
         "'optimizer': 'max_iterations' must be >= 1, got 0"),
        ({**doc(), "version": 2}, "unsupported goals file version 2"),
        ({**doc(), "format": "funicular-model"}, "'format' must be 'funicular-goals'"),
        ({**doc(), "goals": []}, "'goals' is empty"),
    ],
)  # fmt: skip
def test_message_names_the_item(net, document, message):
    with pytest.raises(ModelError, match=message):
        design_from_dict(document, net)


def test_an_elastic_parameter_on_force_density_springs():
    with pytest.raises(
        ModelError, match=r"parameter 1 \(rest_length\): spring 0 is a force-density spring"
    ):
        design_from_dict(doc(), cable_net(4))


def test_target_files_are_read_beside_the_goals_file_only(tmp_path, net):
    (tmp_path / "heights.json").write_text(json.dumps([-1.0, -2.0]))
    path = tmp_path / "goals.json"
    goals = [{"kind": "position", "particles": [5, 6], "axes": "z", "target": "heights.json"}]
    path.write_text(json.dumps(doc(goals=goals)))
    design = read_goals(path, net)
    assert np.array_equal(design.goals[0].target, [[-1.0], [-2.0]])
    goals[0]["target"] = "/etc/passwd"
    path.write_text(json.dumps(doc(goals=goals)))
    with pytest.raises(ModelError, match=r"must be a relative name inside the goals file's"):
        read_goals(path, net)


def test_the_issue_example_reads(tmp_path):
    """The goals file of the contract, on a model that can take every kind in it."""
    model = build("grid-25", n=14, inset=0)
    groups = model.springs_groups.copy()
    groups[40:60] = "ribs"
    model = model.replace(springs_groups=groups)
    n = model.n_particles
    q_model = model.copy()
    del q_model
    (tmp_path / "targets.json").write_text(json.dumps([-1.0] * int((~model.fixed.any(1)).sum())))
    document = {
        "format": "funicular-goals", "version": 1,
        "parameters": [
            {"kind": "rest_length", "springs": list(range(0, 40)), "min": 0.5, "max": 2.0},
            {"kind": "stiffness", "group": "ribs", "min": 1e3, "max": 1e5, "shared": True},
            {"kind": "support", "particles": [0, 13], "axes": "z", "min": -1.0, "max": 1.0},
            {"kind": "load", "particles": "free", "axes": "z", "min": -5.0, "max": 0.0}],
        "goals": [
            {"kind": "position", "particles": [4, 5], "target": [[1, 2, -3], [2, 2, -3.5]],
             "weight": 1.0},
            {"kind": "position", "particles": "free", "axes": "z", "target": "targets.json"},
            {"kind": "force", "springs": [7, 8], "target": 20.0},
            {"kind": "length", "springs": "all", "target": 1.0, "weight": 0.1},
            {"kind": "equal_force", "springs": {"group": "ribs"}},
            {"kind": "reaction", "particles": [0], "axes": "z", "target": [100.0]},
            {"kind": "load_path", "weight": 1e-3}],
        "constraints": [
            {"kind": "force", "springs": "all", "min": 0.0},
            {"kind": "position", "particles": "free", "axes": "z", "max": 0.0}],
        "optimizer": {"method": "L-BFGS-B", "max_iterations": 1000, "tolerance": 1e-12},
    }  # fmt: skip
    path = tmp_path / "goals.json"
    path.write_text(json.dumps(document))
    design = read_goals(path, model)
    assert [g.kind for g in design.goals][-1] == "load_path"
    assert design.parameters.size == 40 + 1 + 2 + int((~model.fixed.any(1)).sum())
    assert n == 196


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 30) | st.floats(allow_nan=False, width=32)
    | st.sampled_from(["all", "free", "z", "xy", "force", "position", "rest_length",
                       "load_path", "ribs", "L-BFGS-B", "targets.json"]),
    lambda children: st.lists(children, max_size=4)
    | st.dictionaries(
        st.sampled_from(["kind", "springs", "particles", "axes", "target", "weight", "min",
                         "max", "shared", "group", "method", "max_iterations", "tolerance"]),
        children, max_size=5),
    max_leaves=12,
)  # fmt: skip


selections = st.one_of(
    st.sampled_from(["all", "free", {"group": "ribs"}, {"group": 3}, "some"]),
    st.lists(st.integers(-2, 30), max_size=4),
    json_values,
)
entries = st.fixed_dictionaries(
    {"kind": st.sampled_from(["rest_length", "force_density", "stiffness", "support", "load",
                              "position", "force", "length", "equal_force", "equal_length",
                              "reaction", "load_path", "height"])},
    optional={"springs": selections, "particles": selections, "group": json_values,
              "axes": st.sampled_from(["z", "xy", "xyz", "w", "", "zz"]) | json_values,
              "target": json_values | st.lists(st.lists(st.floats(-3, 3), max_size=3),
                                               max_size=3),
              "min": json_values, "max": json_values, "shared": json_values,
              "weight": json_values},
)  # fmt: skip


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    parameters=st.lists(entries | json_values, max_size=3),
    goals=st.lists(entries | json_values, max_size=3),
    constraints=st.lists(entries | json_values, max_size=2),
    optimizer=json_values,
)
def test_fuzzed_documents_give_a_model_error_or_a_design(net, parameters, goals, constraints,
                                                         optimizer):  # fmt: skip
    document = {"format": "funicular-goals", "version": 1, "parameters": parameters,
                "goals": goals, "constraints": constraints, "optimizer": optimizer}  # fmt: skip
    try:
        design_from_dict(document, net)
    except ModelError as exc:
        assert str(exc) and "Traceback" not in str(exc)
