"""Outputs appear whole or not at all, a set of files all or none, and no file's
content contradicts its name.

An interrupted write (an error, Ctrl-C, a SIGTERM handler's exit) leaves no
hidden temporary file; a multi-file output whose second target cannot be
written touches none; the temporaries are flushed to disk before the rename.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from funicular.cli import main
from funicular.errors import ModelError
from funicular.io import atomic
from funicular.io.atomic import atomic_paths, remove_temporaries, temporaries, write_text_atomic
from funicular.model import atomic_output, write_json_atomic


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("result") / "r.json"
    assert main(["solve", "three-bar", "-o", str(path)]) == 0
    return path


def test_a_csv_pair_whose_second_file_is_a_folder_writes_nothing(result_file, tmp_path, capsys):
    (tmp_path / "x-particles.csv").mkdir()
    (tmp_path / "x.csv").write_text("old springs\n")
    assert main(["export", str(result_file), "-o", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert f"-o must name a file, but {str(tmp_path / 'x-particles.csv')!r} is a folder" in err
    assert "Traceback" not in err
    assert (tmp_path / "x.csv").read_text() == "old springs\n"
    assert _names(tmp_path) == ["x-particles.csv", "x.csv"]


def test_a_failed_second_rename_puts_the_first_target_back(tmp_path, monkeypatch):
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    first.write_text("old a")
    real = os.replace

    def replace(src, dst):
        if Path(dst) == second:
            raise OSError(28, "No space left on device")
        real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", replace)
    with pytest.raises(OSError, match="No space left"):
        with atomic_paths(first, second) as (ta, tb):
            ta.write_text("new a")
            tb.write_text("new b")
    assert first.read_text() == "old a"
    assert _names(tmp_path) == ["a.csv"]


@pytest.mark.parametrize("interruption", [KeyboardInterrupt, SystemExit, ValueError])
def test_an_interrupted_write_leaves_no_hidden_file(tmp_path, interruption):
    target = tmp_path / "big.json"
    with pytest.raises(interruption):
        with atomic_output(target) as tmp:
            Path(tmp).write_text("half")
            assert [Path(tmp)] == temporaries()
            raise interruption()
    assert _names(tmp_path) == []
    assert temporaries() == []


def test_remove_temporaries_clears_every_write_in_flight(tmp_path):
    with pytest.raises(FileNotFoundError):
        with atomic_paths(tmp_path / "a.txt", tmp_path / "b.txt") as temps:
            for tmp in temps:
                tmp.write_text("partial")
            assert sorted(remove_temporaries()) == sorted(temps)
            assert remove_temporaries() == []  # a second call finds nothing
    assert _names(tmp_path) == []


def test_a_sigterm_handler_that_calls_remove_temporaries_leaves_nothing(tmp_path):
    child = textwrap.dedent(
        """
        import signal, sys, time
        from funicular.io.atomic import atomic_output, remove_temporaries

        def stop(signum, frame):
            remove_temporaries()
            sys.exit(128 + signum)

        signal.signal(signal.SIGTERM, stop)
        with atomic_output(sys.argv[1]) as tmp:
            open(tmp, "w").write("x" * 1000)
            print("writing", flush=True)
            time.sleep(60)
        """
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")}
    proc = subprocess.Popen(
        [sys.executable, "-c", child, str(tmp_path / "out.txt")],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout.readline() == "writing\n"
        assert len(_names(tmp_path)) == 1  # the hidden temporary
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 128 + signal.SIGTERM
    finally:
        proc.kill()
        proc.wait()
    assert _names(tmp_path) == []


def test_the_temporary_is_synced_before_the_rename_and_the_folder_after(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(atomic.os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd)))
    monkeypatch.setattr(
        atomic.os, "replace", lambda a, b: (events.append("replace"), real_replace(a, b))
    )
    write_json_atomic(tmp_path / "m.json", {"a": 1})
    assert events == ["fsync", "replace", "fsync"]
    assert (tmp_path / "m.json").read_text() == '{\n "a": 1\n}\n'


def test_targets_are_checked_before_any_temporary_is_made(tmp_path):
    (tmp_path / "dir").mkdir()
    with pytest.raises(ModelError, match=r"it is a folder$"):
        write_text_atomic(tmp_path / "dir", "x")
    with pytest.raises(ModelError, match=r"folder '.*missing' does not exist$"):
        write_text_atomic(tmp_path / "missing" / "x.txt", "x")
    with pytest.raises(ModelError, match=r"^cannot write '.': not a file name$"):
        write_text_atomic("", "x")
    with pytest.raises(ModelError, match=r"twice in one output$"):
        with atomic_paths(tmp_path / "a", tmp_path / "a"):
            pass
    assert _names(tmp_path) == ["dir"]


@pytest.mark.parametrize(
    ("fmt", "name", "message"),
    [
        (
            "gltf",
            "x.glb",
            "the format 'gltf' writes .gltf files, but '{path}' has the suffix of the format "
            "'glb': name the file x.gltf or choose 'glb'",
        ),
        (
            "obj",
            "x.dxf",
            "the format 'obj' writes .obj files, but '{path}' has the suffix of the format "
            "'dxf': name the file x.obj or choose 'dxf'",
        ),
        (
            "csv",
            "x.json",
            "the format 'csv' writes .csv files, but '{path}' has the suffix of the format "
            "'compas': name the file x.csv or choose 'compas'",
        ),
    ],
)
def test_a_suffix_of_another_format_is_an_error_naming_both(
    result_file, tmp_path, capsys, fmt, name, message
):
    path = tmp_path / name
    assert main(["export", str(result_file), "--format", fmt, "-o", str(path)]) == 2
    assert message.format(path=path) in capsys.readouterr().err
    assert _names(tmp_path) == []


def test_a_suffix_no_format_uses_is_kept_and_the_suffix_alone_decides(result_file, tmp_path):
    assert main(["export", str(result_file), "--format", "obj", "-o", str(tmp_path / "x.txt")]) == 0
    assert (tmp_path / "x.txt").read_text().startswith("# funicular")
    assert main(["export", str(result_file), "-o", str(tmp_path / "y.GLB")]) == 0
    assert (tmp_path / "y.GLB").read_bytes()[:4] == b"glTF"
    assert (
        main(["export", str(result_file), "--format", "json", "-o", str(tmp_path / "z.json")]) == 0
    )
    assert _names(tmp_path) == ["x.txt", "y.GLB", "z.json"]
