"""A model file with values of an unexpected type, or values whose arithmetic overflows,
is refused with a message naming the item: never a traceback, never a silent infinity.

The solver squares lengths and forces (norms, energies): anything beyond
sqrt(largest float) ~ 1.34e154 overflows there, so those are refused up front.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import Model, ModelBuilder
from funicular.cli import main
from funicular.errors import ModelError
from funicular.examples import chain
from funicular.io.model_file import model_document, model_from_document

BASE = model_document(chain(4))
LIMIT = "beyond 1.34e+154 that overflows"


def _doc(path: tuple, value):
    doc = copy.deepcopy(BASE)
    target = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return doc


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (
            ("particles", 1, "fixed"),
            1,
            "particle 1: 'fixed' must be true/false or 3 booleans, got 1",
        ),
        (
            ("particles", 1, "fixed"),
            1.0,
            "particle 1: 'fixed' must be true/false or 3 booleans, got 1.0",
        ),
        (
            ("particles", 1, "fixed"),
            [1.0, 0.0, 0.0],
            "particle 1: 'fixed' must be true/false or 3 booleans, got [1.0, 0.0, 0.0]",
        ),
        (
            ("particles", 1, "fixed"),
            {"x": True},
            "particle 1: 'fixed' must be true/false or 3 booleans, got {'x': True}",
        ),
        (("particles", 1, "mass"), "2", "particle 1: mass must be a number, got '2'"),
        (("particles", 1, "mass"), True, "particle 1: mass must be a number, got True"),
        (
            ("particles", 1, "position"),
            [[0], 0, 0],
            "particle 1: position must be 3 finite numbers, got [[0], 0, 0]",
        ),
        (("springs", 0, "ends"), [0, [1]], "spring 0: end must be an integer index, got [1]"),
        (("springs", 0, "stiffness"), [1e3], "spring 0: stiffness must be a number, got [1000.0]"),
        (("springs", 0, "damping"), {}, "spring 0: damping must be a number, got {}"),
        (("springs", 0, "group"), 7, "spring 0: 'group' must be a string, got 7"),
        (("springs", 0, "behavior"), 1, "spring 0: unknown behavior 1; expected one of "
         "'elastic', 'tension_only', 'compression_only'"),
        (("gravity",), "down", "'gravity' must be 3 finite numbers, got 'down'"),
        (("name",), ["x"], "'name' must be a string, got ['x']"),
        (("loads",), [{"particle": "1", "force": [0, 0, 1]}],
         "load 0: particle must be an integer index, got '1'"),
        (("faces",), [[0, 1, None]], "face 0: index must be an integer index, got None"),
    ],
)  # fmt: skip
def test_a_value_of_the_wrong_type_is_named(path, value, message):
    with pytest.raises(ModelError) as info:
        model_from_document(_doc(path, value))
    assert str(info.value) == message


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (
            ("particles", 1, "mass"),
            1e308,
            f"particle 1: its weight m·|g| overflows (mass 1e+308, |g| 9.81): the solver "
            f"squares it, and {LIMIT}",
        ),
        (
            ("particles", 1, "mass"),
            1e160,
            f"particle 1: its weight m·|g| = 9.81e+160 is too large (mass 1e+160, |g| 9.81): "
            f"the solver squares it, and {LIMIT}",
        ),
        (
            ("gravity",),
            [0, 0, -1e308],
            f"gravity |g| = 1e+308 is too large (g = [0.0, 0.0, -1e+308]): the solver squares "
            f"it, and {LIMIT}",
        ),
        (
            ("particles", 1, "position"),
            [1e308, 0, 0],
            f"the model's extent = 1e+308 is too large (x from 0 to 1e+308): the solver "
            f"squares it, and {LIMIT}",
        ),
        (
            ("springs", 1, "stiffness"),
            1e300,
            f"spring 1: its stiffness = 1e+300 is too large (particles 1 and 2): the solver "
            f"squares it, and {LIMIT}",
        ),
        (
            ("springs", 1, "stiffness"),
            1e154,
            f"spring 1: its force scale k·L = 2.5e+154 is too large (k 1e+154, length 2.5): "
            f"the solver squares it, and {LIMIT}",
        ),
        (
            ("loads",),
            [{"particle": 1, "force": [0, 0, 1e308]}, {"particle": 1, "force": [0, 0, 1e308]}],
            "load 1: the loads on particle 1 add up to more than the float range",
        ),
        (
            ("loads",),
            [{"particle": 1, "force": [1e200, 0, 0]}],
            f"particle 1: its point load = 1e+200 is too large ([1e+200, 0.0, 0.0]): "
            f"the solver squares it, and {LIMIT}",
        ),
    ],
)
def test_what_the_solver_computes_with_must_not_overflow(path, value, message):
    with pytest.raises(ModelError) as info:
        model_from_document(_doc(path, value))
    assert str(info.value) == message


def test_ends_far_apart_are_not_said_to_coincide():
    doc = copy.deepcopy(BASE)
    doc["particles"][0]["position"] = [-1e308, 0.0, 0.0]
    doc["particles"][1]["position"] = [1e308, 0.0, 0.0]
    del doc["springs"][0]["rest_length"]
    with pytest.raises(ModelError) as info:
        model_from_document(doc)
    assert "coincide" not in str(info.value)
    assert str(info.value).startswith("the model's extent overflows (x from -1e+308 to 1e+308)")


def test_the_largest_acceptable_values_still_make_a_model():
    doc = _doc(("particles", 1, "mass"), 1e150)
    assert model_from_document(doc).masses[1] == 1e150


def test_the_builder_api_names_wrong_types_too():
    model = ModelBuilder()
    model.add_particle([0, 0, 0])
    model.add_particle([1, 0, 0])
    with pytest.raises(ModelError, match=r"^spring 0: stiffness must be a number, got 'stiff'$"):
        model.add_spring(0, 1, stiffness="stiff")
    with pytest.raises(ModelError, match=r"^spring 0: 'group' must be a string, got 3$"):
        model.add_spring(0, 1, stiffness=1.0, group=3)
    with pytest.raises(ModelError, match=r"^positions must be an array of numbers, got str 'ab'$"):
        Model(positions="ab")
    with pytest.raises(ModelError, match=r"^add_load: the loads on particle 1 add up to more than"):
        model.add_load(1, [1e308, 0, 0])
        model.add_load(1, [1e308, 0, 0])
    assert model.n_springs == 0


@pytest.mark.parametrize("case", ["mass", "extent", "gravity", "fixed-int"])
def test_the_solve_command_exits_2_naming_the_item(tmp_path, capsys, case):
    mutate = {
        "mass": (("particles", 1, "mass"), 1e308),
        "extent": (("particles", 1, "position"), [1e308, 0, 0]),
        "gravity": (("gravity",), [0, 0, 1e308]),
        "fixed-int": (("particles", 1, "fixed"), 1),
    }[case]
    path = tmp_path / "m.json"
    path.write_text(json.dumps(_doc(*mutate)))
    out = tmp_path / "r.json"
    assert main(["solve", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and str(path) in err
    assert not out.exists()


_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=False),
    st.text(max_size=5),
    st.lists(st.integers(-3, 3), max_size=4),
    st.lists(st.floats(allow_nan=False), min_size=3, max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
_PATHS = [
    ("particles", 1, "fixed"),
    ("particles", 1, "mass"),
    ("particles", 1, "position"),
    ("particles", 1),
    ("springs", 0, "ends"),
    ("springs", 0, "stiffness"),
    ("springs", 0, "rest_length"),
    ("springs", 0, "damping"),
    ("springs", 0, "behavior"),
    ("springs", 0, "group"),
    ("springs", 0, "force_density"),
    ("springs", 0),
    ("gravity",),
    ("units",),
    ("name",),
    ("loads",),
    ("faces",),
    ("particles",),
    ("springs",),
]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(_PATHS), _VALUES)
def test_any_value_anywhere_makes_a_model_or_a_model_error(path, value):
    try:
        model = model_from_document(_doc(path, value))
    except ModelError as exc:
        assert str(exc)
        return
    assert np.isfinite(model.external_forces).all()
    assert np.isfinite(model.springs_k * model.springs_rest_lengths).all()


@pytest.mark.parametrize("suffix", [".json", ".csv", ".gltf", ".py", ".obj", ".dxf"])
def test_a_result_whose_positions_overflow_exports_nothing(tmp_path, capsys, suffix):
    from funicular import solve
    from funicular.io.result import write_result

    model = chain(4)
    write_result(tmp_path / "r.json", model, solve(model))
    doc = json.loads((tmp_path / "r.json").read_text())
    doc["particles"][2]["position"] = [1e200, 0.0, 0.0]
    (tmp_path / "r.json").write_text(json.dumps(doc))
    assert main(["export", str(tmp_path / "r.json"), "-o", str(tmp_path / f"x{suffix}")]) == 2
    assert capsys.readouterr().err == (
        f"funicular: error: {tmp_path / 'r.json'}: result positions: the form's extent = "
        f"1e+200 is too large (x from 0 to 1e+200): the solver squares it, and {LIMIT}\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


@pytest.mark.parametrize(
    "position", [[True, 0.0, 0.0], [[1.0], [2.0], [3.0]], "here", None, [1.0, 2.0]]
)
def test_a_result_position_of_the_wrong_type_is_named(tmp_path, position):
    from funicular import solve
    from funicular.io.result import read_result, write_result

    model = chain(4)
    write_result(tmp_path / "r.json", model, solve(model))
    doc = json.loads((tmp_path / "r.json").read_text())
    doc["particles"][2]["position"] = position
    (tmp_path / "r.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError) as info:
        read_result(tmp_path / "r.json")
    assert str(info.value) == (
        f"{tmp_path / 'r.json'}: result particle 2: position must be 3 finite numbers, "
        f"got {position!r}"
    )
