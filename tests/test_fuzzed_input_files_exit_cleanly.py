"""Fuzzing every input format through the command line: model files, result files,
OBJ, DXF and COMPAS JSON drawings.

The property, for every mutated or random document: the command exits 0, 1 or 2;
it never prints a traceback (an exception out of ``main`` is one); and when it
exits 2 it has written nothing.
"""

from __future__ import annotations

import copy
import io
import json
import os
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from funicular import solve
from funicular.cli import main
from funicular.examples import chain
from funicular.io.exporters import export
from funicular.io.model_file import model_document
from funicular.io.result import write_result

pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")

_SETTINGS = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

_LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(),
    st.sampled_from([0, 1, -1, 2, 1e308, -1e308, 1e-320, 0.5, 3]),
    st.text(max_size=6),
    st.sampled_from(["elastic", "tension_only", "x", "all", "funicular-model", "NaN", ""]),
)
_VALUES = st.recursive(
    _LEAVES,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=8,
)


def _paths(doc, prefix=()):
    """Every path into a JSON tree (keys and indices)."""
    yield prefix
    if isinstance(doc, dict):
        for key, value in doc.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(doc, list):
        for index, value in enumerate(doc):
            yield from _paths(value, (*prefix, index))


@st.composite
def _mutated(draw, base):
    """``base`` with 1 to 3 nodes replaced by random values, deleted or duplicated."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        if not path:
            doc = draw(_VALUES)
            continue
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["replace", "replace", "delete", "duplicate"]))
        last = path[-1]
        if action == "replace":
            parent[last] = draw(_VALUES)
        elif action == "delete":
            del parent[last]
        elif isinstance(parent, list):
            parent.insert(last, copy.deepcopy(parent[last]))
        else:
            parent[f"{last}_"] = copy.deepcopy(parent[last])
        if not isinstance(doc, (dict, list)):
            break
    return doc


def _run(argv: list[str], folder: Path) -> tuple[int, str]:
    """``main(argv)`` in-process; an exception escaping it fails the property."""
    before = set(folder.iterdir())
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    text = err.getvalue()
    assert code in (0, 1, 2), (code, text)
    assert "Traceback" not in text, text
    if code == 2:
        assert set(folder.iterdir()) == before, text
    return code, text


def _fresh(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


_DRAWINGS: dict[str, bytes] = {}
MODEL = model_document(chain(4))
MODEL["springs"][1]["group"] = "ribs"
MODEL["loads"] = [{"particle": 2, "force": [0.0, 0.0, -1.0]}]
MODEL["faces"] = [[0, 1, 2]]


@_SETTINGS
@given(doc=_mutated(MODEL))
def test_a_mutated_model_file_exits_cleanly(tmp_path_factory, doc):
    folder = _fresh(tmp_path_factory)
    path = folder / "m.json"
    path.write_text(json.dumps(doc))
    _run(["solve", str(path), "--max-iterations", "30", "-o", str(folder / "r.json")], folder)
    _run(["export", str(path), "-o", str(folder / "m.obj")], folder)


def _result_doc() -> dict:
    """The result file of a solved chain, as a document (made once)."""
    if "result" not in _DRAWINGS:
        import tempfile

        model = chain(4)
        with tempfile.TemporaryDirectory() as where:
            write_result(Path(where) / "r.json", model, solve(model))
            _DRAWINGS["result"] = (Path(where) / "r.json").read_bytes()
    return json.loads(_DRAWINGS["result"])


@_SETTINGS
@given(data=st.data())
def test_a_mutated_result_file_exits_cleanly(tmp_path_factory, data):
    doc = data.draw(_mutated(_result_doc()))
    folder = _fresh(tmp_path_factory)
    path = folder / "r.json"
    path.write_text(json.dumps(doc))
    fmt = data.draw(st.sampled_from(["obj", "csv", "compas", "opensees", "dxf", "gltf"]))
    suffix = {"compas": ".json", "opensees": ".py"}.get(fmt, f".{fmt}")
    _run(["export", str(path), "-o", str(folder / f"x{suffix}")], folder)


def _drawing(fmt: str) -> bytes:
    """A chain with a face exported as OBJ, DXF or COMPAS JSON (made once)."""
    if "obj" not in _DRAWINGS:
        import tempfile

        model = chain(4).replace(faces=[(0, 1, 2)])
        with tempfile.TemporaryDirectory() as where:
            for name, suffix in (("obj", ".obj"), ("dxf", ".dxf"), ("compas", ".json")):
                (path,) = export(name, Path(where) / f"d{suffix}", model)
                _DRAWINGS[name] = path.read_bytes()
    return _DRAWINGS[fmt]


def _line_mutations(lines: list[str]) -> st.SearchStrategy:
    tokens = st.sampled_from(
        ["v", "l", "f", "p", "g", "o", "0", "-1", "1e308", "nan", "x", "LINE", "POINT", "  0",
         " 10", "EOF", "SECTION", "ENTITIES", "1/2/3", "", "\x00", "9999999999999999999"]
    )  # fmt: skip
    line = st.lists(st.one_of(tokens, st.text(max_size=4)), max_size=4).map(" ".join)
    return st.lists(
        st.tuples(
            st.sampled_from(["insert", "replace", "delete"]), st.integers(0, len(lines)), line
        ),
        min_size=1,
        max_size=4,
    )


def _apply(lines: list[str], edits) -> str:
    out = list(lines)
    for action, at, text in edits:
        at = min(at, len(out))
        if action == "insert":
            out.insert(at, text)
        elif out and at < len(out):
            if action == "replace":
                out[at] = text
            else:
                del out[at]
    return "\n".join(out)


@pytest.mark.parametrize("fmt", ["obj", "dxf"])
@_SETTINGS
@given(data=st.data())
def test_a_mutated_drawing_imports_or_exits_2(tmp_path_factory, fmt, data):
    lines = _drawing(fmt).decode("utf-8").splitlines()
    text = _apply(lines, data.draw(_line_mutations(lines)))
    folder = _fresh(tmp_path_factory)
    path = folder / f"d.{fmt}"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    options = data.draw(st.sampled_from([[], ["--supports", "boundary"], ["--supports", "lowest"]]))
    _run(["import", str(path), "-o", str(folder / "m.json"), *options], folder)


@_SETTINGS
@given(data=st.data())
def test_a_mutated_compas_document_imports_or_exits_2(tmp_path_factory, data):
    doc = data.draw(_mutated(json.loads(_drawing("compas"))))
    folder = _fresh(tmp_path_factory)
    path = folder / "d.json"
    path.write_text(json.dumps(doc))
    _run(["import", str(path), "-o", str(folder / "m.json")], folder)


@_SETTINGS
@given(raw=st.binary(max_size=200))
def test_random_bytes_in_any_input_format_exit_2(tmp_path_factory, raw):
    folder = _fresh(tmp_path_factory)
    for name in ("d.obj", "d.dxf", "d.json"):
        (folder / name).write_bytes(raw)
        _run(["import", str(folder / name), "-o", str(folder / "m.json")], folder)
    _run(["solve", str(folder / "d.json"), "-o", str(folder / "r.json")], folder)
    _run(["export", str(folder / "d.json"), "-o", str(folder / "x.obj")], folder)


@pytest.mark.parametrize(
    ("argv", "content"),
    [
        (["solve", "{path}", "-o", "{folder}/r.json"],
         '{"format": "funicular-model", "version": 1, '
         '"particles": [{"position": [0, 0, 0], "fixed": 1}]}'),
        (["export", "{path}", "-o", "{folder}/x.obj"], '{"format": "funicular-result", '
         '"version": 1, "model": []}'),
        (["import", "{path}", "-o", "{folder}/m.json"], "v 1 2\nl 1 2\n"),
    ],
)  # fmt: skip
def test_a_bad_file_in_a_real_process_exits_2_without_a_traceback(tmp_path, argv, content):
    suffix = ".obj" if argv[0] == "import" else ".json"
    path = tmp_path / f"in{suffix}"
    path.write_text(content)
    argv = [a.format(path=path, folder=tmp_path) for a in argv]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")}
    out = subprocess.run(
        [sys.executable, "-m", "funicular", *argv], capture_output=True, text=True, env=env
    )
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("funicular: error: ") and "Traceback" not in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]
