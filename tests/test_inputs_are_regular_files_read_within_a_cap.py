"""Every input file is a regular file, read up to a stated size, by one reader.

A model, result, goals or drawing named by something that is not a regular
file (an empty name, a folder, a FIFO, ``/dev/zero``) is refused at once,
without blocking and without reading; a file over its kind's limit is refused
from its size, and one whose size says nothing (``/proc``) after at most one
byte more than the limit. Exit 2, one line naming the file, nothing written.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_process import funicular
from funicular.cli import main
from funicular.errors import ModelError
from funicular.io.reading import GOALS_LIMIT, MODEL_LIMIT, read_bytes, read_text


def _refused(argv: list[str], folder: Path, message: str) -> None:
    before = sorted(p.name for p in folder.iterdir())
    code, err = funicular(argv, folder)
    assert (code, err) == (2, f"funicular: error: {message}\n")
    assert sorted(p.name for p in folder.iterdir()) == before


def test_an_empty_model_name_is_refused_as_such(tmp_path):
    _refused(["solve", "", "-o", "r.json"], tmp_path, "MODEL must name a file, got an empty string")


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    os.mkfifo(tmp_path / "pipe.json")
    _refused(
        ["solve", "pipe.json", "-o", "r.json"],
        tmp_path,
        "cannot read model or result file 'pipe.json': it is a FIFO (a pipe), not a regular file",
    )


def test_an_endless_device_is_refused_without_reading_it(tmp_path):
    _refused(
        ["export", "/dev/zero", "-o", "x.obj"],
        tmp_path,
        "cannot read model or result file '/dev/zero': it is a character device, "
        "not a regular file",
    )


def test_a_folder_is_refused_in_words(tmp_path):
    (tmp_path / "models.json").mkdir()
    _refused(
        ["solve", "models.json"],
        tmp_path,
        "cannot read model or result file 'models.json': it is a folder",
    )


def test_a_model_file_over_the_limit_is_refused_from_its_size(tmp_path):
    with open(tmp_path / "huge.json", "wb") as fh:  # sparse: no byte of it is stored
        fh.truncate(MODEL_LIMIT + 1)
    _refused(
        ["solve", "huge.json", "-o", "r.json"],
        tmp_path,
        "cannot read model or result file 'huge.json': it holds 1,073,741,825 bytes, more "
        "than the 1 GiB a model or result file may hold",
    )


def test_a_goals_file_over_its_smaller_limit_is_refused_from_its_size(tmp_path):
    with open(tmp_path / "huge-goals.json", "wb") as fh:  # sparse: no byte of it is stored
        fh.truncate(GOALS_LIMIT + 1)
    _refused(
        ["optimize", "three-bar", "--goals", "huge-goals.json", "-o", "r.json"],
        tmp_path,
        "cannot read goals file 'huge-goals.json': it holds 67,108,865 bytes, more than the "
        "64 MiB a goals file may hold",
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["import", "/dev/zero", "--format", "obj", "-o", "m.json"],
            "cannot read OBJ file '/dev/zero': it is a character device, not a regular file",
        ),
        (
            ["import", "/dev/zero", "--format", "dxf", "-o", "m.json"],
            "cannot read DXF file '/dev/zero': it is a character device, not a regular file",
        ),
        (
            ["import", "/dev/zero", "--format", "compas", "-o", "m.json"],
            "cannot read COMPAS JSON file '/dev/zero': it is a character device, "
            "not a regular file",
        ),
        (
            ["optimize", "three-bar", "--goals", "/dev/zero", "-o", "r.json"],
            "cannot read goals file '/dev/zero': it is a character device, not a regular file",
        ),
        (
            ["import", "", "--format", "obj", "-o", "m.json"],
            "cannot read OBJ file '': the name is empty",
        ),
    ],
)
def test_drawings_and_goals_go_through_the_same_reader(
    tmp_path, capsys, monkeypatch, argv, message
):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert capsys.readouterr().err == f"funicular: error: {message}\n"
    assert list(tmp_path.iterdir()) == []


def test_a_fifo_drawing_is_refused_without_blocking(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    os.mkfifo(tmp_path / "net.obj")
    assert main(["import", "net.obj", "-o", "m.json"]) == 2
    assert capsys.readouterr().err == (
        "funicular: error: cannot read OBJ file 'net.obj': it is a FIFO (a pipe), "
        "not a regular file\n"
    )
    assert [p.name for p in tmp_path.iterdir()] == ["net.obj"]


def test_a_file_whose_size_says_nothing_is_read_up_to_one_byte_over_the_limit():
    status = Path("/proc/self/status")
    assert status.stat().st_size == 0 and len(status.read_bytes()) > 10
    with pytest.raises(ModelError) as caught:
        read_bytes(status, "status", limit=10)
    assert str(caught.value) == (
        "cannot read status file '/proc/self/status': it holds more than the 10 bytes a "
        "status file may hold"
    )


@settings(max_examples=40, deadline=None)
@given(content=st.binary(max_size=300), limit=st.integers(0, 400))
def test_a_regular_file_is_read_whole_exactly_when_it_fits_the_limit(
    tmp_path_factory, content, limit
):
    path = tmp_path_factory.mktemp("read") / "f.json"
    path.write_bytes(content)
    if len(content) <= limit:
        assert read_bytes(path, "model", limit) == content
    else:
        with pytest.raises(ModelError) as caught:
            read_bytes(path, "model", limit)
        assert str(caught.value) == (
            f"cannot read model file {str(path)!r}: it holds {len(content):,} bytes, more "
            f"than the {limit} bytes a model file may hold"
        )


def test_text_that_is_not_utf8_is_named_by_its_first_bad_byte(tmp_path):
    (tmp_path / "m.json").write_bytes(b'{"name": "caf\xe9"}')
    with pytest.raises(ModelError) as caught:
        read_text(tmp_path / "m.json", "model")
    assert str(caught.value) == (
        f"cannot read model file {str(tmp_path / 'm.json')!r}: it is not UTF-8 text "
        "(byte 0xe9 at offset 13)"
    )
