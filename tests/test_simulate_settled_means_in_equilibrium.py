"""``simulate`` (the command) calls a run settled only when the form is still *and* balanced.

With a tiny time step every particle is slower than the speed limit after
one step while the loads are far from balanced; the command used to report
that as settled and converged after one step. Now the run goes on to its
limit and says it stopped moving out of balance, exit 1. The residual is
recomputed here from the written positions (analysis, not the integrator's
own figure).
"""

from __future__ import annotations

import json

import numpy as np

from funicular.analysis import load_scale, particles_residuals
from funicular.cli import main
from funicular.commands.simulate import EQUILIBRIUM
from funicular.io.result import read_result

TINY_STEP = ["simulate", "chain-40", "--dt", "1e-7", "--max-steps", "50"]


def _relative_residual(path) -> float:
    model, positions, _ = read_result(path)
    return float(np.abs(particles_residuals(model, positions)).max() / load_scale(model))


def test_still_after_tiny_steps_is_not_settled(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main([*TINY_STEP, "-o", str(out)]) == 1
    lines = capsys.readouterr().out.splitlines()
    residual = _relative_residual(out)
    assert residual > 10 * EQUILIBRIUM
    assert lines[1].startswith("NOT settled: step limit of 50 steps reached")
    assert (
        f"stopped moving but not in equilibrium: relative residual {residual:.3g} > 0.001"
        in (lines[1])
    )
    doc = json.loads(out.read_text())
    assert doc["converged"] is False
    assert doc["dynamics"]["settled"] is False and doc["dynamics"]["in_equilibrium"] is False


def test_the_json_summary_says_not_balanced(capsys):
    assert main([*TINY_STEP, "--json"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert (summary["settled"], summary["in_equilibrium"], summary["steps"]) == (False, False, 50)
    assert summary["max_speed"] < 1e-4  # it did stop moving


def test_a_settled_run_is_in_equilibrium(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["simulate", "chain-40", "-o", str(out)]) == 0
    assert capsys.readouterr().out.splitlines()[1].startswith("settled: max speed ")
    assert _relative_residual(out) <= EQUILIBRIUM
    doc = json.loads(out.read_text())
    assert doc["converged"] is True and doc["dynamics"]["in_equilibrium"] is True


def test_until_residual_sets_what_equilibrium_means(capsys):
    argv = ["simulate", "chain-40", "--until-residual", "1e-6", "--max-time", "2", "--json"]
    assert main(argv) == 1  # two seconds of falling are far from a residual of 1e-6
    summary = json.loads(capsys.readouterr().out)
    assert summary["settled"] is False and summary["relative_residual"] > 1e-6
    assert summary["in_equilibrium"] is False


def test_every_run_is_bounded_by_a_step_limit():
    """A tiny step under the time limit alone could take ages; a step limit always applies."""
    from funicular.cli import build_parser
    from funicular.solvers.dynamics import DEFAULT_MAX_STEPS

    args = build_parser().parse_args(["simulate", "chain-40", "--dt", "1e-12"])
    assert args.max_steps == DEFAULT_MAX_STEPS
