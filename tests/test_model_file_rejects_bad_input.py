"""Bad model files give one clear error naming the item; the CLI exits 2 and writes nothing."""

import copy
import json
import math
import re
import subprocess
import sys

import numpy as np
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


# values near the valid ones, so that a mutation often makes another valid model
plausible = st.sampled_from(
    ["elastic", "tension_only", "compression_only", "xz", "", True, False, None]
    + [[True, False, True], [0, 1], [1, 2], [0, 0, -1.0], 0, 1, 2, 0.5, -1.0, 1e200]
    + [{"particle": 1, "force": [0, 0, -1.0]}, {"position": [3, 0, 0]}]
    + [{"ends": [0, 2], "stiffness": 10.0}, {"ends": [1, 3], "force_density": -2.0}]
)


def containers(value):
    """Every object and list inside ``value``, itself included."""
    if isinstance(value, (dict, list)):
        yield value
        for child in value.values() if isinstance(value, dict) else value:
            yield from containers(child)


def mutate(doc, data):
    """``doc`` with 1 to 4 entries of its objects or lists set to other JSON, or added."""
    doc = json.loads(json.dumps(doc))
    keys = ["extra", "mass", "fixed", "ends", "EA", "force_density", "rest_length"]
    keys += ["behavior", "group", "damping"]
    for _ in range(data.draw(st.integers(1, 4))):
        found = list(containers(doc))
        target = found[data.draw(st.integers(0, len(found) - 1))]
        value = data.draw(plausible | json_values)
        if isinstance(target, dict):
            target[data.draw(st.sampled_from(sorted(target) + keys))] = copy.deepcopy(value)
            continue
        if target and data.draw(st.booleans()):  # a second load on a particle, say
            value = target[data.draw(st.integers(0, len(target) - 1))]
        i = data.draw(st.integers(0, len(target)))  # replace an item, or add one
        target[i : i + 1] = [copy.deepcopy(value)]  # a copy: later draws edit it
    return doc


# An independent reading of the rules docs/files.md's "The model file" states: the items a
# document breaks, each named as the loader's messages name it ("particle 2", "spring 0",
# "'gravity'", "the model's extent", ...). A document is a valid model when it breaks none.

BIG = math.sqrt(sys.float_info.max)  # the solver squares lengths and forces: no larger
BEHAVIOR_NAMES = ("elastic", "tension_only", "compression_only")


def json_number(v):
    """``v`` as a float when it is a finite JSON number (not a bool), else None."""
    if type(v) not in (int, float):
        return None
    try:
        x = float(v)
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


def json_vector(v):
    if not isinstance(v, list) or len(v) != 3:
        return None
    xs = [json_number(c) for c in v]
    return None if None in xs else xs


def json_index(v):
    if type(v) is int:
        return v
    return int(v) if type(v) is float and v.is_integer() else None


def fixed_ok(fixed) -> bool:
    if fixed is None or isinstance(fixed, bool):
        return True
    if isinstance(fixed, str):
        return set(fixed.lower()) <= set("xyz")
    return isinstance(fixed, list) and len(fixed) == 3 and all(type(f) is bool for f in fixed)


def particle_faults(doc, gravity, out):
    """The particles' positions (None where unreadable); adds the particles' faults."""
    positions = []
    for i, p in enumerate(doc["particles"]):
        position = json_vector(p.get("position")) if isinstance(p, dict) else None
        positions.append(position)
        if position is None:
            out.add(f"particle {i}")
            continue
        mass = json_number(p.get("mass", 1.0))
        if mass is None or mass < 0 or mass * math.hypot(*gravity) > BIG:
            out.add(f"particle {i}")
        if not fixed_ok(p.get("fixed", False)):
            out.add(f"particle {i}")
    known = [x for x in positions if x is not None]
    if known and max(max(a) - min(a) for a in zip(*known, strict=True)) > BIG:
        out.add("the model's extent")
    return positions


def spring_faults(s, sp, positions, out):
    """The spring's unordered pair of ends (None when they are not two particles)."""
    item = f"spring {s}"
    ends = sp.get("ends") if isinstance(sp, dict) else None
    ends = [json_index(e) for e in ends] if isinstance(ends, list) and len(ends) == 2 else [None]
    if None in ends or not all(0 <= e < len(positions) for e in ends) or ends[0] == ends[1]:
        out.add(item)
        return None
    a, b = (positions[e] for e in ends)
    drawn = math.inf
    if a is not None and b is not None:
        drawn = math.hypot(*(q - p for p, q in zip(a, b, strict=True)))
    if "force_density" in sp:
        k = json_number(sp["force_density"])
        rest = 0.0
        if k is None or k == 0 or sp.get("behavior", "elastic") != "elastic":
            out.add(item)
        if any(sp.get(key) is not None for key in ("stiffness", "EA", "rest_length")):
            out.add(item)
    else:
        laws = [key for key in ("stiffness", "EA") if key in sp]
        value = json_number(sp[laws[0]]) if len(laws) == 1 else None
        rest = drawn if sp.get("rest_length") is None else json_number(sp["rest_length"])
        if value is None or value <= 0 or rest is None or not 0 < rest < math.inf:
            out.add(item)
            k = 0.0
        else:
            k = value if laws == ["stiffness"] else value / rest
    if not drawn <= BIG or abs(k or 0.0) > BIG or abs(k or 0.0) * max(rest or 0.0, drawn) > BIG:
        out.add(item)  # overflows (an unreadable end's particle is named already)
    damping = json_number(sp.get("damping", 0.0))
    if damping is None or damping < 0 or sp.get("behavior", "elastic") not in BEHAVIOR_NAMES:
        out.add(item)
    if not isinstance(sp.get("group", ""), str):
        out.add(item)
    return tuple(sorted(ends))


def load_faults(loads, n, out):
    totals = {}
    for li, ld in enumerate(loads):
        pi = json_index(ld.get("particle")) if isinstance(ld, dict) else None
        force = json_vector(ld.get("force")) if isinstance(ld, dict) else None
        if pi is None or not 0 <= pi < n or force is None:
            out.add(f"load {li}")
            continue
        totals[pi] = [a + b for a, b in zip(totals.get(pi, [0.0] * 3), force, strict=True)]
        if not all(map(math.isfinite, totals[pi])):
            out.add(f"load {li}")
    for pi, total in totals.items():
        if not math.hypot(*total) <= BIG:
            out.add(f"particle {pi}")


def faults(doc) -> set[str]:
    """The items of ``doc`` that the documented rules refuse (none: a valid model)."""
    if not isinstance(doc, dict):
        return {"a model file"}
    if doc.get("format") != "funicular-model":
        return {"'format'"}
    if json_number(doc.get("version")) != 1:
        return {"unsupported model file version"}
    out: set[str] = set()
    if not isinstance(doc.get("name", ""), (str, type(None))):
        out.add("'name'")
    units = doc.get("units", {})
    if not (isinstance(units, dict) and all(isinstance(v, str) for v in units.values())):
        out.add("'units'")
    gravity = json_vector(doc.get("gravity", [0, 0, -9.81]))
    if gravity is None:
        out.add("'gravity'")
    elif not math.hypot(*gravity) <= BIG:
        out.add("gravity |g|")
    parts = {key: doc.get(key, []) for key in ("particles", "springs", "loads", "faces")}
    for key, value in parts.items():
        if not isinstance(value, list) or (key == "particles" and key not in doc):
            out.add(repr(key))
    if "'particles'" in out:
        return out  # nothing that refers to a particle can be read
    positions = particle_faults(doc, gravity or [0.0, 0.0, 0.0], out)
    pairs: set = set()
    for s, sp in enumerate(parts["springs"] if isinstance(parts["springs"], list) else []):
        pair = spring_faults(s, sp, positions, out)
        if pair in pairs:
            out.add(f"spring {s}")  # the later of two joining the same particles
        pairs.add(pair)
    load_faults(parts["loads"] if isinstance(parts["loads"], list) else [], len(positions), out)
    for f, face in enumerate(parts["faces"] if isinstance(parts["faces"], list) else []):
        corners = [json_index(v) for v in face] if isinstance(face, list) else [None]
        if len(corners) < 3 or None in corners or not all(0 <= v < len(positions) for v in corners):
            out.add(f"face {f}")
    return out


def read_as_documented(doc):
    """Load ``doc``: refused naming one of the items it breaks, or read exactly as written.

    A model it accepts breaks none of the documented rules, holds the document's values
    (positions, masses, ends, stiffnesses, rest lengths, behaviours, summed loads) and
    comes back unchanged from its own file document.
    """
    broken = faults(doc)
    try:
        model = model_from_document(doc)
    except ModelError as exc:
        message = str(exc)
        assert broken, f"refused a valid model: {message}"
        named = [item for item in broken if re.match(re.escape(item) + r"(?!\d)", message)]
        assert named, f"{message!r} names none of {sorted(broken)}"
        return None
    assert not broken, f"accepted a model that breaks {sorted(broken)}"
    particles = doc["particles"]
    assert model.positions.tolist() == [[float(c) for c in p["position"]] for p in particles]
    assert model.masses.tolist() == [float(p.get("mass", 1.0)) for p in particles]
    springs = doc.get("springs", [])
    assert model.springs_ends.tolist() == [[int(e) for e in sp["ends"]] for sp in springs]
    behaviors = [BEHAVIOR_NAMES[b] for b in model.springs_behavior.tolist()]
    assert behaviors == [sp.get("behavior", "elastic") for sp in springs]
    for s, sp in enumerate(springs):
        if "stiffness" in sp and "force_density" not in sp:
            assert model.springs_k[s] == float(sp["stiffness"])
        if sp.get("rest_length") is not None:
            assert model.springs_rest_lengths[s] == float(sp["rest_length"])
    loads = np.zeros((len(particles), 3))
    for ld in doc.get("loads", []):
        loads[int(ld["particle"])] += [float(c) for c in ld["force"]]
    assert model.loads.tolist() == loads.tolist()
    model.validate()
    again = model_from_document(json.loads(json.dumps(model_document(model))))
    assert model_document(again) == model_document(model)
    return model


def test_the_independent_reading_holds_the_documented_example_and_cases():
    assert faults(GOOD) == set() and read_as_documented(GOOD) is not None
    for path, value, message in CASES:
        broken = faults(variant(path, value))
        assert any(message.startswith(item) for item in broken), (message, broken)


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_a_mutated_model_is_refused_naming_the_item_or_read_as_written(data):
    read_as_documented(mutate(GOOD, data))


PARTS = ("name", "units", "gravity", "particles", "springs", "loads", "faces", "extra")


@settings(max_examples=200, deadline=None)
@given(
    st.dictionaries(st.sampled_from(PARTS), json_values, max_size=4),
    st.lists(json_values, max_size=3),
)
def test_arbitrary_parts_under_a_good_header_are_refused_or_read_as_written(parts, particles):
    doc = {"format": "funicular-model", "version": 1, "particles": particles, **parts}
    read_as_documented(doc)


@settings(max_examples=100, deadline=None)
@given(json_values)
def test_arbitrary_json_is_refused_naming_what_is_wrong(value):
    # no generated document holds the format's name (its strings have at most 5 characters)
    if isinstance(value, dict):
        expected = f"'format' must be 'funicular-model', got {value.get('format')!r}"
    else:
        expected = f"a model file must hold a JSON object, got {type(value).__name__}"
    with pytest.raises(ModelError) as info:
        model_from_document(value)
    assert str(info.value) == expected
