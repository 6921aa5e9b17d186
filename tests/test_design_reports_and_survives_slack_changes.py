"""Cables that go slack or taut while optimising are reported, and never stall it silently.

Lifting a tension-only net's free particles by rest lengths makes cables change state:
the loss is non-smooth there. Every iteration at which the set of slack springs
changes is counted and named in the reason; a line search that fails after such a
change restarts from the best point with a fresh curvature model.
"""

import importlib

import numpy as np
import scipy.optimize as so

from design_nets import random_net
from funicular import solve
from funicular.design import optimize

optimize_module = importlib.import_module("funicular.design.optimize")


def lift(seed: int):
    model = random_net("tension_only", 5, 5, seed)
    free = np.flatnonzero(~model.fixed.any(axis=1))
    z = solve(model).positions[free, 2:3] + 0.8
    goals = {"format": "funicular-goals", "version": 1,
             "parameters": [{"kind": "rest_length", "springs": "all", "min": 0.2, "max": 3.0}],
             "goals": [{"kind": "position", "particles": free.tolist(), "axes": "z",
                        "target": z.tolist()}]}  # fmt: skip
    return model, goals


def test_changes_of_state_are_counted_and_reported():
    model, goals = lift(0)
    result = optimize(model, goals, max_iterations=400)
    assert result.state_changes > 0
    assert f"({result.state_changes} iteration(s) changed which springs are slack" in result.reason
    assert result.to_dict()["state_changes"] == result.state_changes
    assert result.converged and result.loss < 0.01 * result.loss_initial
    # the slack set reported is the final equilibrium's own
    before = solve(model)
    assert not np.array_equal(
        np.asarray(result.equilibrium.forces) > 0, np.asarray(before.forces) > 0
    )


def test_a_line_search_that_fails_after_a_change_of_state_restarts(monkeypatch):
    model, goals = lift(0)
    real = so.minimize
    calls = []

    def stalls_once(*args, **kwargs):
        calls.append(kwargs["options"]["maxiter"])
        if len(calls) == 1:  # a real run cut short, reported as SciPy reports a stall
            kwargs["options"] = {**kwargs["options"], "maxiter": 40}
            res = real(*args, **kwargs)
            res.success, res.status = False, 2
            res.message = "ABNORMAL_TERMINATION_IN_LNSRCH"
            return res
        return real(*args, **kwargs)

    monkeypatch.setattr(optimize_module.so, "minimize", stalls_once)
    result = optimize(model, goals, max_iterations=400)
    assert result.restarts == 1 and len(calls) == 2
    assert calls[1] == 400 - 40  # the second run gets what is left of the budget
    assert "restarted 1 time(s)" in result.reason
    assert result.converged and result.loss < 0.01 * result.loss_initial


def test_a_stall_without_a_change_of_state_is_not_restarted(monkeypatch):
    model = random_net("elastic", 4, 4, 1)
    free = np.flatnonzero(~model.fixed.any(axis=1))
    goals = {"format": "funicular-goals", "version": 1,
             "parameters": [{"kind": "rest_length", "springs": "all", "min": 0.2, "max": 3.0}],
             "goals": [{"kind": "position", "particles": free.tolist(), "axes": "z",
                        "target": [[0.5]] * len(free)}]}  # fmt: skip
    real = so.minimize

    def stalls(*args, **kwargs):
        res = real(*args, **{**kwargs, "options": {**kwargs["options"], "maxiter": 3}})
        res.success, res.status, res.message = False, 2, "ABNORMAL_TERMINATION_IN_LNSRCH"
        return res

    monkeypatch.setattr(optimize_module.so, "minimize", stalls)
    result = optimize(model, goals, max_iterations=100)
    assert result.restarts == 0 and result.state_changes == 0
    assert not result.converged and result.report.optimizer_message.startswith("ABNORMAL")
