"""Bad model files give one clear error naming the item; the CLI exits 2 and writes nothing."""

import json
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import ModelError
from funicular.io.model_file import model_document, model_from_document, read_model, write_model

GOOD = {
    "format": "funicular-model",
    "version": 1,
    "name": "two springs",
    "units": {"length": "m", "force": "kN", "mass": "t"},
    "gravity": [0, 0, -9.81],
    "particles": [
        {"position": [0, 0, 0], "mass": 1.0, "fixed": True},
        {"position": [1, 0, 0], "fixed": [False, True, False]},
        {"position": [2, 0, 0], "fixed": True},
    ],
    "springs": [
        {
            "ends": [0, 1],
            "stiffness": 1000.0,
            "rest_length": 1.0,
            "damping": 0.0,
            "behavior": "elastic",
        },
        {"ends": [1, 2], "EA": 5000.0},
    ],
    "loads": [{"particle": 1, "force": [0, 0, -5.0]}],
}


def variant(path, value):
    doc = json.loads(json.dumps(GOOD))
    target = doc
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return doc


def test_the_documented_example_loads_with_its_defaults():
    m = model_from_document(GOOD)
    assert m.n_particles == 3 and m.n_springs == 2
    assert m.masses.tolist() == [1.0, 1.0, 1.0]
    assert m.fixed.tolist() == [[True] * 3, [False, True, False], [True] * 3]
    assert m.springs_k.tolist() == [1000.0, 5000.0]  # EA / rest length (= initial distance 1)
    assert m.springs_behavior.tolist() == [0, 0]
    assert m.loads[1].tolist() == [0, 0, -5.0]


def test_a_model_survives_a_round_trip_through_its_file(tmp_path):
    m = model_from_document(GOOD)
    write_model(tmp_path / "m.json", m)
    again = read_model(tmp_path / "m.json")
    assert model_document(again) == model_document(m)


CASES = [
    (("format",), "x", "'format' must be 'funicular-model', got 'x'"),
    (("version",), 2, "unsupported model file version 2; this funicular reads version 1"),
    (("particles", 1, "position"), KeyError, "particle 1: missing 'position'"),
    (
        ("particles", 1, "position"),
        [0, "a", 0],
        "particle 1: position must be 3 finite numbers, got [0, 'a', 0]",
    ),
    (
        ("particles", 0, "position"),
        [0, 0],
        "particle 0: position must be 3 finite numbers, got [0, 0]",
    ),
    (("particles", 0, "mass"), -1.0, "particle 0: mass must be a finite number >= 0, got -1.0"),
    (("particles", 0, "fixed"), "yes", "particle 0: unknown axis 'e' in 'yes'; use x, y and z"),
    (("springs", 1, "ends"), [1, 7], "spring 1: end 7 is out of range (the model has 3 particles)"),
    (("springs", 1, "ends"), [2, 2], "spring 1 joins particle 2 to itself"),
    (("springs", 1, "ends"), [1, 0], "spring 1 duplicates spring 0: both join particles 0 and 1"),
    (("springs", 0, "stiffness"), 0.0, "spring 0: stiffness must be finite and > 0, got 0.0"),
    (("springs", 1, "EA"), -5.0, "spring 1: EA must be finite and > 0, got -5.0"),
    (("springs", 0, "rest_length"), -1.0, "spring 0: rest length must be finite and > 0, got -1.0"),
    (("springs", 0, "rest_length"), 0, "spring 0: rest length must be finite and > 0, got 0.0"),
    (
        ("springs", 1, "stiffness"),
        3.0,
        "spring 1: give exactly one of 'stiffness' and 'EA', got both",
    ),
    (
        ("springs", 0, "stiffness"),
        KeyError,
        "spring 0: give exactly one of 'stiffness' and 'EA', got neither",
    ),
    (
        ("springs", 0, "behavior"),
        "rope",
        "spring 0: unknown behavior 'rope'; expected one of "
        "'elastic', 'tension_only', 'compression_only'",
    ),
    (("loads", 0, "particle"), 5, "load 0: particle 5 does not exist (the model has 3 particles)"),
    (("springs", 0, "damping"), -2.0, "spring 0: damping must be finite and >= 0, got -2.0"),
]


@pytest.mark.parametrize("path, value, message", CASES)
def test_bad_items_are_named_exactly(path, value, message):
    with pytest.raises(ModelError) as info:
        model_from_document(variant(path, value))
    assert str(info.value) == message


def test_coincident_ends_without_rest_length_say_so():
    doc = variant(("particles", 2, "position"), [1, 0, 0])
    with pytest.raises(
        ModelError,
        match=r"spring 1: rest length must be finite and > 0, got 0.0 \(its ends coincide",
    ):
        model_from_document(doc)


@pytest.mark.parametrize(
    "text, message",
    [
        ("{", "is not valid JSON: line 1 column 2"),
        (
            '{"format": "funicular-model", "version": 1, "particles": [{"position": [NaN, 0, 0]}]}',
            "NaN is not a number",
        ),
        ("[]", "a model file must hold a JSON object, got list"),
    ],
)
def test_unreadable_files_are_model_errors(tmp_path, text, message):
    path = tmp_path / "m.json"
    path.write_text(text)
    with pytest.raises(ModelError, match=message):
        read_model(path)


def test_a_missing_file_is_a_model_error(tmp_path):
    with pytest.raises(ModelError, match="cannot read model file .*No such file or directory"):
        read_model(tmp_path / "nope.json")


def test_cli_exits_2_and_writes_nothing_on_bad_input(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(variant(("springs", 1, "ends"), [2, 2])))
    out = tmp_path / "result.json"
    proc = subprocess.run(
        [sys.executable, "-m", "funicular", "solve", str(bad), "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "spring 1 joins particle 2 to itself" in proc.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [bad]


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=20,
)


def mutate(doc, data):
    doc = json.loads(json.dumps(doc))
    for _ in range(data.draw(st.integers(1, 4))):
        target = doc
        path = []
        while isinstance(target, (dict, list)) and target and data.draw(st.booleans()):
            key = data.draw(
                st.sampled_from(
                    sorted(target) if isinstance(target, dict) else list(range(len(target)))
                )
            )
            path.append(key)
            if isinstance(target[key], (dict, list)):
                target = target[key]
            else:
                break
        if isinstance(target, dict):
            key = data.draw(st.sampled_from(sorted(target) + ["extra", "mass", "ends", "EA"]))
            target[key] = data.draw(json_values)
        elif isinstance(target, list) and target:
            target[data.draw(st.integers(0, len(target) - 1))] = data.draw(json_values)
    return doc


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_the_loader_only_ever_raises_model_error(data):
    doc = mutate(GOOD, data)
    try:
        model_from_document(doc)
    except ModelError:
        pass


@settings(max_examples=100, deadline=None)
@given(json_values)
def test_arbitrary_json_is_rejected_with_model_error(value):
    try:
        model_from_document(value)
    except ModelError:
        pass
