"""The model file's optional ``hinges`` and ``rigid_links`` blocks, and their results.

A version-1 file without them reads as before and is written back without them; a model
with hinges and links is written and read back to the same sets; a link without a
length takes the drawn one; every bad value is refused naming the file and the item (the
CLI: exit 2, one line, no result written). The result file lists each hinge's moment and
each link's force and length.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from funicular import solve
from funicular.elements import element_sets
from funicular.elements.hinges import Hinges
from funicular.elements.rigid import RigidLinks
from funicular.errors import ModelError
from funicular.examples.nets import grid_net
from funicular.io.model_file import model_document, model_from_document, read_model, write_model
from funicular.io.result import result_document


def document() -> dict:
    """Four particles, two supported, one spring, a hinge and two links."""
    return {
        "format": "funicular-model",
        "version": 1,
        "name": "hinged",
        "particles": [
            {"position": [0, 0, 0], "fixed": True},
            {"position": [1, 0, 0], "fixed": True},
            {"position": [0.5, 1, 0], "mass": 0.2},
            {"position": [0.5, -1, 0], "mass": 0.2},
        ],
        "springs": [{"ends": [2, 3], "stiffness": 100.0}],
        "hinges": [{"particles": [0, 1, 2, 3], "stiffness": 5.0, "rest_angle": 0.25}],
        "rigid_links": [{"ends": [0, 2], "length": 1.2}, {"ends": [1, 3]}],
    }


def test_a_version_1_file_without_the_blocks_reads_and_writes_unchanged(tmp_path):
    net = grid_net(4, 3, supports="corners")
    doc = model_document(net)
    assert "hinges" not in doc and "rigid_links" not in doc
    back = model_from_document(json.loads(json.dumps(doc)))
    assert [s.kind for s in element_sets(back)] == ["spring"]
    assert model_document(back) == doc


def test_hinges_and_links_are_read_written_and_read_back_the_same(tmp_path):
    model = model_from_document(document())
    sets = element_sets(model)
    assert [s.kind for s in sets] == ["spring", "hinge", "rigid_link"]
    hinges, links = sets[1], sets[2]
    assert isinstance(hinges, Hinges) and isinstance(links, RigidLinks)
    assert hinges.particles.tolist() == [[0, 1, 2, 3]]
    assert hinges.stiffness.tolist() == [5.0] and hinges.rest_angle.tolist() == [0.25]
    # the second link's length is the drawn one
    assert links.lengths.tolist() == [1.2, float(np.hypot(0.5, 1.0))]
    path = tmp_path / "m.json"
    write_model(path, model)
    again = read_model(path)
    assert model_document(again) == model_document(model)
    written = json.loads(path.read_text())
    assert written["hinges"] == [{"particles": [0, 1, 2, 3], "stiffness": 5.0, "rest_angle": 0.25}]
    assert written["rigid_links"][1] == {"ends": [1, 3], "length": float(np.hypot(0.5, 1.0))}


def _with(block: str, entry) -> dict:
    doc = document()
    doc[block] = [doc[block][0], entry]
    return doc


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        (_with("hinges", [0, 1, 2, 3]), "hinge 1: must be an object, got [0, 1, 2, 3]"),
        (
            _with("hinges", {"particles": [0, 1, 2], "stiffness": 1.0}),
            "hinge 1: 'particles' must be four particle indices, got [0, 1, 2]",
        ),
        (
            _with("hinges", {"particles": [0, 1, 2, 9], "stiffness": 1.0}),
            "hinge 1: particle 9 is out of range (the model has 4 particles)",
        ),
        (
            _with("hinges", {"particles": [0, 1, 2, 3]}),
            "hinge 1: 'stiffness' is missing",
        ),
        (
            _with("hinges", {"particles": [0, 1, 2, 3], "stiffness": -2}),
            "hinge 1: stiffness must be a number >= 0, got -2.0",
        ),
        (
            _with("hinges", {"particles": [0, 1, 2, 3], "stiffness": 1, "rest_angle": 7}),
            "hinge 1: rest angle must be in (-pi, pi], got 7.0",
        ),
        (
            _with("hinges", {"particles": [0, 1, 1, 3], "stiffness": 1}),
            "hinge 1: its four particles must differ, got [0, 1, 1, 3]",
        ),
        (_with("rigid_links", "link"), "rigid link 1: must be an object, got 'link'"),
        (
            _with("rigid_links", {"ends": [0]}),
            "rigid link 1: 'ends' must be two particle indices, got [0]",
        ),
        (
            _with("rigid_links", {"ends": [0, 4]}),
            "rigid link 1: end 4 is out of range (the model has 4 particles)",
        ),
        (
            _with("rigid_links", {"ends": [0, 3], "length": "long"}),
            "rigid link 1: length must be a number, got 'long'",
        ),
        (
            _with("rigid_links", {"ends": [0, 3], "length": 0}),
            "rigid link 1: length must be a number > 0, got 0.0",
        ),
        (_with("rigid_links", {"ends": [2, 2]}), "rigid link 1: its ends must differ"),
    ],
)
def test_bad_blocks_are_refused_naming_the_file_and_item(tmp_path, doc, message):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelError) as caught:
        read_model(path)
    assert str(caught.value).startswith(f"{path}: {message}")


def test_a_block_that_is_not_a_list_is_refused():
    doc = document()
    doc["hinges"] = {"particles": [0, 1, 2, 3]}
    with pytest.raises(ModelError, match="^'hinges' must be a list, got dict"):
        model_from_document(doc)


def test_the_result_lists_hinge_moments_and_link_forces():
    model = model_from_document(document())
    result = solve(model)
    assert result.converged
    doc = result_document(model, result)
    hinges = element_sets(model)[1]
    moment = float(hinges.member_forces(result.positions)[0])
    assert doc["hinges"] == [{"moment": moment}]
    assert moment != 0.0
    links = doc["rigid_links"]
    assert [link["force"] for link in links] == list(result.report.link_forces)
    np.testing.assert_allclose(
        [link["length"] for link in links], [1.2, np.hypot(0.5, 1.0)], rtol=1e-12
    )


def _solve_command(model_path, result_path) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "funicular", "solve", str(model_path), "-o", str(result_path)]
    return subprocess.run(command, capture_output=True, text=True, env=dict(os.environ))


def test_the_cli_solves_a_file_with_links_and_refuses_a_bad_one(tmp_path):
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(document()))
    out = tmp_path / "result.json"
    run = _solve_command(good, out)
    assert run.returncode == 0, run.stderr
    assert "\nrigid links: 2; max tension " in run.stdout
    written = json.loads(out.read_text())
    assert len(written["rigid_links"]) == 2 and len(written["hinges"]) == 1
    bad.write_text(json.dumps(_with("rigid_links", {"ends": [0, 4]})))
    out_bad = tmp_path / "bad-result.json"
    run = _solve_command(bad, out_bad)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        f"funicular: error: {bad}: rigid link 1: end 4 is out of range (the model has 4 particles)"
    ]
    assert not out_bad.exists()
