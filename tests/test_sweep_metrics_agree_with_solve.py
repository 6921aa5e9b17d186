"""A sweep row says what ``funicular solve`` and the exact chain say of the same variant."""

import math

import numpy as np
import pytest

from funicular.analysis import load_path, springs_forces
from funicular.cli import main
from funicular.io.model_file import write_model
from funicular.io.result import read_result
from funicular.sweep import METRICS, plan_sweep, run_sweep, variant_model
from oracles import discrete_elastic_chain

G = 9.81


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory):
    plan = plan_sweep(
        "grid-25", ["rest_length_scale=1.0:1.1:3"], fixed={"n": 7, "inset": 1}, chain=3
    )
    directory = tmp_path_factory.mktemp("grid")
    return plan, run_sweep(plan, directory / "s", results=True, fmt="csv"), directory


def solve_with_the_command(plan, variant, directory):
    model_file = directory / f"variant-{variant}.json"
    result_file = directory / f"variant-{variant}-result.json"
    write_model(model_file, variant_model(plan, variant))
    assert main(["solve", str(model_file), "-o", str(result_file)]) == 0
    return read_result(result_file)


@pytest.mark.parametrize("variant", [0, 1, 2])
def test_row_matches_funicular_solve(grid_sweep, variant):
    plan, report, directory = grid_sweep
    row = report.rows[variant]
    model, positions, doc = solve_with_the_command(plan, variant, directory)
    forces = np.array([s["force"] for s in doc["springs"]])
    reactions = np.array([p["reaction"] for p in doc["particles"]])
    expected = {
        "converged": doc["converged"],
        "max_tension": forces.max(initial=0.0),
        "max_compression": -forces.min(initial=0.0),
        "load_path": load_path(model, positions),
        "total_length": np.sum([s["length"] for s in doc["springs"]]),
        "reaction_z": reactions[:, 2].sum(),
        "max_reaction": np.linalg.norm(reactions, axis=1).max(),
        "sag": positions[model.fixed[:, 2], 2].mean() - positions[:, 2].min(),
        "n_tension": int((forces > 0).sum()),
        "n_compression": int((forces < 0).sum()),
        "energy": doc["energy"],
    }
    if not row["warm_start"]:
        # solved from the drawn form like the command: the same numbers, bit for bit
        # (sums over many terms only to round-off: their order of summation may differ)
        sums = ("total_length", "reaction_z", "sag")
        exact = {k: v for k, v in expected.items() if k not in sums}
        assert {k: row[k] for k in exact} == exact
        for key in sums:
            assert row[key] == pytest.approx(expected[key], rel=1e-13), key
        assert row["iterations"] == doc["iterations"]
    else:
        # from the neighbour's form: the same equilibrium, to the solver's tolerance
        for key, value in expected.items():
            assert row[key] == pytest.approx(value, rel=1e-6, abs=1e-9), key
    assert row["reaction_z"] == pytest.approx(-model.external_forces[:, 2].sum(), rel=1e-9)


def test_result_files_of_the_sweep_hold_the_rows_forms(grid_sweep):
    plan, report, _ = grid_sweep
    for row in report.rows:
        model, positions, doc = read_result(
            report.directory / "results" / f"variant-{row['variant']:05d}.json"
        )
        assert doc["sweep_variant"] == row["variant"]
        assert load_path(model, positions) == row["load_path"]
        assert doc["iterations"] == row["iterations"]
        np.testing.assert_array_equal(
            springs_forces(model, positions), [s["force"] for s in doc["springs"]]
        )


def test_warm_starts_save_iterations(grid_sweep):
    rows = grid_sweep[1].rows
    assert [r["warm_start"] for r in rows] == [False, True, True]
    assert max(r["iterations"] for r in rows[1:]) < rows[0]["iterations"]


def test_chain_metrics_match_the_exact_discrete_chain(tmp_path):
    n, span, mass, k = 8, 10.0, 1.5, 2e3
    plan = plan_sweep(
        "chain-40",
        ["rest_length_scale=1.0:1.3:4"],
        fixed={"n": n, "rest_length": 1.5, "mass": mass, "stiffness": k},
    )
    report = run_sweep(plan, tmp_path / "s", fmt="csv")
    for row in report.rows:
        a = 1.5 * row["rest_length_scale"]
        nodes, H, V1 = discrete_elastic_chain(n, a, k, mass * G, span, 0.0)
        V = V1 - mass * G * np.arange(n)
        T = np.hypot(H, V)
        lengths = a + T / k
        assert row["converged"]
        assert row["max_tension"] == pytest.approx(T.max(), rel=1e-8)
        assert row["sag"] == pytest.approx(-nodes[:, 1].min(), rel=1e-8)
        assert row["rise"] == pytest.approx(0.0, abs=1e-12)
        assert row["total_length"] == pytest.approx(lengths.sum(), rel=1e-10)
        assert row["load_path"] == pytest.approx(np.sum(T * lengths), rel=1e-8)
        assert row["max_thrust"] == pytest.approx(H, rel=1e-8)
        assert row["reaction_z"] == pytest.approx((n - 1) * mass * G, rel=1e-8)  # tolerance 1e-9
        assert (row["n_tension"], row["n_compression"], row["n_slack"]) == (n, 0, 0)
    # longer rest lengths hang deeper and pull less
    sags = [r["sag"] for r in report.rows]
    assert sags == sorted(sags) and report.rows[0]["max_thrust"] > report.rows[-1]["max_thrust"]


def test_every_metric_is_a_column_of_the_right_type(grid_sweep):
    row = grid_sweep[1].rows[0]
    kinds = {"bool": bool, "int": int, "float": float, "str": str}
    for name, (kind, _) in METRICS.items():
        assert isinstance(row[name], kinds[kind]), name
        if kind == "float":
            assert math.isfinite(row[name]), name
