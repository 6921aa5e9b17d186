"""``simulate`` calls a run settled only when the form is still *and* in equilibrium.

With a tiny time step every particle is slower than the speed limit after
one step while the loads are far from balanced; the command used to report
that as settled and converged. The residual is recomputed here from the
written positions (analysis, not the integrator's own figure).
"""

from __future__ import annotations

import json

import numpy as np

from funicular.analysis import load_scale, particles_residuals
from funicular.cli import main
from funicular.commands.simulate import EQUILIBRIUM
from funicular.io.result import read_result


def _relative_residual(path) -> float:
    model, positions, _ = read_result(path)
    return float(np.abs(particles_residuals(model, positions)).max() / load_scale(model))


def test_still_after_one_tiny_step_is_not_settled(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["simulate", "chain-40", "--dt", "1e-7", "-o", str(out)]) == 1
    lines = capsys.readouterr().out.splitlines()
    residual = _relative_residual(out)
    assert residual > 10 * EQUILIBRIUM
    assert lines[1].startswith(
        f"stopped moving but not in equilibrium (relative residual {residual:.3e} > 0.001): "
        "max speed "
    )
    doc = json.loads(out.read_text())
    assert doc["converged"] is False
    assert doc["dynamics"]["still"] is True and doc["dynamics"]["in_equilibrium"] is False


def test_the_json_summary_says_still_but_not_balanced(capsys):
    assert main(["simulate", "chain-40", "--dt", "1e-7", "--json"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert (summary["settled"], summary["still"], summary["in_equilibrium"]) == (False, True, False)
    assert summary["steps"] == 1


def test_a_settled_run_is_in_equilibrium(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["simulate", "chain-40", "-o", str(out)]) == 0
    assert capsys.readouterr().out.splitlines()[1].startswith("settled: max speed ")
    assert _relative_residual(out) <= EQUILIBRIUM
    assert json.loads(out.read_text())["converged"] is True


def test_until_residual_sets_what_equilibrium_means(capsys):
    argv = ["simulate", "chain-40", "--until-residual", "1e-6", "--max-time", "2", "--json"]
    assert main(argv) == 1  # two seconds of falling are far from a residual of 1e-6
    summary = json.loads(capsys.readouterr().out)
    assert summary["settled"] is False and summary["relative_residual"] > 1e-6
