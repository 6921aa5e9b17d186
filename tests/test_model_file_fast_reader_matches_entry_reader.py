"""Model files read at once give what the entry-by-entry reader gives, errors included.

The reader takes the particles, springs and faces of a file in one pass when every entry
is of the plain kind the writer makes, and falls back to the entry-by-entry reader
otherwise. Fuzzed documents (numbers, integers, booleans, strings, None, huge
integers, short lists, missing keys) must come out the same both ways: the same
arrays, or the same error message naming the same entry.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.errors import ModelError
from funicular.examples import grid
from funicular.io import atomic, model_file
from funicular.io.model_file import model_document, model_from_document, write_model
from funicular.model import SPRING_ARRAYS

# every per-particle array, and every per-spring one but the groups (compared as lists)
ARRAYS = ("positions", "masses", "fixed", "loads") + SPRING_ARRAYS[:-1]

ODD = [True, False, None, "1", 10**400, -(10**400), [], {}, [1.0, 2.0], 1.5, -1, 0, "x"]
number = st.one_of(st.floats(-1e6, 1e6, allow_nan=False), st.integers(-1000, 1000))
BEHAVIOR = st.sampled_from(["elastic", "tension_only", "compression_only"])


@st.composite
def documents(draw):
    """A plain document the writer could have made, then (mostly) one odd item in it."""
    n = draw(st.integers(1, 5))
    particles = []
    for _ in range(n):
        p = {"position": draw(st.lists(number, min_size=3, max_size=3))}
        if draw(st.booleans()):
            p["mass"] = draw(st.floats(0, 10))
        if draw(st.booleans()):
            p["fixed"] = draw(
                st.one_of(st.booleans(), st.lists(st.booleans(), min_size=3, max_size=3))
            )
        particles.append(p)
    springs = []
    for _ in range(draw(st.integers(1, 5))):
        s = {"ends": draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=2))}
        s[draw(st.sampled_from(["stiffness", "EA"]))] = draw(st.floats(1, 1e4))
        for key, choice in (
            ("rest_length", st.one_of(st.floats(0.1, 5), st.none())),
            ("damping", st.floats(0, 3)),
            ("behavior", BEHAVIOR),
            ("group", st.text(max_size=3)),
        ):
            if draw(st.booleans()):
                s[key] = draw(choice)
        springs.append(s)
    faces = draw(st.lists(st.lists(st.integers(0, n - 1), min_size=3, max_size=4), max_size=3))
    doc = {
        "format": "funicular-model",
        "version": 1,
        "particles": particles,
        "springs": springs,
        "faces": faces,
    }
    if draw(st.integers(0, 3)):  # one odd item: a value, a key taken away or added
        part = draw(st.sampled_from(["particles", "springs", "faces"]))
        items = doc[part]
        if items:
            i = draw(st.integers(0, len(items) - 1))
            odd = draw(st.sampled_from(ODD))
            if part == "faces" or not isinstance(items[i], dict) or draw(st.integers(0, 9)) == 0:
                if part == "faces" and items[i] and draw(st.booleans()):
                    items[i][draw(st.integers(0, len(items[i]) - 1))] = odd
                else:
                    items[i] = odd
            else:
                keys = (
                    ["position", "mass", "fixed"]
                    if part == "particles"
                    else [
                        "ends",
                        "stiffness",
                        "EA",
                        "force_density",
                        "rest_length",
                        "damping",
                        "behavior",
                        "group",
                    ]
                )
                key = draw(st.sampled_from(keys))
                action = draw(st.sampled_from(["set", "set", "drop", "inside"]))
                if action == "drop":
                    items[i].pop(key, None)
                elif action == "inside" and isinstance(items[i].get(key), list):
                    inner = items[i][key]
                    inner[draw(st.integers(0, len(inner) - 1))] = odd
                else:
                    items[i][key] = odd
    return doc


def read(doc):
    try:
        m = model_from_document(doc)
    except ModelError as exc:
        return ("error", str(exc))
    return ("model", m)


def same(a, b) -> None:
    assert a[0] == b[0], (a, b)
    if a[0] == "error":
        assert a[1] == b[1]
        return
    for name in ARRAYS:
        x, y = getattr(a[1], name), getattr(b[1], name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name)
    assert list(a[1].springs_groups) == list(b[1].springs_groups)
    assert a[1].faces == b[1].faces


def read_both_ways(doc) -> None:
    """Read ``doc`` with the one-pass readers and entry by entry: the same either way."""
    fast = read(doc)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(model_file, "_particles_fast", lambda particles: None)
        patch.setattr(model_file, "_springs_fast", lambda springs, n: None)
        patch.setattr(model_file, "_faces_fast", lambda faces: None)
        slow = read(json.loads(json.dumps(doc)))
    same(fast, slow)


@settings(max_examples=300, deadline=None)
@given(documents())
def test_fuzzed_documents_read_the_same_both_ways(doc) -> None:
    read_both_ways(doc)


def plain() -> dict:
    return {
        "format": "funicular-model",
        "version": 1,
        "particles": [
            {"position": [0.0, 0.0, 0.0], "mass": 1.0, "fixed": True},
            {"position": [1.0, 0.0, 0.0], "mass": 1.0, "fixed": [False, False, True]},
            {"position": [1.0, 1.0, 0.0]},
        ],
        "springs": [
            {"ends": [0, 1], "stiffness": 10.0, "rest_length": 1.0, "behavior": "elastic"},
            {"ends": [1, 2], "EA": 5.0, "damping": 0.5, "group": "g"},
        ],
        "faces": [[0, 1, 2]],
    }


ODD_ENTRIES = {
    "a boolean coordinate": ("particles", 1, "position", [True, 0.0, 0.0]),
    "a string mass": ("particles", 0, "mass", "1"),
    "a null mass": ("particles", 2, "mass", None),
    "a huge coordinate": ("particles", 2, "position", [10**400, 0, 0]),
    "a null restraint": ("particles", 1, "fixed", None),
    "axes as letters": ("particles", 1, "fixed", "xz"),
    "two restraints": ("particles", 1, "fixed", [True, False]),
    "a float end": ("springs", 0, "ends", [0.0, 1]),
    "a boolean end": ("springs", 0, "ends", [True, 2]),
    "an end out of range": ("springs", 1, "ends", [1, 3]),
    "a string stiffness": ("springs", 0, "stiffness", "10"),
    "a stiffness and an EA": ("springs", 1, "stiffness", 3.0),
    "a force density": ("springs", 1, "force_density", 2.0),
    "an unknown behavior": ("springs", 0, "behavior", "rigid"),
    "a numeric group": ("springs", 1, "group", 7),
    "a null rest length": ("springs", 0, "rest_length", None),
    "a boolean face corner": ("faces", 0, None, [True, 1, 2]),
    "a float face corner": ("faces", 0, None, [0, 1.0, 2]),
    "a face of two": ("faces", 0, None, [0, 1]),
}


@pytest.mark.parametrize("what", list(ODD_ENTRIES))
def test_each_kind_of_odd_entry_reads_as_the_entry_reader_reads_it(what: str) -> None:
    part, i, key, odd = ODD_ENTRIES[what]
    doc = plain()
    if key is None:
        doc[part][i] = odd
    else:
        doc[part][i][key] = odd
    read_both_ways(doc)


def test_a_written_net_reads_back_through_the_fast_path(tmp_path, monkeypatch) -> None:
    model = grid(12, stiffness=3e4, mass=0.1)
    groups, behavior = model.springs_groups.copy(), model.springs_behavior.copy()
    groups[:5] = "edge"
    behavior[::7] = 1
    model = model.replace(
        springs_groups=groups, springs_behavior=behavior, faces=[(0, 1, 13, 12), (1, 2, 14)]
    )
    path = tmp_path / "net.json"
    write_model(path, model)
    calls = []
    for name in ("_particles_fast", "_springs_fast", "_faces_fast"):
        real = getattr(model_file, name)
        monkeypatch.setattr(
            model_file, name, lambda *a, real=real, name=name: calls.append(name) or real(*a)
        )
    back = model_file.read_model(path)
    assert calls == ["_particles_fast", "_springs_fast", "_faces_fast"]
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(model, name), err_msg=name)
    assert back.faces == model.faces and list(back.springs_groups) == list(model.springs_groups)
    # the plain kind really is taken at once: a fallback would have been needed otherwise
    assert model_file._particles_fast(model_document(model)["particles"]) is not None
    assert model_file._springs_fast(model_document(model)["springs"], model.n_particles)


def test_the_file_has_one_entry_per_line(tmp_path) -> None:
    model = grid(3, inset=0)
    path = tmp_path / "m.json"
    write_model(path, model)
    lines = path.read_text().splitlines()
    assert json.loads(path.read_text()) == json.loads(json.dumps(model_document(model)))
    particle_lines = [line for line in lines if line.startswith('  {"position"')]
    spring_lines = [line for line in lines if line.startswith('  {"ends"')]
    assert len(particle_lines) == model.n_particles and len(spring_lines) == model.n_springs


def _containers(inner):
    return st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=4)


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(),
    _containers,
    max_leaves=20,
)


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_json_lines_is_the_same_json(document) -> None:
    assert json.loads(atomic.json_lines(document)) == document


def test_json_lines_refuses_what_json_cannot_hold() -> None:
    for bad in (math.nan, [{"x": math.inf}], {"a": [[-math.inf]]}):
        with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
            atomic.json_lines(bad)


def test_json_lines_is_the_same_without_the_compiled_encoder(monkeypatch) -> None:
    document = {"a": [{"x": [1.5, -2], "s": "é\n\u0000"}, [None, True]], "b": "t", "c": 3}
    compiled = atomic.json_lines(document)
    monkeypatch.setattr(json.encoder, "c_make_encoder", None)
    monkeypatch.setattr(atomic, "_compact", atomic._encoder())
    assert atomic.json_lines(document) == compiled
    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        atomic.json_lines([{"x": math.nan}])
