"""Numbers a format or a computation cannot hold are refused naming the item, before any work.

- glTF stores float32: a form with a coordinate (or force) beyond ±3.4e38 is
  refused before anything is written, naming the particle;
- a drawing's vertex beyond ±1e150 (or not finite after parsing) is refused
  naming its OBJ line, DXF entity or COMPAS node, before the vertices are merged;
- ``length-true --lengths scale:F`` with an F that takes a length out of the
  range a rest length may have is refused naming the spring, with no
  floating-point warning.
"""

from __future__ import annotations

import contextlib
import io
import json
import warnings
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_process import funicular
from funicular.cli import main
from funicular.errors import ModelError
from funicular.examples import build, chain
from funicular.io.model_file import write_model
from funicular.statics.lengthtrue import scaled_lengths

ezdxf = pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")
pytest.importorskip("pygltflib", reason="the gltf extra (pygltflib) is not installed")


def test_a_gltf_export_beyond_float32_says_so_and_writes_nothing(tmp_path):
    model = chain(3, stiffness=1.0)
    positions = model.positions.copy()
    positions[3, 0] = 1e150
    model = model.replace(positions=positions)
    write_model(tmp_path / "m.json", model)
    code, err = funicular(["export", "m.json", "-o", "far.gltf"], tmp_path)
    assert (code, err) == (
        2,
        "funicular: error: glTF stores float32 coordinates: particle 3 at [1e+150, 0, 0] is "
        "beyond ±3.4e+38\n",
    )
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


@settings(max_examples=25, deadline=None)
@given(
    particle=st.integers(1, 2),
    axis=st.integers(0, 2),
    value=st.floats(3.5e38, 1e150) | st.floats(-1e150, -3.5e38),
    suffix=st.sampled_from([".gltf", ".glb"]),
)
def test_every_coordinate_beyond_float32_is_refused_in_both_gltf_forms(
    tmp_path_factory, particle, axis, value, suffix
):
    folder = tmp_path_factory.mktemp("gltf")
    model = chain(3, stiffness=1e-10)  # forces k·l stay small for any drawn length
    positions = model.positions.copy()
    positions[particle, axis] = value
    model = model.replace(positions=positions)
    path = folder / "m.json"
    write_model(path, model)
    err = _run_main(["export", str(path), "-o", str(folder / f"x{suffix}")])
    shown = ", ".join(f"{v:.6g}" for v in model.positions[particle])
    assert err == (
        f"funicular: error: glTF stores float32 coordinates: particle {particle} at [{shown}] "
        "is beyond ±3.4e+38\n"
    )
    assert [p.name for p in folder.iterdir()] == ["m.json"]


def _run_main(argv: list[str]) -> str:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        assert main(argv) == 2
    return err.getvalue()


def _dxf(folder: Path, start, end) -> tuple[bytes, str]:
    """A DXF file of two lines, and the handle of the second."""
    doc = ezdxf.new()
    doc.modelspace().add_line((0, 0, 0), (1, 0, 0))
    line = doc.modelspace().add_line(start, end)
    doc.saveas(folder / "tmp.dxf")
    data = (folder / "tmp.dxf").read_bytes()
    (folder / "tmp.dxf").unlink()
    return data, line.dxf.handle


@pytest.mark.parametrize("fmt", ["obj", "dxf", "compas"])
def test_an_imported_vertex_at_1e308_is_refused_naming_it(tmp_path, fmt):
    if fmt == "obj":
        name, content = "net.obj", b"v 0 0 0\nv 1 0 0\nv 1e308 0 0\nl 1 2\nl 2 3\n"
        where = "line 3"
    elif fmt == "dxf":
        content, handle = _dxf(tmp_path, (1, 0, 0), (1e308, 0, 0))
        name = "net.dxf"
        where = f"LINE #{handle} on layer '0'"
    else:
        graph = {
            "dtype": "compas.datastructures/Graph",
            "data": {
                "node": {"a": {"x": 0}, "b": {"x": 1}, "c": {"x": 1e308}},
                "edge": {"a": {"b": {}}, "b": {"c": {}}},
            },
        }
        name, content, where = "net.json", json.dumps(graph).encode(), "node c"
    (tmp_path / name).write_bytes(content)
    code, err = funicular(["import", name, "-o", "m.json"], tmp_path)
    assert (code, err) == (
        2,
        f"funicular: error: {name}: {where}: vertex coordinates must be finite numbers within "
        "±1e+150, got [1e+308, 0.0, 0.0]\n",
    )
    assert [p.name for p in tmp_path.iterdir()] == [name]


@settings(max_examples=40, deadline=None)
@given(
    value=st.floats(allow_nan=True, allow_infinity=True).filter(lambda v: not abs(v) <= 1e150)
    | st.sampled_from(["1e400", "-1e309", "nan", "inf"]),
)
def test_any_obj_vertex_beyond_the_bound_is_refused_by_its_line(tmp_path_factory, value):
    folder = tmp_path_factory.mktemp("obj")
    (folder / "net.obj").write_text(f"v 0 0 0\nv 0 {value} 0\nl 1 2\n")
    err = _run_main(["import", str(folder / "net.obj"), "-o", str(folder / "m.json")])
    got = [0.0, float(value), 0.0]
    assert err == (
        f"funicular: error: {folder / 'net.obj'}: line 2: vertex coordinates must be finite "
        f"numbers within ±1e+150, got {got!r}\n"
    )


@pytest.mark.parametrize(
    ("factor", "message"),
    [
        (
            "1e-300",
            "scale 1e-300 gives spring 0 the design length 1.25e-300 (1.25 × 1e-300); a length "
            "must be from 7.46e-155 to 1.34e+154",
        ),
        (
            "1e308",
            "scale 1e+308 gives spring 0 the design length 1.25e+308 (1.25 × 1e+308); a length "
            "must be from 7.46e-155 to 1.34e+154",
        ),
    ],
)
def test_length_true_with_a_scale_out_of_range_is_refused(tmp_path, factor, message):
    code, err = funicular(
        ["length-true", "catenary-7", "--lengths", f"scale:{factor}", "-o", "r.json"], tmp_path
    )
    assert (code, err) == (2, f"funicular: error: {message}\n")
    assert list(tmp_path.iterdir()) == []


@settings(max_examples=60, deadline=None)
@given(exponent=st.floats(-320, -155) | st.floats(155, 308))
def test_any_scale_that_takes_lengths_out_of_range_is_refused_without_a_warning(exponent):
    model = build("chain-40")
    factor = 10.0**exponent
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ModelError, match=r"^scale \S+ gives spring \d+ the design length "):
            scaled_lengths(model, factor)
