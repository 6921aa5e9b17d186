"""A run settles only in equilibrium: still is not enough, and a run that cannot settle says why."""

import numpy as np
import pytest

from funicular import ModelBuilder
from funicular.examples import chain
from funicular.solvers.dynamics import INTEGRATORS, StopRules, simulate


def test_a_crawl_below_the_speed_limit_is_not_settled():
    # drag 1e5 on unit masses: the chain creeps at g m / c ≈ 9.8e-5 < 1e-4 from the first
    # step, while drag carries a sixth of the weight: still, but far out of balance
    run = simulate(chain(6), drag=1e5, stop=StopRules(max_speed=1e-4, max_time=2.0))
    assert not run.settled
    assert run.stopped_by == "max_time"
    assert run.max_speed <= 1e-4 and run.relative_residual > 0.1
    assert run.reason == (
        "time limit of 2 s reached after 60 steps; stopped moving but not in equilibrium: "
        f"relative residual {run.relative_residual:.3g} > 0.001 "
        f"(max speed {run.max_speed:.3g} ≤ 0.0001)"
    )


def test_motion_alone_settles_when_asked_so():
    rules = StopRules(max_speed=1e-4, max_time=2.0, equilibrium_residual=None)
    run = simulate(chain(6), drag=1e5, stop=rules)
    assert run.settled and run.steps == 1
    assert run.reason.startswith("settled: max speed ")


def test_a_settled_run_reports_its_residual_and_is_in_equilibrium():
    run = simulate(chain(6), drag=2.0, stop=StopRules(max_speed=1e-4, max_time=60.0))
    assert run.settled and run.stopped_by == "max_speed"
    assert run.relative_residual <= 1e-3
    assert f"relative residual {run.relative_residual:.3g} at t = " in run.reason


def test_a_turning_point_does_not_stop_the_run():
    # one mass on a spring released from rest bobs: at the bottom turning point its speed
    # passes through zero while the spring pulls 2 m g, far from balancing its weight
    builder = ModelBuilder()
    builder.add_particle([0.0, 0.0, 0.0], fixed=True)
    builder.add_particle([0.0, 0.0, -1.0])
    builder.add_spring(0, 1, stiffness=50.0, rest_length=1.0)
    model = builder.build()
    speeds = []
    run = simulate(
        model,
        integrator="rk4",
        dt=2e-3,
        drag=1.0,
        stop=StopRules(max_speed=0.05, max_time=60.0),
        progress=lambda state, info: speeds.append(info.max_speed),
    )
    assert run.settled, run.reason
    slowest_swing = min(speeds[25:250])  # the first bottom turning point, t ≈ 0.45 s
    assert slowest_swing <= 0.05 < max(speeds[25:250])
    assert run.relative_residual <= 1e-3 and run.time > 5.0


@pytest.mark.parametrize("integrator", ["rk4", "semi-implicit"])
def test_an_explicit_run_with_only_axial_dampers_says_what_to_add(integrator):
    model = chain(6).replace(springs_damping=5.0)
    run = simulate(model, integrator=integrator, stop=StopRules(max_speed=1e-4, max_time=10.0))
    assert not run.settled
    assert run.reason == (
        "time limit of 10 s reached after 300 steps; never settled; the only damping is "
        "along the springs (axial dampers), which leaves the swinging modes undamped under "
        f"the {integrator} integrator: add drag or kinetic damping"
    )


def test_an_explicit_run_with_no_damping_at_all_says_so():
    run = simulate(chain(6), integrator="rk4", stop=StopRules(max_speed=1e-4, max_time=2.0))
    assert run.reason.endswith(
        "never settled; nothing damps the motion (no drag, no kinetic damping, no spring "
        "damping) and the rk4 integrator does not damp it either: add drag or kinetic damping"
    )


@pytest.mark.parametrize("fix", [{"drag": 2.0}, {"kinetic_damping": True}])
def test_the_advice_given_is_what_settles_it(fix):
    model = chain(6).replace(springs_damping=5.0)
    run = simulate(model, integrator="rk4", stop=StopRules(max_speed=1e-4, max_time=120.0), **fix)
    assert run.settled, run.reason
    assert run.relative_residual <= 1e-3


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_no_damping_advice_when_something_damps_or_it_falls(integrator):
    damped = simulate(
        chain(6), integrator=integrator, drag=0.01, stop=StopRules(max_speed=1e-9, max_time=0.5)
    )
    assert damped.reason.endswith("; never settled")
    falling = chain(4).replace(fixed=None)
    run = simulate(falling, integrator=integrator, stop=StopRules(max_speed=1e-4, max_time=0.5))
    assert "free-falling" in run.reason and "add drag" not in run.reason


def test_implicit_euler_damps_by_itself_and_gets_no_advice():
    run = simulate(chain(6), stop=StopRules(max_speed=1e-9, max_time=0.5))
    assert run.reason == "time limit of 0.5 s reached after 15 steps; never settled"
    assert np.isfinite(run.relative_residual)
