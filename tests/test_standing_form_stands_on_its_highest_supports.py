"""The standing form is mirrored about the plane of its highest support (or a datum).

Supports on that plane stay exactly where they are: in the standing model, the
page's view, every export and the result file of ``funicular run``. A result whose
stability was not checked says ``"stable": null``.
"""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import funicular
from funicular.analysis import standing_datum, standing_model, standing_positions
from funicular.commands.run import standing_result
from funicular.errors import ModelError
from funicular.examples.nets import grid_net
from funicular.io.exporters import FORMATS, prepare
from funicular.io.result import result_document
from funicular.live.scene import display_positions

CORNERS = [0, 6, 42, 48]
INNER = [16, 18]  # two symmetric interior supports, lower than the corners


def net(height: float = 3.7):
    model = grid_net(7, 7, 1.0, supports="corners", stiffness=2e3)
    fixed = model.fixed.copy()
    fixed[INNER] = True
    x = model.positions.copy()
    x[CORNERS, 2] = height
    x[INNER, 2] = height - 1.25
    return model.replace(fixed=fixed, positions=x)


@settings(max_examples=10, deadline=None)
@given(height=st.floats(-50.0, 50.0, allow_nan=False))
def test_the_highest_supports_stay_exactly_where_they_are(height):
    model = net(height)
    x = funicular.solve(model).positions
    assert standing_datum(model, x) == height
    shown = [
        standing_positions(model, x),
        standing_model(model, x).positions,
        display_positions(model, x, True),
        prepare(model, x, standing=True).positions,
        standing_result(model, funicular.solve(model))[1].positions,
    ]
    for up in shown:
        np.testing.assert_array_equal(up[CORNERS], x[CORNERS])
        # the lower supports mirror above the ground, the free particles too
        np.testing.assert_allclose(up[INNER, 2], height + 1.25, rtol=0, atol=1e-9)
        free = ~model.fixed.any(axis=1)
        assert (up[free, 2] > height).all()


def test_a_datum_the_user_sets_is_the_mirror_plane():
    model = net(2.0)
    x = funicular.solve(model).positions
    up = standing_positions(model, x, datum=0.5)
    np.testing.assert_allclose(up[:, 2], 1.0 - x[:, 2])
    np.testing.assert_array_equal(up[:, :2], x[:, :2])
    assert standing_model(model, x, datum=0.5).positions.tolist() == up.tolist()
    assert prepare(model, x, standing=True, datum=0.5).positions.tolist() == up.tolist()
    message = r"^the standing form's datum must be a finite number, got nan$"
    with pytest.raises(ModelError, match=message):
        standing_positions(model, x, datum=float("nan"))


def test_gravity_along_plus_z_takes_the_lowest_support_as_highest():
    model = net(1.0).replace(gravity=(0.0, 0.0, 9.81))
    x = model.positions
    assert standing_datum(model, x) == pytest.approx(1.0 - 1.25)


@pytest.mark.parametrize("fmt", ["dxf", "gltf", "opensees", "csv"])
def test_every_export_keeps_the_ground_supports(fmt, tmp_path):
    model = net()
    x = funicular.solve(model).positions
    data = prepare(model, x, standing=True)
    FORMATS[fmt].write(tmp_path / f"standing{FORMATS[fmt].suffix}", data)
    assert data.standing
    np.testing.assert_array_equal(data.positions[CORNERS], x[CORNERS])


def test_the_result_file_says_null_where_stability_was_not_checked():
    model = net()
    result = funicular.solve(model, check_stability=True)
    assert result_document(model, result)["stable"] in (True, False)
    up, standing = standing_result(model, result)
    doc = json.loads(json.dumps(result_document(up, standing)))
    assert doc["stability"].startswith("not checked")
    assert doc["stable"] is None
    unchecked = funicular.solve(model, check_stability=False)
    if unchecked.stability.startswith("not checked"):
        assert result_document(model, unchecked)["stable"] is None


def test_the_command_line_takes_a_datum_for_the_standing_form(tmp_path):
    import subprocess
    import sys

    def funicular_cli(*args):
        return subprocess.run(
            [sys.executable, "-m", "funicular", *args], capture_output=True, text=True
        )

    model_file = tmp_path / "net.json"
    funicular.io.model_file.write_model(model_file, net())
    run = funicular_cli("run", str(model_file), "-o", str(tmp_path / "out"), "--no-figures",
                        "--datum", "10")  # fmt: skip
    assert run.returncode == 0, run.stderr
    hanging = json.loads((tmp_path / "out" / "result.json").read_text())
    standing = json.loads((tmp_path / "out" / "standing.json").read_text())
    z = np.array([p["position"][2] for p in hanging["particles"]])
    up = np.array([p["position"][2] for p in standing["particles"]])
    np.testing.assert_array_equal(up, 2 * 10.0 - z)  # mirrored about z = 10 exactly
    export = funicular_cli("export", str(tmp_path / "out" / "result.json"), "-o",
                           str(tmp_path / "up.csv"), "--standing", "--datum", "10")  # fmt: skip
    assert export.returncode == 0, export.stderr
    refused = funicular_cli("export", str(tmp_path / "out" / "result.json"), "-o",
                            str(tmp_path / "x.csv"), "--datum", "10")  # fmt: skip
    assert refused.returncode == 2
    assert refused.stderr.strip() == (
        "funicular: error: --datum applies to the standing form: give --standing with it"
    )
    bad = funicular_cli("run", str(model_file), "-o", str(tmp_path / "o2"), "--datum", "inf")
    assert bad.returncode == 2 and "--datum" in bad.stderr and "finite" in bad.stderr
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "o2").exists()
