"""What the commands print shows a file's control characters as escapes, never sends them.

A model's name, units and groups are data from a file. Printed raw, an escape sequence
in one drives the user's terminal (clears it, retitles the window, hides text) and a
bidi override reorders what they read. Everything the command line prints goes through
``terminal_text``: tab, newline and carriage return stay, everything else a terminal
could act on is written as ``\\xNN`` / ``\\uNNNN``.
"""

import json
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.builder import ModelBuilder
from funicular.cli import main
from funicular.io.escape import terminal_text
from funicular.io.model_file import write_model

# what a terminal may act on: C0 but tab/newline/CR, DEL, C1, and format characters
ACTING = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f\u200b-\u200f\u202a-\u202e\u2066-\u2069]")


def hostile_model(tmp_path, name, unit):
    m = ModelBuilder(name=name, units={"force": unit, "length": unit})
    a = m.add_particle([0.0, 0.0, 0.0], fixed=True)
    b = m.add_particle([1.0, 0.0, -1.0], mass=1.0)
    m.add_spring(a, b, stiffness=1e3, rest_length=1.2, group=name)
    path = tmp_path / "m.json"
    write_model(path, m.build())
    return path


def test_solve_prints_a_hostile_name_and_unit_as_escapes(tmp_path, capfd):
    path = hostile_model(tmp_path, "vault\x1b]0;owned\x07\x1b[2J", "kN\u202e\x9b31m")
    assert main(["solve", str(path), "-o", str(tmp_path / "r.json")]) == 0
    out, err = capfd.readouterr()
    assert not ACTING.search(out + err)
    assert "kN\\u202e\\x9b31m" in out  # the unit, shown as escapes
    # the result file keeps the name as data (JSON escapes it), unchanged
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["model"]["name"] == "vault\x1b]0;owned\x07\x1b[2J"


def test_an_error_naming_a_hostile_value_is_escaped_too(tmp_path, capfd):
    path = hostile_model(tmp_path, "n", "kN")
    doc = json.loads(path.read_text())
    doc["springs"][0]["group"] = 12
    doc["springs"][0]["ends"] = [0, "\x1b[2J"]
    path.write_text(json.dumps(doc))
    assert main(["solve", str(path)]) == 2
    out, err = capfd.readouterr()
    assert "funicular: error:" in err and not ACTING.search(out + err)


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_terminal_text_leaves_nothing_a_terminal_acts_on(text):
    shown = terminal_text(text)
    assert not ACTING.search(shown)
    assert terminal_text(shown) == shown  # escaping twice changes nothing more
    if text.isprintable():
        assert shown == text


def test_json_output_is_unchanged_by_the_escaping(tmp_path, capfd):
    path = hostile_model(tmp_path, "v\x1b[2J", "kN\x1b[2J")
    assert main(["statics", str(path), "--json"]) == 0
    out, _ = capfd.readouterr()
    assert not ACTING.search(out)
    doc = json.loads(out)  # still JSON: json.dumps escapes controls itself
    # one bar holding one unit mass under g = 9.81: it carries the weight, in tension
    assert (doc["bars"], doc["joints"], doc["determinate"]) == (1, 2, True)
    (member,) = doc["force_diagram"]["members"]
    assert member["label"] == "AB" and member["force"] == pytest.approx(9.81, rel=1e-9)
    # the same report as for a model with plain names: the escaping changed no value
    plain = tmp_path / "plain"
    plain.mkdir()
    assert main(["statics", str(hostile_model(plain, "v", "kN")), "--json"]) == 0
    assert json.loads(capfd.readouterr().out) == doc
