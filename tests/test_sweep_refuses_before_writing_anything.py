"""A sweep that cannot run is refused before it writes anything, with the limit it broke.

An unreachable scheduler, a missing parent folder, more variants than allowed or
a variant too big to build: each is an error naming the cause (by parameter in
the library, by option on the command line), and no folder is left behind that
would make the corrected rerun refuse to start.
"""

import re

import pytest

from funicular.cli import main
from funicular.errors import ModelError, SolverError
from funicular.examples import build
from funicular.sweep import plan_sweep, run_sweep
from funicular.sweep.plan import estimate_size


def small_plan(**kwargs):
    return plan_sweep("chain-40", ["gravity=5,10"], fixed={"n": 6}, **kwargs)


def error_of(capsys) -> str:
    return capsys.readouterr().err.strip()


def test_an_unreachable_scheduler_is_refused_before_the_folder_exists(tmp_path):
    out = tmp_path / "s"
    message = "could not reach the Dask scheduler at tcp://127.0.0.1:1"
    with pytest.raises(SolverError, match=re.escape(message)):
        run_sweep(small_plan(), out, scheduler="tcp://127.0.0.1:1", connect_timeout=0.5)
    assert not out.exists()
    assert run_sweep(small_plan(), out, fmt="csv").solved == 2  # the rerun is not refused


@pytest.mark.slow
def test_the_command_with_an_unreachable_scheduler_exits_2_and_creates_no_folder(tmp_path, capsys):
    out = tmp_path / "s"
    args = ["sweep", "chain-40", "--set", "n=6", "--vary", "gravity=5,10", "-o", str(out)]
    assert main([*args, "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "could not reach the Dask scheduler at tcp://127.0.0.1:1" in error_of(capsys)
    assert not out.exists()
    assert main([*args, "--format", "csv"]) == 0


def test_a_missing_parent_folder_is_refused_not_created(tmp_path, capsys):
    out = tmp_path / "missing" / "deep" / "s"
    message = f"{out}: the folder {out.parent} does not exist; create it first"
    with pytest.raises(ModelError, match=re.escape(message)):
        run_sweep(small_plan(), out, fmt="csv")
    args = ["sweep", "chain-40", "--set", "n=6", "--vary", "gravity=5,10", "-o", str(out)]
    assert main(args) == 2
    assert error_of(capsys) == f"funicular: error: {message}"
    assert not (tmp_path / "missing").exists()


def test_a_range_of_too_many_values_is_refused_before_any_is_made(capsys):
    limit = "more than the 100000 variants a sweep may have"
    message = f"vary 'gravity=1:2:100000000000': 100000000000 values, {limit} (max_variants)"
    with pytest.raises(ModelError, match=re.escape(message)):
        plan_sweep("chain-40", ["gravity=1:2:100000000000"])
    with pytest.raises(ModelError, match=re.escape("4 values, more than the 3 variants")):
        plan_sweep("chain-40", ["gravity=1,2,3,4"], max_variants=3)
    grid = "the grid has 1000000 variants, more than the 100000 a sweep may have (max_variants)"
    with pytest.raises(ModelError, match=re.escape(grid)):
        plan_sweep("chain-40", ["gravity=1:2:1000", "stiffness_scale=1:2:1000"])
    samples = "samples 200001: more than the 200000 variants a sweep may have (max_variants)"
    with pytest.raises(ModelError, match=re.escape(samples)):
        plan_sweep(
            "chain-40", ["gravity=1:2:2"], mode="random", samples=200001, max_variants=200000
        )
    assert len(plan_sweep("chain-40", ["gravity=1,2,3"], max_variants=3).variants) == 3

    assert main(["sweep", "chain-40", "--vary", "x=1:2:100000000000"]) == 2
    assert error_of(capsys) == (
        "funicular: error: --vary 'x=1:2:100000000000': 100000000000 values, "
        f"{limit} (--max-variants)"
    )


def test_a_variant_too_big_to_build_is_refused_from_its_estimated_size(tmp_path, capsys):
    huge = (
        "the largest variant (n=100000000) would have about 1e+16 particles, "
        "more than the 1000000 one variant may have (max_particles)"
    )
    with pytest.raises(ModelError, match=re.escape(huge)):
        plan_sweep("grid-25", ["n=100000000,3"])
    with pytest.raises(ModelError, match=re.escape(huge)):
        plan_sweep("grid-25", ["gravity=5,10"], fixed={"n": 100000000})
    assert plan_sweep("grid-25", ["n=40,30"], max_particles=1600, max_springs=3120)
    with pytest.raises(ModelError, match=re.escape("about 1.6e+03 particles, more than the 1599")):
        plan_sweep("grid-25", ["n=40,30"], max_particles=1599)
    with pytest.raises(ModelError, match=re.escape("about 3.12e+03 springs, more than the 3119")):
        plan_sweep("grid-25", ["n=40,30"], max_springs=3119)
    # a product of two counts (rings x radials) grows with both
    with pytest.raises(ModelError, match=re.escape("(rings=60, radials=200) would have about")):
        plan_sweep("cone-dome", ["rings=60", "radials=200"], max_particles=10_000)
    model_file = "the model has 36 particles, more than the 10 one variant may have (max_particles)"
    with pytest.raises(ModelError, match=re.escape(model_file)):
        plan_sweep(build("grid-25", n=6, inset=1), ["gravity=5"], max_particles=10)
    with pytest.raises(ModelError, match=re.escape("max_particles must be a whole number >= 1")):
        plan_sweep("grid-25", ["n=6"], max_particles=0)

    out = tmp_path / "s"
    assert main(["sweep", "grid-25", "--vary", "n=100000000,3", "-o", str(out)]) == 2
    assert error_of(capsys) == "funicular: error: " + huge.replace(
        "(max_particles)", "(--max-particles)"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["--set", "colour=1", "--vary", "n=4,6"],
            "--set colour: grid-25 has no numeric parameter 'colour'",
        ),
        (["--set", "n=5", "--vary", "n=4,6"], "--vary n: the parameter is also given in --set"),
        (["--vary", "n=4.5"], "--vary n: must be a whole number, got 4.5"),
        (["--vary", "gravity=1:2"], "--vary 'gravity=1:2': a range is START:STOP:COUNT"),
        (["--vary", "n=6", "--chain", "0"], "--chain must be a whole number >= 1, got 0"),
        (["--vary", "n=6", "--scheduler", "cluster7"], "--scheduler 'cluster7': give tcp://"),
    ],
)
def test_the_command_names_its_options_where_the_library_names_parameters(
    tmp_path, capsys, args, message
):
    out = tmp_path / "s"
    assert main(["sweep", "grid-25", *args, "-o", str(out)]) == 2
    assert error_of(capsys).startswith(f"funicular: error: {message}")
    assert not out.exists()


def test_a_sweep_folder_asks_for_resume_true_in_the_library_and_resume_on_the_command(
    tmp_path, capsys
):
    out = tmp_path / "s"
    args = ["sweep", "chain-40", "--set", "n=6", "--vary", "gravity=5,10", "-o", str(out)]
    assert main([*args, "--format", "csv"]) == 0
    capsys.readouterr()
    with pytest.raises(ModelError, match=re.escape("pass resume=True to continue it")):
        run_sweep(small_plan(), out, fmt="csv")
    assert main([*args, "--format", "csv"]) == 2
    assert error_of(capsys) == (
        f"funicular: error: {out} already holds a sweep; pass --resume to continue it, "
        "or choose another output folder"
    )


@pytest.mark.parametrize(
    "example, values",
    [
        ("grid-25", {"n": 40}),
        ("grid-25", {"n": 7, "inset": 2}),
        ("cone-dome", {"rings": 30, "radials": 50}),
        ("chain-40", {"n": 300}),
        ("cathedral", {"bays": 6, "segments": 30}),
        ("gridshell", {"n": 45}),
        ("catenary-7", {"masses": 200}),
        ("chains", {"segments": 60}),
    ],
)
def test_the_size_estimate_matches_the_built_model(example, values):
    model = build(example, **values)
    particles, springs = estimate_size(example, values)
    assert particles == pytest.approx(model.n_particles, rel=0.01)
    assert springs == pytest.approx(model.n_springs, rel=0.01)
