"""A target the user cannot write is refused with the reason; a replaced file keeps
its permission bits.

The rename that makes a write atomic would go around a read-only file (and
put a new file's mode in its place), so the mode bits are read before any
work: a ``chmod 444`` file, or a folder without write permission, is refused
for the superuser too, where :func:`os.access` says yes to everything. The
viewer's *Save to file* goes through the same plan.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from funicular.cli import main
from funicular.errors import ModelError
from funicular.examples import build
from funicular.io.model_file import read_model, write_model
from funicular.model import write_json_atomic


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_model(tmp_path / "m.json", build("three-bar"))
    assert main(["solve", "m.json", "-o", "r.json"]) == 0
    assert main(["example", "three-bar", "-o", "model.json"]) == 0
    return tmp_path


@pytest.mark.parametrize(
    ("argv", "target", "flag"),
    [
        (["solve", "m.json", "-o", "r.json"], "r.json", "-o/--output"),
        (["example", "three-bar", "-o", "model.json"], "model.json", "-o"),
        (["export", "r.json", "-f", "obj", "-o", "r.obj"], "r.obj", "-o"),
        (["simulate", "m.json", "-o", "r.json"], "r.json", "-o/--output"),
    ],
)
def test_a_read_only_target_is_refused_even_for_the_superuser(folder, capsys, argv, target, flag):
    if not (folder / target).exists():
        assert main(argv) == 0
    os.chmod(folder / target, 0o444)
    before = (folder / target).read_bytes()
    capsys.readouterr()
    assert main([*argv, "--overwrite"]) == 2
    out, err = capsys.readouterr()
    assert err == (
        f"funicular: error: {flag} must be a file you can write, but {target!r} is read-only "
        "(mode 0444)\n"
    )
    assert "converged" not in out
    assert (folder / target).read_bytes() == before and _mode(folder / target) == 0o444


def test_a_read_only_folder_is_refused_before_solving_and_named(folder, capsys):
    (folder / "ro").mkdir()
    os.chmod(folder / "ro", 0o555)
    assert main(["run", "m.json", "-o", "ro"]) == 2
    out, err = capsys.readouterr()
    assert err == (
        "funicular: error: -o/--output must be a folder you can write, but 'ro' is read-only "
        "(mode 0555)\n"
    )
    assert out == ""  # before the model was solved
    assert main(["solve", "m.json", "-o", "ro/r.json"]) == 2
    assert capsys.readouterr().err == (
        "funicular: error: -o/--output must be in a folder you can write, but 'ro' is "
        "read-only (mode 0555) (for 'ro/r.json')\n"
    )
    assert main(["run", "m.json", "-o", "ro/new"]) == 2
    assert "'ro' is read-only (mode 0555) (for 'ro/new')" in capsys.readouterr().err
    assert list((folder / "ro").iterdir()) == []


def test_a_read_only_file_inside_run_s_folder_is_refused(folder, capsys):
    assert main(["run", "m.json", "--no-figures", "-o", "out"]) == 0
    os.chmod(folder / "out" / "standing.json", 0o444)
    capsys.readouterr()
    assert main(["run", "m.json", "--no-figures", "-o", "out"]) == 2
    out, err = capsys.readouterr()
    assert err == (
        "funicular: error: -o 'out' holds standing.json, which is read-only (mode 0444)\n"
    )
    assert "converged" not in out


@pytest.mark.parametrize(
    ("argv", "targets"),
    [
        (["solve", "m.json", "-o", "r.json"], ["r.json"]),
        (["export", "r.json", "-o", "t.csv"], ["t.csv", "t-particles.csv"]),
        (["run", "m.json", "--no-figures", "-o", "out"], ["out/result.json", "out/standing.json"]),
        (["example", "three-bar", "-o", "model.json"], ["model.json"]),
    ],
)
def test_a_replaced_file_keeps_its_permission_bits(folder, capsys, argv, targets):
    assert main(argv) == 0
    modes = [0o600, 0o640, 0o604][: len(targets)]
    for target, mode in zip(targets, modes, strict=False):
        os.chmod(folder / target, mode)
        (folder / target).write_bytes((folder / target).read_bytes().replace(b"\n", b"\n\n", 1))
    assert main(argv) == 0
    for target, mode in zip(targets, modes, strict=False):
        assert _mode(folder / target) == mode
        assert b"\n\n" not in (folder / target).read_bytes()[:200]  # replaced


def test_a_new_file_gets_a_normal_file_s_mode(folder):
    umask = os.umask(0o022)
    try:
        assert main(["solve", "m.json", "-o", "new.json"]) == 0
    finally:
        os.umask(umask)
    assert _mode(folder / "new.json") == 0o644


def test_the_library_writers_refuse_a_read_only_file_too(tmp_path):
    target = tmp_path / "m.json"
    write_json_atomic(target, {"a": 1})
    os.chmod(target, 0o444)
    with pytest.raises(
        ModelError, match=r"^cannot write '.*m\.json': it is read-only \(mode 0444\)$"
    ):
        write_json_atomic(target, {"a": 2})
    assert target.read_text() == '{\n "a": 1\n}\n'
    os.chmod(target, 0o640)
    write_json_atomic(target, {"a": 3})
    assert _mode(target) == 0o640 and "3" in target.read_text()


# ------------------------------------------------------------------ the viewer's Save to file


@pytest.fixture
def opened(tmp_path):
    pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")
    from funicular.examples import chain
    from funicular.live.app import LiveApp

    path = tmp_path / "net.json"
    write_model(path, chain(6))
    live = LiveApp(read_model(path), port=0, start=False, source=path)
    yield live, path
    live.stop()


def test_save_refuses_a_read_only_model_file_and_says_why(opened):
    live, path = opened
    os.chmod(path, 0o444)
    before = path.read_bytes()
    assert live.files.save_model() is None
    assert live.messages[-1] == f"error: saving {path.resolve()}: it is read-only (mode 0444)"
    assert path.read_bytes() == before and _mode(path) == 0o444
    assert sorted(p.name for p in path.parent.iterdir()) == ["net.json"]


def test_save_keeps_the_model_file_s_permissions(opened):
    live, path = opened
    os.chmod(path, 0o600)
    live.session.set_mass(2, 7.0)
    live.session.flush()
    assert live.files.save_model() == path.resolve()
    assert _mode(path) == 0o600
    assert b"7.0" in path.read_bytes()


def test_save_refuses_a_file_that_is_no_longer_a_model(opened):
    live, path = opened
    assert main(["solve", str(path), "-o", str(path.parent / "r.json")]) == 0
    os.replace(path.parent / "r.json", path)  # the model file became a result meanwhile
    before = path.read_bytes()
    assert live.files.save_model() is None
    assert live.messages[-1] == (
        f"error: saving {path.resolve()}: it is a funicular result file, not a model file"
    )
    assert path.read_bytes() == before
