"""*Save to file* writes the current model to the file it came from, and only there.

After *Open* of an example or of an uploaded file the current model has no
file: Save is off, pressing it anyway writes nothing and says why, and the
file first opened keeps its contents byte for byte.
"""

from __future__ import annotations

import json

import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")

from viser import UploadedFile  # noqa: E402

from funicular.examples import chain  # noqa: E402
from funicular.io.model_file import model_document, read_model, write_model
from funicular.live.access import markdown_literal  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402


def _press(button):
    button.value = True  # what a click in the page does


@pytest.fixture
def opened(tmp_path):
    path = tmp_path / "net.json"
    write_model(path, chain(6))
    live = LiveApp(read_model(path), port=0, start=False, source=path)
    yield live, path
    live.stop()


def _set_mass(live, i, mass):
    live.selection.select(i)
    live.panels.selection.mass_number.value = mass
    _press(live.panels.selection.mass_button)


def test_save_writes_the_edited_model_and_says_where(opened):
    live, path = opened
    assert not live.panels.model.save_button.disabled
    assert markdown_literal(str(path.resolve())) in live.panels.model.source_md.content
    _set_mass(live, 3, 9.0)
    _press(live.panels.model.save_button)
    assert read_model(path).masses[3] == 9.0
    assert live.messages[-1] == f"saved to {path.resolve()}"


@pytest.mark.parametrize("how", ["example", "upload"])
def test_after_opening_another_model_save_writes_nothing(opened, how):
    live, path = opened
    original = path.read_bytes()
    if how == "example":
        live.panels.model.model_dd.value = "chain-40"
        label = "example chain-40"
    else:
        doc = json.dumps(model_document(chain(9))).encode()
        live.files.open_upload(UploadedFile("other.json", doc))
        label = "other.json"
    assert live.session.model.n_springs != 6
    assert live.panels.model.save_button.disabled and live.files.source is None
    assert "has no model file to save to" in live.panels.model.source_md.content
    _set_mass(live, 2, 5.0)
    assert live.files.save_model() is None  # what a click on the (disabled) button would run
    assert path.read_bytes() == original
    assert live.messages[-1] == (
        f"error: {label} has no model file to save to (only a model opened from a model "
        "file has); use Download model JSON"
    )


def test_a_model_from_an_example_has_nothing_to_save_to():
    with LiveApp(chain(4), port=0, start=False) as live:
        assert live.panels.model.save_button.disabled and live.files.save_model() is None
        assert "this model has no model file to save to" in live.messages[-1]


def test_a_save_that_cannot_write_says_so_and_keeps_the_viewer(opened, tmp_path):
    live, path = opened
    path.unlink()
    path.mkdir()  # the file became a folder: the rename onto it fails
    assert live.files.save_model() is None
    assert live.messages[-1].startswith(f"error: saving {path.resolve()}: ")
    assert path.is_dir() and list(path.iterdir()) == []
    assert not [p for p in tmp_path.iterdir() if p.name != "net.json"]  # no temporary left
