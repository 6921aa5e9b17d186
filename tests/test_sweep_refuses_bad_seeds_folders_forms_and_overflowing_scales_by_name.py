"""A sweep names what is wrong: a seed, an empty -o, a corrupt form, a scale that overflows.

Each is refused with one line naming the option, the file or the variant's
parameters, and nothing is written; no NumPy or matplotlib warning reaches the
user on the way.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from funicular.cli import main
from funicular.errors import ModelError
from funicular.sweep import plan_sweep, read_journal, run_sweep

SMALL = ["chain-40", "--set", "n=6", "--vary", "gravity=5,10", "--format", "csv"]


def snapshot(folder) -> dict:
    """Every file under ``folder`` with its bytes and modification time."""
    return {
        p.relative_to(folder): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize("seed", ["-1", "-3", "1.5", "x"])
@pytest.mark.parametrize("mode", [[], ["--random", "2"]])
def test_a_seed_that_is_no_whole_number_from_zero_is_named(
    tmp_path, monkeypatch, capsys, seed, mode
):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", *SMALL, *mode, "--seed", seed]) == 2
    shown = repr(seed) if seed == "x" else seed
    assert capsys.readouterr().err == (
        f"funicular: error: --seed must be a whole number >= 0, got {shown}\n"
    )
    assert list(tmp_path.iterdir()) == []


def test_the_library_names_a_negative_seed():
    with pytest.raises(ModelError) as refused:
        plan_sweep("chain-40", ["gravity=5,10"], mode="random", samples=2, seed=-1)
    assert str(refused.value) == "seed must be a whole number >= 0, got -1"


@pytest.mark.parametrize("output", ["", "  "])
def test_an_empty_output_folder_is_refused_not_replaced_by_the_default(
    tmp_path, monkeypatch, capsys, output
):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", *SMALL, "-o", output]) == 2
    captured = capsys.readouterr()
    assert captured.err == "funicular: error: -o must name a folder, got an empty string\n"
    assert captured.out == ""
    assert list(tmp_path.iterdir()) == []  # no sweep-chain-40 either


@pytest.mark.parametrize(
    ("content", "why"),
    [
        ("objects", "it holds Python objects, and a form holds numbers only"),
        ("text", "it is not an .npz archive of arrays (reading it would unpickle Python objects)"),
        ("empty", "it is empty or cut short"),
        ("cut", "it is not a whole .npz (zip) archive"),
        ("shape", "positions are not (n, 3) numbers"),
    ],
)
def test_a_corrupt_form_on_figures_resume_is_named_and_nothing_is_written(
    tmp_path, capsys, content, why
):
    out = tmp_path / "s"
    assert main(["sweep", *SMALL, "-o", str(out)]) == 0
    form = out / "forms" / "variant-00001.npz"
    good = (out / "forms" / "variant-00000.npz").read_bytes()
    if content == "objects":
        np.savez(form, positions=np.array([object()], dtype=object), forces=[], ends=[])
    elif content == "text":
        form.write_text("garbage\n")
    elif content == "empty":
        form.write_bytes(b"")
    elif content == "cut":
        form.write_bytes(good[:100])
    else:
        np.savez(form, positions=np.zeros((3, 2)), forces=np.zeros(0), ends=np.zeros((0, 2), int))
    capsys.readouterr()
    before = snapshot(out)
    assert main(["sweep", *SMALL, "-o", str(out), "--figures", "--resume"]) == 2
    captured = capsys.readouterr()
    assert captured.err == f"funicular: error: {form}: not a variant's form: {why}\n"
    assert captured.out == ""
    assert snapshot(out) == before  # no figure, no table rewritten


def test_read_form_never_unpickles(tmp_path):
    from funicular.plots.sweep import read_form

    path = tmp_path / "f.npz"
    np.savez(path, positions=np.array([{"a": 1}], dtype=object), forces=[0.0], ends=[[0, 0]])
    with pytest.raises(ModelError, match="it holds Python objects"):
        read_form(path)


OVERFLOW = (
    "bad parameter: rest_length_scale=1e+300, stiffness_scale=1e-300: its hanging form could "
    "reach 1.54e+301 (rest lengths 1e+301 in all, stretch under the load up to 5.36e+300): "
    "the solver squares it, and beyond 1.34e+154 that overflows"
)


def test_scales_whose_form_overflows_are_refused_by_name_without_a_warning(tmp_path, capsys):
    out = tmp_path / "s"
    argv = ["sweep", "chain-40", "--vary", "rest_length_scale=1e300", "--vary"]
    argv += ["stiffness_scale=1e-300", "--format", "csv", "-o", str(out), "--figures"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(argv) == 1
    assert [str(w.message) for w in caught] == []
    assert f"  variant 0: {OVERFLOW}\n" in capsys.readouterr().out
    (row,) = read_journal(out / "rows.jsonl").values()
    assert row["error"] == OVERFLOW and not row["converged"]


def test_a_random_range_wider_than_floating_point_is_refused(tmp_path, capsys):
    argv = ["sweep", "chain-40", "--random", "3", "--vary", "support.0.x=-1.7e308:1.7e308:3"]
    assert main([*argv, "-o", str(tmp_path / "s")]) == 2
    assert capsys.readouterr().err == (
        "funicular: error: --vary support.0.x: the range from -1.7e+308 to 1.7e+308 is wider "
        "than a floating-point number holds: random draws need a finite width\n"
    )
    assert list(tmp_path.iterdir()) == []


def test_a_library_sweep_of_overflowing_scales_records_the_refusal(tmp_path):
    plan = plan_sweep("chain-40", ["rest_length_scale=1e300", "stiffness_scale=1e-300"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = run_sweep(plan, tmp_path / "s", fmt="csv")
    assert [str(w.message) for w in caught] == []
    assert report.rows[0]["error"] == OVERFLOW
