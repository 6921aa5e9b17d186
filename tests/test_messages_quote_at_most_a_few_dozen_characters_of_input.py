"""A message quotes at most a few dozen characters of what it refuses.

Every message that echoes input text (a line of an OBJ file, a name, a unit,
a behaviour, a node key, a value of the wrong type) goes through
:func:`funicular.errors.quote`: a short value reads as its ``repr``, a long one
as its first characters and its length. One 5 MB line makes one short line of
stderr.
"""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_process import funicular
from funicular.cli import main
from funicular.errors import QUOTE_LIMIT, quote
from funicular.examples import chain
from funicular.io.model_file import model_document

_HUGE = "x" * 5_000_000
_CUT = f"'{'x' * QUOTE_LIMIT}…' (5000000 characters)"


@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=200), limit=st.integers(1, 80))
def test_quote_is_the_repr_when_short_and_a_cut_with_the_length_when_long(text, limit):
    quoted = quote(text, limit)
    if len(text) <= limit:
        assert quoted == repr(text)
    else:
        assert quoted == f"{text[:limit] + '…'!r} ({len(text)} characters)"


@settings(max_examples=100, deadline=None)
@given(
    value=st.recursive(
        st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=100),
        lambda inner: st.lists(inner, max_size=50) | st.dictionaries(st.text(), inner),
        max_leaves=200,
    )
)
def test_quote_of_any_value_stays_short(value):
    # a string of 40 characters can take 4 characters a piece in its repr (\x00)
    assert len(quote(value)) <= 4 * QUOTE_LIMIT + 40


def test_a_5_mb_obj_line_gives_one_short_line_of_stderr(tmp_path):
    (tmp_path / "net.obj").write_text(f"v 0 0 {_HUGE}\nv 1 0 0\nl 1 2\n")
    code, err = funicular(["import", "net.obj", "-o", "m.json"], tmp_path)
    assert code == 2
    start = "v 0 0 " + "x" * (QUOTE_LIMIT - 6)
    message = (
        "funicular: error: net.obj: line 1: vertex coordinates must be numbers: "
        f"'{start}…' (5000006 characters)\n"
    )
    assert err == message
    assert len(err.encode()) < 300
    assert [p.name for p in tmp_path.iterdir()] == ["net.obj"]


def _model(**changes):
    doc = model_document(chain(2))
    for path, value in changes.items():
        where = doc
        *keys, last = path.split(".")
        for key in keys:
            where = where[int(key)] if key.isdigit() else where[key]
        where[last] = value
    return doc


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        (_model(format=_HUGE), f"'format' must be 'funicular-model', got {_CUT}"),
        (_model(units=_HUGE), f"'units' must map quantity names to unit names, got {_CUT}"),
        (
            _model(**{"springs.0.behavior": _HUGE}),
            f"spring 0: unknown behavior {_CUT}; expected one of 'elastic', 'tension_only', "
            "'compression_only'",
        ),
        (
            _model(**{"springs.1.group": [_HUGE]}),
            f"spring 1: 'group' must be a string, got {quote([_HUGE])}",
        ),
        (_model(name=7), "'name' must be a string, got 7"),
        (
            _model(**{"particles.1.fixed": "q" * 5_000_000}),
            f"particle 1: unknown axis 'q' in {quote('q' * 5_000_000)}",
        ),
        (
            _model(**{"particles.1.mass": _HUGE}),
            f"particle 1: mass must be a number, got {_CUT}",
        ),
    ],
    ids=["format", "units", "behavior", "group", "name", "fixed", "mass"],
)
def test_model_file_messages_quote_the_start_of_a_huge_value(tmp_path, capsys, doc, message):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(doc))
    assert main(["solve", str(path), "-o", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"funicular: error: {path}: {message}"), err[:300]
    assert len(err) < 300 and err.count("\n") == 1
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


def test_a_huge_compas_node_key_is_quoted_short(tmp_path, capsys):
    doc = {
        "dtype": "compas.datastructures/Graph",
        "data": {"node": {"0": {}, "1": {"x": 1}}, "edge": {"0": {_HUGE: {}}}},
    }
    (tmp_path / "g.json").write_text(json.dumps(doc))
    assert main(["import", str(tmp_path / "g.json"), "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"funicular: error: {tmp_path / 'g.json'}: edge (0, {_CUT}) refers to node {_CUT}, "
        "which does not exist\n"
    )


def test_a_huge_name_that_is_neither_file_nor_example_is_quoted_short(tmp_path, capsys):
    name = "n" * 100_000
    assert main(["solve", name]) == 2
    err = capsys.readouterr().err
    assert err.startswith(
        f"funicular: error: '{'n' * QUOTE_LIMIT}…' (100000 characters) is neither a model "
        "file nor an example ("
    )
    assert len(err) < 400
