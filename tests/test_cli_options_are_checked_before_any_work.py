"""Bad option values are refused up front: exit 2, one line naming the option, nothing written.

The option types of ``commands/_common.py`` check numbers (finite, positive,
whole) and output paths (not empty, not a folder, in an existing folder, with
the suffix the command writes); each case below printed a traceback, wrote
nothing without a word, or wrote a file under another name before.
"""

from __future__ import annotations

import pytest

from funicular.cli import main
from funicular.examples import MAX_PARTICLES

MISSING = "must be in an existing folder, but 'missing' does not exist"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["solve", "three-bar", "--tolerance", "nan"],
            "--tolerance must be a finite number > 0, got nan",
        ),
        (
            ["solve", "three-bar", "--tolerance", "inf"],
            "--tolerance must be a finite number > 0, got inf",
        ),
        (
            ["solve", "three-bar", "--tolerance", "0"],
            "--tolerance must be a finite number > 0, got 0.0",
        ),
        (
            ["solve", "three-bar", "--tolerance", "-1"],
            "--tolerance must be a finite number > 0, got -1.0",
        ),
        (["solve", "three-bar", "--tolerance", "x"], "--tolerance must be a number, got 'x'"),
        (
            ["solve", "three-bar", "--max-iterations", "-5"],
            "--max-iterations must be a whole number >= 1, got -5",
        ),
        (
            ["solve", "three-bar", "--max-iterations", "0"],
            "--max-iterations must be a whole number >= 1, got 0",
        ),
        (
            ["solve", "three-bar", "--max-iterations", "2.5"],
            "--max-iterations must be a whole number >= 1, got 2.5",
        ),
        (["solve", "three-bar", "-o", ""], "-o/--output must name a file, got an empty string"),
        (["solve", "three-bar", "-o", "."], "-o/--output must name a file, but '.' is a folder"),
        (["solve", "three-bar", "-o", "r.txt"], "-o/--output must end in .json, got 'r.txt'"),
        (
            ["solve", "three-bar", "-o", "missing/r.json"],
            f"-o/--output {MISSING} (for 'missing/r.json'; funicular does not create folders)",
        ),
        (
            ["statics", "three-bar", "--plot", "p.txt"],
            "--plot must end in .png, .svg or .pdf, got 'p.txt'",
        ),
        (["statics", "three-bar", "--plot", "p"], "--plot must end in .png, .svg or .pdf, got 'p'"),
        (
            ["statics", "three-bar", "--plot", "missing/p.png"],
            f"--plot {MISSING} (for 'missing/p.png'; funicular does not create folders)",
        ),
        (
            ["statics", "three-bar", "--plot", "p.png", "--states", "p.png"],
            "--plot and --states name the same file 'p.png'",
        ),
        (
            ["statics", "three-bar", "--lengthen", "CD=inf"],
            "--lengthen wants MEMBER=DL with DL a finite number, got 'CD=inf'",
        ),
        (
            ["buckling", "three-bar", "--section", "*=EI:2", "--plot", "b.gif"],
            "--plot must end in .png, .svg or .pdf, got 'b.gif'",
        ),
        (
            ["remedy", "three-bar", "--subdivide", "--max-rounds", "0"],
            "--max-rounds must be a whole number >= 1, got 0",
        ),
        (
            ["remedy", "three-bar", "--subdivide", "-o", "."],
            "-o/--output must name a file, but '.' is a folder",
        ),
        (
            ["length-true", "catenary-7", "--tolerance", "-1"],
            "--tolerance must be a finite number > 0, got -1.0",
        ),
        (
            ["length-true", "catenary-7", "--lengths", "scale:-2"],
            "--lengths scale:F needs a finite number > 0, got 'scale:-2'",
        ),
        (
            ["simulate", "chain-40", "--record-every", "0"],
            "--record-every must be a whole number >= 1, got 0",
        ),
        (
            ["simulate", "chain-40", "--gif", "missing/x.gif"],
            f"--gif {MISSING} (for 'missing/x.gif'; funicular does not create folders)",
        ),
        (
            ["simulate", "chain-40", "-o", "r.json", "--record", "r.json"],
            "--record must end in .npz, got 'r.json'",
        ),
        (["example", "grid-25", "-o", ""], "-o must name a file, got an empty string"),
        (["example", "grid-25", "-o", "m.txt"], "-o must end in .json, got 'm.txt'"),
        (
            ["example", "grid-25", "--n", "1e9"],
            "the example would have more than 1,000,000,000,000 particles and more than "
            f"1,000,000,000,000 springs; examples are bounded to {MAX_PARTICLES:,} particles",
        ),
        (
            ["example", "chain-40", "--n", "1e7"],
            "the example would have 10,000,001 particles and 10,000,000 springs; "
            f"examples are bounded to {MAX_PARTICLES:,} particles",
        ),
        (
            ["example", "cone-dome", "--rings", "100000"],
            "the example would have 1,600,001 particles and 3,199,984 springs",
        ),
        (
            ["example", "cathedral", "--segments", "1000000"],
            "the example would have 5,000,005 particles and 5,000,000 springs; examples are "
            f"bounded to {MAX_PARTICLES:,} particles and 4,000,000 springs",
        ),
        (
            ["run", "three-bar", "--max-iterations", "0"],
            "--max-iterations must be a whole number >= 1, got 0",
        ),
        (
            ["run", "grid-25", "--n", "4", "-o", ""],
            "-o/--output must name a folder, got an empty string",
        ),
        (
            ["solve", "three-bar", "-o", "model.json/r.json"],
            "-o/--output must be in an existing folder, but 'model.json' is a file",
        ),
        (
            ["run", "three-bar", "-o", "missing/deep"],
            f"-o/--output {MISSING} (for 'missing/deep'; funicular does not create folders)",
        ),
    ],
)
def test_bad_option_exits_2_with_one_line_and_writes_nothing(
    tmp_path, monkeypatch, capsys, argv, message
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "model.json").write_text("{}")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"funicular: error: {message}"), err
    assert err.count("\n") == 1
    assert [p.name for p in tmp_path.iterdir()] == ["model.json"]


def test_a_file_in_the_way_of_run_s_folder_is_refused(tmp_path, capsys):
    (tmp_path / "out").write_text("mine")
    assert main(["run", "three-bar", "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    path = str(tmp_path / "out")
    assert err == f"funicular: error: -o/--output must be a folder, but {path!r} is a file\n"
    assert (tmp_path / "out").read_text() == "mine"


def test_example_help_lists_the_parameters_instead_of_failing(capsys):
    assert main(["example", "grid-25", "--help"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("grid-25: 25×25 squares hung at four nodes")
    assert out[1] == "parameters (default):"
    flags = {line.split()[0]: line.split()[1] for line in out[2:]}
    assert flags["--n"] == "26" and flags["--stiffness"] == "10000.0" and "--inset" in flags


def test_run_help_after_an_example_lists_its_parameters(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "chain-40", "-h"]) == 0
    out = capsys.readouterr().out
    assert "--rest-length" in out and out.rstrip().endswith(
        "run's own options: funicular run --help"
    )
    assert list(tmp_path.iterdir()) == []


def test_run_reads_its_options_among_the_example_parameters(tmp_path, capsys):
    out = tmp_path / "grid"
    argv = ["run", "grid-25", "--n", "6", "--inset", "1", "--no-figures", "-o", str(out)]
    assert main([*argv, "--tolerance=1e-10", "--max-iterations", "50"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["result.json", "standing.json"]
    assert "relative residual" in capsys.readouterr().out
