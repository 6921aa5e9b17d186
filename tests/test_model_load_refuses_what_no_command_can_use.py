"""A model file that no command can use is refused at load, the same way by every command.

- a file with no particles: ``the model has no particles`` (solve, simulate,
  remedy, sweep, run, export all alike);
- a force-density member whose two ends coincide (its force q·l is 0 / 0 in
  any export): refused naming it, so an OpenSees script never holds ``nan``;
- a rest length so small that a length divided by it overflows (1e-320, a
  subnormal): refused naming the spring, with no floating-point warning.

An OpenSees export of a form in which a spring's ends meet is refused too.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_process import funicular
from funicular.cli import main
from funicular.errors import ModelError
from funicular.examples import cable_net, chain
from funicular.io.exporters import export
from funicular.io.model_file import model_document, model_from_document
from funicular.model import Model

_EMPTY = {"format": "funicular-model", "version": 1, "particles": []}


def _write(folder: Path, doc: dict, name: str = "m.json") -> Path:
    path = folder / name
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    "argv",
    [
        ["solve", "m.json", "-o", "r.json"],
        ["simulate", "m.json", "-o", "r.json"],
        ["remedy", "m.json", "--subdivide", "-o", "r.json"],
        ["sweep", "m.json", "--vary", "gravity=9:10:2", "-o", "out"],
        ["run", "m.json", "-o", "out"],
        ["export", "m.json", "-o", "x.obj"],
        ["length-true", "m.json", "-o", "r.json"],
    ],
    ids=lambda argv: argv[0],
)
def test_a_model_file_with_no_particles_is_refused_by_every_command(
    tmp_path, capsys, monkeypatch, argv
):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, _EMPTY)
    assert main(argv) == 2
    assert capsys.readouterr().err == "funicular: error: m.json: the model has no particles\n"
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


def test_a_result_file_whose_model_has_no_particles_is_refused_too(tmp_path, capsys):
    doc = {"format": "funicular-result", "version": 1, "model": _EMPTY, "particles": []}
    path = _write(tmp_path, doc, "r.json")
    assert main(["export", str(path), "-o", str(tmp_path / "x.obj")]) == 2
    assert capsys.readouterr().err == f"funicular: error: {path}: the model has no particles\n"


def _fd_with_coincident_ends() -> dict:
    doc = model_document(cable_net(3))
    doc["particles"][4]["position"] = list(doc["particles"][1]["position"])
    return doc


def test_a_force_density_member_with_coincident_ends_never_reaches_an_opensees_script(tmp_path):
    doc = _fd_with_coincident_ends()
    _write(tmp_path, doc)
    code, err = funicular(["export", "m.json", "-o", "net.py"], tmp_path)
    spring = next(s for s, sp in enumerate(doc["springs"]) if sorted(sp["ends"]) == [1, 4])
    assert (code, err) == (
        2,
        f"funicular: error: m.json: spring {spring}: its ends coincide (particles 1 and 4 are "
        "both at [0.0, 5.0, 0.0]): a force-density member needs a length\n",
    )
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


def test_an_opensees_export_of_a_form_where_a_spring_has_no_length_is_refused(tmp_path):
    model = chain(3)
    form = model.positions.copy()
    form[2] = form[1]
    with pytest.raises(ModelError) as caught:
        export("opensees", tmp_path / "x.py", model, form)
    assert str(caught.value) == (
        "OpenSees trusses need a length: spring 1 has its ends (particles 1 and 2) at the "
        "same point in the exported form"
    )
    assert list(tmp_path.iterdir()) == []


@settings(max_examples=30, deadline=None)
@given(
    rest=st.floats(min_value=5e-324, max_value=7.4e-155) | st.sampled_from([1e-320, 5e-324]),
    law=st.sampled_from(["stiffness", "EA"]),
    spring=st.integers(0, 2),
)
def test_a_rest_length_too_small_to_divide_by_is_refused_naming_the_spring(rest, law, spring):
    doc = model_document(chain(3))
    for sp in doc["springs"]:
        sp.pop("stiffness", None)
        sp[law] = 100.0
    doc["springs"][spring]["rest_length"] = rest
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ModelError) as caught:
            model_from_document(doc)
    assert str(caught.value) == (
        f"spring {spring}: rest length {rest:.6g} is below 7.46e-155, the smallest a length "
        "may be (a length up to 1.34e+154 divided by it overflows)"
    )


def test_the_smallest_rest_length_is_accepted_and_its_strain_stays_finite():
    from funicular._validate import LARGEST, SMALLEST
    from funicular.analysis import springs_strains

    model = chain(3, stiffness=1.0)
    positions = model.positions.copy()
    positions[1:, 0] *= 1e150
    model = model.replace(positions=positions, springs_rest_lengths=np.array([SMALLEST, 1.0, 1.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        strains = springs_strains(model, model.positions)
    assert np.isfinite(strains).all() and strains[0] > LARGEST


def test_the_remedies_of_a_model_built_empty_in_code_report_no_sag():
    from funicular.statics.remedies import subdivide_compression

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        remedy = subdivide_compression(Model())
    assert (remedy.before["height"], remedy.before["particles"]) == (0.0, 0)
