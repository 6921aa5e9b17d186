"""An optimisation's reason is in our words, never SciPy's, and its loss is the best shown."""

import re

import numpy as np
import pytest

from funicular.design import optimize
from funicular.design.goals_file import shipped_goals_path
from funicular.examples import build

SCIPY_WORDS = ("CONVERGENCE", "FACTR", "EPSMCH", "ABNORMAL", "`ftol`", "Iteration limit")


@pytest.fixture(scope="module")
def net():
    return build("cable-net")


def goals():
    return str(shipped_goals_path("cable-net"))


@pytest.mark.parametrize("method", ["L-BFGS-B", "SLSQP", "least-squares"])
def test_an_iteration_limit_says_how_fast_the_loss_was_still_falling(net, method):
    result = optimize(net, goals(), method=method, max_iterations=4)
    found = re.fullmatch(
        r"iteration limit 4 reached: the loss was still falling by ([0-9.e+-]+) % per iteration",
        result.reason,
    )
    assert found, result.reason
    h = np.array(result.history, float)
    k = min(10, len(h) - 1)
    rate = 100 * (1 - (h[-1] / h[-1 - k]) ** (1 / k))
    assert float(found.group(1)) == pytest.approx(rate, rel=0.05)
    assert not any(w in result.reason for w in SCIPY_WORDS)
    assert result.report.optimizer_message  # SciPy's own words stay, under their own name


@pytest.mark.parametrize(
    "method, words",
    [
        ("L-BFGS-B", r"converged: the loss (changed by less than 1e-09 of its start value in an "
                     r"iteration|'s gradient fell below 1e-09 .*)"),
        ("least-squares", r"converged: the loss changed by less than 1e-09 of itself.*"),
    ],
)  # fmt: skip
def test_a_converged_run_names_the_test_it_passed(net, method, words):
    result = optimize(net, goals(), method=method)
    assert result.converged, result.reason
    assert re.fullmatch(words, result.reason), result.reason
    assert not any(w in result.reason for w in SCIPY_WORDS)


def test_the_reported_loss_is_the_least_of_the_history(net):
    result = optimize(net, goals(), max_iterations=25)
    assert result.loss == min(result.history)
    assert sum(g["loss"] for g in result.goals) == pytest.approx(result.loss, rel=1e-12)
