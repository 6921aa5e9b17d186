"""No equilibrium, round-off, iteration bounds: the solver stops and says why; it never hangs."""

import numpy as np
import pytest

from funicular import ModelBuilder, solve
from funicular.examples import chain, grid
from funicular.io.model_file import write_model


def test_an_unsupported_part_is_named_and_nothing_is_iterated():
    m = ModelBuilder.from_model(chain(4, rest_length=1.0, span=4.0, stiffness=1e3))
    # a second chain hanging from nothing
    a = m.add_particle([0, 5, 0])
    b = m.add_particle([1, 5, 0])
    m.add_spring(a, b, stiffness=1e3)
    result = solve(m.build())
    assert not result.converged
    assert result.iterations == 0
    assert result.unsupported == (a, b)
    assert result.reason == (
        "no equilibrium: 2 particles (5, 6) restrained in no z direction under a net load "
        "[0.0, 0.0, -19.62] — they fall forever"
    )


def test_a_part_held_sideways_only_still_falls():
    m = ModelBuilder()
    a = m.add_particle([0, 0, 0], fixed="xy")
    b = m.add_particle([1, 0, 0])
    m.add_spring(a, b, stiffness=10.0)
    result = solve(m.build())
    assert not result.converged and result.unsupported == (0, 1)
    assert "restrained in no z direction" in result.reason


def test_the_iteration_bound_is_respected_and_reported():
    result = solve(grid(10, inset=2, stiffness=1e4), max_iterations=3)
    assert not result.converged
    assert result.iterations <= 3
    assert result.reason == "not converged within 3 iterations"
    # one entry per iteration, plus one at the end of each stiffness-continuation stage
    assert len(result.history) <= 3 + 12


@pytest.mark.parametrize("ratio", [1e-2, 1e0, 1e2, 1e4, 1e6, 1e8])
def test_chains_converge_for_stiffness_over_weight_from_1e_minus_2_to_1e8(ratio):
    n, span = 20, 10.0
    weight = 9.81 * (n - 1)
    a = 1.2 * span / n
    model = chain(n, rest_length=a, span=span, stiffness=ratio * weight / a)
    result = solve(model)
    # forces k (l - L) carry a round-off of k·eps·span: beyond k·L/W ~ 1e5 that floor
    # exceeds 1e-9 of the weight, and the solver must say so rather than claim convergence
    floor = np.finfo(float).eps * ratio * weight / a * span / weight
    if floor < 1e-10:
        assert result.converged, result.reason
        assert result.relative_residual <= 1e-9
    else:
        assert result.converged or result.roundoff_limited, result.reason
        assert result.relative_residual <= max(1e-9, 10 * floor)
    assert result.stable


@pytest.mark.parametrize("ratio", [1e0, 1e4, 1e6])
def test_grids_converge_for_stiffness_over_weight_up_to_1e6(ratio):
    n = 8
    model = grid(n, inset=1)
    weight = 9.81 * n * n
    model = model.replace(springs_stiffness=ratio * weight)
    result = solve(model)
    assert result.converged or result.roundoff_limited, result.reason
    assert result.relative_residual < 1e-8


def test_extreme_stiffness_reports_round_off_instead_of_failing_silently():
    model = chain(30, rest_length=0.4, span=10.0, stiffness=1e15)
    result = solve(model, tolerance=1e-15)
    assert not result.converged
    assert result.roundoff_limited
    assert result.reason.startswith("round-off limits the residual")
    assert result.relative_residual < 0.1


@pytest.mark.parametrize("tolerance", [0.0, -1e-9, float("nan"), float("inf"), True, "1e-9"])
def test_a_tolerance_that_cannot_be_met_is_refused(tolerance):
    with pytest.raises(ValueError, match=r"^tolerance must be a positive number, got "):
        solve(chain(3), tolerance=tolerance)


@pytest.mark.parametrize("bound", [0, -3, 2.5, float("nan"), True, None])
def test_an_iteration_bound_below_one_is_refused(bound):
    with pytest.raises(ValueError, match=r"^max_iterations must be an integer >= 1, got "):
        solve(chain(3), max_iterations=bound)


def test_a_load_whose_total_overflows_is_reported_not_converged():
    # each weight is finite, their sum is not
    model = chain(5).replace(validate=False, gravity=np.array([0.0, 0.0, -1e308]))
    with np.errstate(over="ignore"):
        result = solve(model)
    assert not result.converged
    assert result.reason == (
        "the applied loads overflow floating point (their total Σ|m g + P| is inf): "
        "scale loads and stiffnesses down together"
    )


@pytest.mark.parametrize("g", [1e200, 1e250])
def test_loads_beyond_the_springs_round_off_never_report_converged(g):
    model = chain(5).replace(validate=False, gravity=np.array([0.0, 0.0, -g]))
    with np.errstate(all="ignore"):
        result = solve(model)
    assert not result.converged
    assert result.relative_residual > 1e-9 or not np.isfinite(result.relative_residual)


def test_bad_solver_arguments_are_refused():
    with pytest.raises(ValueError, match="warm_start must have shape"):
        solve(chain(3), warm_start=np.zeros((2, 3)))


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--tolerance", "nan", "--tolerance must be a finite number > 0, got nan"),
        ("--tolerance", "0", "--tolerance must be a finite number > 0, got 0.0"),
        ("--max-iterations", "0", "--max-iterations must be a whole number >= 1, got 0"),
    ],
)
def test_solve_command_refuses_unusable_bounds_and_writes_nothing(
    tmp_path, capsys, option, value, message
):
    from funicular.cli import main

    model_file, out = tmp_path / "m.json", tmp_path / "r.json"
    write_model(model_file, chain(3))
    assert main(["solve", str(model_file), "-o", str(out), option, value]) == 2
    assert capsys.readouterr().err == f"funicular: error: {message}\n"
    assert not out.exists()


def test_solve_progress_prints_one_line_per_iteration_with_residual_and_time(tmp_path, capsys):
    import re

    from funicular.cli import main

    model = grid(8, inset=1)
    model_file, out = tmp_path / "m.json", tmp_path / "r.json"
    write_model(model_file, model)
    assert main(["solve", str(model_file), "-o", str(out), "--progress"]) == 0
    lines = capsys.readouterr().err.splitlines()
    pattern = re.compile(r"solving: iteration +(\d+)  residual (\S+)  time +(\d+\.\d\d) s")
    matches = [pattern.fullmatch(line) for line in lines]
    assert all(matches), lines
    history = solve(model).history  # one progress call per entry of the history
    assert [float(m.group(2)) for m in matches] == pytest.approx(list(history), rel=1e-3)
    times = [float(m.group(3)) for m in matches]
    assert times == sorted(times)
    assert int(matches[-1].group(1)) == solve(model).iterations
