"""Nothing lost, ever: whatever an upload or a download raises reaches the page.

An uploaded model or goals file that cannot be read (nested too deeply for the
parser, a number with more digits than Python converts, bytes that are not UTF-8,
not JSON, not a model) changes nothing, and the page hears one short message that
quotes at most a few dozen characters of the file's name and none of its content; the
server's console stays clean. An exception that is not about the input is a bug: the
page hears that the upload failed and the server logs the traceback. A download is
named after the model, made safe and short, and an export that fails says so.
"""

from __future__ import annotations

import errno
import json
import logging
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")

from funicular.errors import ModelError  # noqa: E402 - after the importorskip
from funicular.examples import chain  # noqa: E402
from funicular.io.model_file import model_document, model_from_document  # noqa: E402
from funicular.live.files import STEM_CHARS, safe_stem  # noqa: E402
from live_page import app_fixture  # noqa: E402

app = app_fixture(lambda: chain(5))


class Upload:
    """What viser hands the upload callback."""

    def __init__(self, name, content):
        self.name, self.content = name, content


class Page:
    """A client that keeps the notifications the page would show."""

    def __init__(self):
        self.notes = []

    def add_notification(self, title, body, **options):
        self.notes.append((title, body))

    def send_file_download(self, name, data, save_immediately=False):
        assert save_immediately  # one click saves it; no link lingers in a notification
        self.notes.append(("download", name))


DEEP = b"[" * 100_000 + b"]" * 100_000
UNREADABLE = [
    ("deep.json", DEEP, "not a JSON file funicular reads: nested too deeply"),
    (
        "big.json",
        b"1" * 5000,
        "not a JSON file funicular reads: a number has more than 4300 digits",
    ),
    (
        "big-in-a-model.json",
        b'{"format": "funicular-model", "version": 1, "particles": [' + b"7" * 5000 + b"]}",
        "not a JSON file funicular reads: a number has more than 4300 digits",
    ),
    ("latin1.json", b'{"name": "caf\xe9"}', "not a JSON file (not UTF-8 text: byte 13)"),
    (
        "broken.json",
        b"{not json",
        "not a JSON file (Expecting property name enclosed in double quotes: "
        "line 1 column 2 (char 1))",
    ),
]


def _open(app, panel, upload, page):
    if panel == "model":
        app.files.open_upload(upload, page)
    else:
        app.panels.goals.open_upload(upload, page)
    return "opening " if panel == "model" else "opening goals "


def _clean(capsys, caplog):
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err and "Error" not in err
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]


@pytest.mark.parametrize("panel", ["model", "goals"])
@pytest.mark.parametrize("name, content, reason", UNREADABLE, ids=[u[0] for u in UNREADABLE])
def test_an_unreadable_upload_is_one_short_message_and_changes_nothing(
    app, panel, name, content, reason, capsys, caplog
):
    before, goals = model_document(app.session.model), app.panels.goals.board.document()
    page = Page()
    prefix = _open(app, panel, Upload(name, content), page)
    assert page.notes == [("Not applied", f"{prefix}{name}: {reason}")]
    assert app.messages[-1] == f"error: {prefix}{name}: {reason}"
    assert model_document(app.session.model) == before
    assert app.panels.goals.board.document() == goals
    _clean(capsys, caplog)


@pytest.mark.parametrize("panel", ["model", "goals"])
def test_a_long_file_name_is_quoted_short(app, panel, capsys, caplog):
    page = Page()
    prefix = _open(app, panel, Upload("n" * 5000 + ".json", DEEP), page)
    ((_, body),) = page.notes
    assert body == f"{prefix}{'n' * 39}…: not a JSON file funicular reads: nested too deeply"
    _clean(capsys, caplog)


def test_a_model_error_from_a_valid_json_file_is_shown_cut_short(app, capsys, caplog):
    from funicular.live.files import failure

    doc = model_document(chain(3))
    doc["name"] = ["y" * 5000]  # the model's check quotes a few dozen characters of it
    page = Page()
    app.files.open_upload(Upload("k.json", json.dumps(doc).encode()), page)
    ((_, body),) = page.notes
    with pytest.raises(ModelError) as info:
        model_from_document(doc)
    assert body == f"opening k.json: {info.value}" and len(str(info.value)) < 80
    assert app.session.model.n_springs == 5
    # a longer message of the model's is cut to what the page shows
    assert failure(ModelError("z" * 5000), "opening k.json") == "z" * 159 + "…"
    _clean(capsys, caplog)


def test_a_bug_while_opening_an_upload_is_logged_and_the_page_hears_it_failed(
    app, monkeypatch, capsys, caplog
):
    from funicular.live import files

    def broken(doc):
        raise KeyError("springs")

    monkeypatch.setattr(files, "model_from_document", broken)
    page = Page()
    app.files.open_upload(Upload("m.json", json.dumps(model_document(chain(3))).encode()), page)
    assert page.notes == [
        (
            "Not applied",
            "opening m.json: an internal error (KeyError; the server's log has the details)",
        )
    ]
    (record,) = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert record.name == "funicular.live" and record.getMessage() == "opening m.json failed"
    assert record.exc_info[0] is KeyError
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err  # the log has it, the console's print does not
    assert app.session.model.n_springs == 5


def test_a_bug_while_loading_a_goals_file_is_logged_and_the_page_hears_it_failed(
    app, monkeypatch, caplog
):
    def broken(doc, model):
        raise TypeError("unhashable type: 'list'")

    monkeypatch.setattr(app.panels.goals.board, "load", broken)
    page = Page()
    app.panels.goals.open_upload(Upload("g.json", b"{}"), page)
    assert page.notes == [
        (
            "Not applied",
            "opening goals g.json: an internal error (TypeError; the server's log has the details)",
        )
    ]
    (record,) = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert record.exc_info[0] is TypeError


def test_an_export_of_a_model_with_a_5000_character_name_downloads_under_a_short_name(
    app, capsys, caplog
):
    model = chain(5).replace(validate=False, name="q" * 5000)
    app.open_model(model)
    page = Page()
    files = app.files.download_export("obj", page)
    name = "q" * STEM_CHARS + ".obj"
    assert list(files) == [name] and page.notes == [("download", name)]
    vertices = [line for line in files[name].decode().splitlines() if line.startswith("v ")]
    assert len(vertices) == model.n_particles
    assert app.messages[-1] == f"obj export sent: {name}"
    _clean(capsys, caplog)


def test_an_export_that_fails_says_why_in_the_page(app, monkeypatch, caplog):
    from funicular.io import exporters

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", "/tmp/x.obj")

    monkeypatch.setattr(exporters, "export", full)
    page = Page()
    assert app.files.download_export("obj", page) == {}
    assert page.notes == [("Not applied", "export obj: No space left on device")]
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]

    def bug(*args, **kwargs):
        raise AttributeError("'NoneType' object has no attribute 'faces'")

    monkeypatch.setattr(exporters, "export", bug)
    page = Page()
    assert app.files.download_export("obj", page) == {}
    assert page.notes == [
        (
            "Not applied",
            "export obj: an internal error (AttributeError; the server's log has the details)",
        )
    ]
    (record,) = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert record.exc_info[0] is AttributeError


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=300) | st.none())
def test_a_download_stem_is_a_short_safe_file_name_for_any_model_name(tmp_path_factory, name):
    stem = safe_stem(name)
    assert re.fullmatch(r"[A-Za-z0-9_]([A-Za-z0-9_.-]*[A-Za-z0-9_])?", stem)
    assert len(stem) <= STEM_CHARS

    def word(text):
        return re.sub(r"[^A-Za-z0-9_]", "", text)

    if word(name or ""):  # the name's letters, digits and underscores, in order, cut short
        assert word(name).startswith(word(stem)) and word(stem)
    else:
        assert stem == "model"
    (tmp_path_factory.mktemp("stem") / f"{stem}-standing.obj").write_bytes(b"")


def test_every_download_saves_in_one_click(app, capsys, caplog):
    page = Page()  # its send_file_download refuses a download that waits in a notification
    app.files.download_result(page)
    app.files.download_model(page)
    app.panels.goals.download(page)
    assert [kind for kind, _ in page.notes] == ["download"] * 3
    _clean(capsys, caplog)
