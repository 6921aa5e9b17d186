"""A variant that cannot settle, or has a bad parameter, is one failed row, not a failed sweep."""

import numpy as np

from funicular.cli import main
from funicular.examples import chain
from funicular.io.model_file import write_model
from funicular.sweep import plan_sweep, read_table, run_sweep


def strut_chain():
    """Compression-only springs: unloaded it rests; under gravity it has no equilibrium."""
    m = chain(6, rest_length=2.0)
    return m.replace(springs_behavior=["compression_only"] * m.n_springs)


def test_a_variant_with_no_equilibrium_is_recorded_and_the_next_still_solved(tmp_path):
    plan = plan_sweep(strut_chain(), ["gravity=0,9.81,0"], chain=3)
    report = run_sweep(plan, tmp_path / "s", fmt="csv")
    rest, falls, rest_again = report.rows
    assert rest["converged"] and rest["error"] == ""
    assert not falls["converged"] and falls["error"] == ""
    assert falls["reason"].startswith("diverged") or "no equilibrium" in falls["reason"]
    assert falls["warm_start"] is False  # the warm start failed, so it was redone from the drawing
    assert rest_again["converged"] and not rest_again["warm_start"]  # no converged neighbour
    assert read_table(report.table) == report.rows
    assert report.failed == [falls]


def test_a_bad_value_is_recorded_with_its_reason(tmp_path):
    plan = plan_sweep(chain(4), ["stiffness_scale=1,0,2"], chain=3)
    report = run_sweep(plan, tmp_path / "s", fmt="csv")
    good, bad, after = report.rows
    assert good["converged"] and after["converged"]
    assert bad["error"] == "bad parameter: stiffness_scale=0.0: a scale must be > 0"
    assert not bad["converged"] and np.isnan(bad["load_path"]) and bad["iterations"] is None
    assert not after["warm_start"]  # its neighbour was never solved


def test_a_builder_value_out_of_range_fails_only_its_variant(tmp_path):
    plan = plan_sweep("grid-25", ["n=6,1,7"], fixed={"inset": 1})
    report = run_sweep(plan, tmp_path / "s", fmt="csv")
    assert [r["converged"] for r in report.rows] == [True, False, True]
    assert report.rows[1]["error"].startswith("bad parameter: n=1: ")


def test_command_exits_1_when_some_variant_failed_and_names_it(tmp_path, capsys):
    model = tmp_path / "struts.json"
    write_model(model, strut_chain())
    out = tmp_path / "s"
    code = main(
        ["sweep", str(model), "--vary", "gravity=0,9.81", "-o", str(out), "--format", "csv"]
    )
    text = capsys.readouterr().out
    assert code == 1
    assert "1 converged, 1 not converged, 0 failed" in text
    assert "  variant 1: " in text
    assert len(read_table(out / "table.csv")) == 2


def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "s"
    code = main(["sweep", "grid-25", "--vary", "colour=1:2:2", "-o", str(out)])
    assert code == 2
    assert "funicular: error: --vary colour: unknown parameter 'colour'" in capsys.readouterr().err
    assert not out.exists()
