"""A tolerance above 1e-2 is refused, and no residual above it is called an equilibrium.

A relative residual of 74 (an out-of-balance force 74 times the load) is not an
equilibrium, whatever tolerance was asked for: every command that takes ``--tolerance``
refuses one above the bound before any work (exit 2, one line), the library refuses it
with ModelError, and — independently — no answer above the bound is reported converged,
verified stable or of least energy, by the solver or by the report.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from funicular import Model, solve
from funicular.cli import main
from funicular.commands._common import format_summary
from funicular.errors import ModelError
from funicular.examples import chain
from funicular.linalg import Factorizer
from funicular.solvers._newton import Problem
from funicular.solvers.static import MAX_TOLERANCE, _Result, within_bound
from funicular.statics.lengthtrue import length_true
from funicular.structure import build_structure
from funicular.sweep import plan_sweep

RESIDUAL = "a relative residual above that is not an equilibrium"
LENGTH = "a relative length error above that is not length-true"


@pytest.mark.parametrize(
    ("argv", "meaning"),
    [
        (["solve", "chain-40"], RESIDUAL),
        (["run", "chain-40"], RESIDUAL),
        (["length-true", "chain-40"], LENGTH),
        (["sweep", "chain-40", "--vary", "gravity=5,10"], RESIDUAL),
    ],
)
@pytest.mark.parametrize(("value", "shown"), [("1e308", "1e+308"), ("0.0100001", "0.0100001")])
def test_every_command_refuses_a_tolerance_above_the_bound_before_any_work(
    tmp_path, monkeypatch, capsys, argv, meaning, value, shown
):
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--tolerance", value]) == 2
    out, err = capsys.readouterr()
    assert err == f"funicular: error: --tolerance must be at most 0.01 ({meaning}), got {shown}\n"
    assert out == ""
    assert list(tmp_path.iterdir()) == []


def test_the_bound_itself_is_a_tolerance_the_commands_take():
    from funicular.cli import build_parser

    for argv in (["solve", "x"], ["length-true", "x"], ["sweep", "x"]):
        args = build_parser().parse_args([*argv, "--tolerance", "1e-2"])
        assert args.tolerance == MAX_TOLERANCE == 1e-2


def test_the_library_refuses_the_same_tolerances_with_model_error():
    message = f"tolerance must be at most 0.01 ({RESIDUAL}), got 1e+308"
    with pytest.raises(ModelError) as solved:
        solve(chain(3), tolerance=1e308)
    assert str(solved.value) == message
    with pytest.raises(ModelError) as swept:
        plan_sweep("chain-40", ["gravity=5,10"], tolerance=1e308)
    assert str(swept.value) == message
    with pytest.raises(ModelError) as lengths:
        length_true(chain(3), tolerance=0.5)
    assert str(lengths.value) == f"tolerance must be at most 0.01 ({LENGTH}), got 0.5"


def far_from_equilibrium() -> tuple[Model, _Result, np.ndarray]:
    """chain-40 drawn as a zigzag: relative residual far above the bound."""
    from funicular.examples import build

    model = build("chain-40")
    problem = Problem(model, build_structure(model.springs_ends, model.fixed))
    x = model.positions.copy()
    x[1:-1:2, 2] += 1.0  # every spring stretched at an angle: forces far beyond the weight
    return model, _Result(model, problem, Factorizer(None)), x


def test_the_solver_never_reports_converged_stable_or_least_energy_above_the_bound():
    model, result, x = far_from_equilibrium()
    claimed = result.equilibrium(
        x, True, "converged", True, "verified: the exact Hessian is positive definite"
    )
    assert claimed.relative_residual > 10
    assert (claimed.converged, claimed.stable, claimed.least_energy) == (False, False, False)
    assert claimed.reason == (
        f"not an equilibrium: relative residual {claimed.relative_residual:.3g} is above 0.01"
    )
    assert claimed.stability.startswith("not verified: not an equilibrium (relative residual")
    report = format_summary(model, claimed)
    assert report.startswith("NOT converged: not an equilibrium")
    assert "least energy: proved" not in report and "verified" not in report.replace(
        "not verified", ""
    )


def test_the_report_claims_nothing_for_an_answer_above_the_bound_from_any_route():
    model, result, x = far_from_equilibrium()
    honest = result.equilibrium(x, True, "converged", True, "verified: positive definite")
    # an answer that claims everything, however it was made (another route, a file)
    claimed = dataclasses.replace(
        honest.report, converged=True, stable=True, least_energy=True, reason="converged"
    )
    claims = dataclasses.replace(honest, report=claimed)
    report = format_summary(model, claims)
    first = report.splitlines()[0]
    assert first == (
        f"NOT converged: not an equilibrium: relative residual "
        f"{claims.relative_residual:.3g} is above 0.01"
    )
    assert "least energy" not in report
    assert within_bound(claims) == honest


def test_an_answer_within_the_bound_keeps_its_claims():
    model = chain(6)
    result = solve(model, tolerance=MAX_TOLERANCE)
    assert result.converged and result.relative_residual <= MAX_TOLERANCE
    assert within_bound(result) is result
    assert format_summary(model, result).startswith("converged: converged")
