"""The public API: the flow's entry points are reachable from ``import funicular``."""

import subprocess
import sys

import funicular


def test_simulate_session_stop_rules_and_optimize_are_top_level_names():
    from funicular.design import Optimization, loss_and_gradient, optimize
    from funicular.session import Session
    from funicular.solvers.dynamics import StopRules, simulate

    assert funicular.Session is Session
    assert funicular.StopRules is StopRules
    assert funicular.simulate is simulate
    assert funicular.optimize is optimize
    assert funicular.loss_and_gradient is loss_and_gradient
    assert funicular.Optimization is Optimization
    names = ("Session", "StopRules", "simulate", "optimize", "loss_and_gradient", "solve", "Model")
    for name in names:
        assert name in funicular.__all__
        assert name in dir(funicular)


def test_an_unknown_top_level_name_is_an_attribute_error():
    try:
        funicular.no_such_thing  # noqa: B018
    except AttributeError as exc:
        assert str(exc) == "module 'funicular' has no attribute 'no_such_thing'"
    else:
        raise AssertionError("funicular.no_such_thing did not raise")


def test_importing_funicular_does_not_load_the_session_until_asked():
    code = (
        "import sys, funicular; loaded = 'funicular.session' in sys.modules; "
        "funicular.Session; print(loaded, 'funicular.session' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]
