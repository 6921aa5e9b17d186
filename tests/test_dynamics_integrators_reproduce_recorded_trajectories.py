"""Every integrator gives the trajectory recorded before the integrators became one class each.

``data/dynamics_trajectories_30_steps.npz`` holds positions and velocities after 30 steps of
a damped 5×5 net (tension-only springs, axial dampers, drag, a support moving with its
prescribed velocity, random start velocities), computed by the single ``Integrator`` class
that chose its scheme with ``if`` inside ``step``. The split must change no number beyond
round-off.
"""

from pathlib import Path

import numpy as np
import pytest

from funicular import State
from funicular.examples import grid
from funicular.solvers.dynamics import (
    INTEGRATOR_CLASSES,
    INTEGRATORS,
    ImplicitEulerIntegrator,
    Integrator,
    RK4Integrator,
    SemiImplicitEulerIntegrator,
    integrator_class,
    make_integrator,
)

RECORDED = np.load(Path(__file__).parent / "data" / "dynamics_trajectories_30_steps.npz")
STEPS = {"implicit": 1 / 30, "rk4": 1 / 15, "semi-implicit": 1 / 30}


def net():
    model = grid(5, inset=1, stiffness=200.0)
    damping, behavior = model.springs_damping.copy(), model.springs_behavior.copy()
    damping[::3] = 1.5
    behavior[::4] = 1  # tension-only
    return model.replace(springs_damping=damping, springs_behavior=behavior)


def start(model):
    rng = np.random.default_rng(3)
    v = np.where(model.fixed, 0.0, 0.2 * rng.normal(size=model.positions.shape))
    v[model.fixed.all(axis=1).nonzero()[0][0]] = [0.05, 0.0, 0.02]  # one support moves
    return State.of(model.positions, v)


def run(integrator):
    state = start(integrator.model)
    for _ in range(30):
        state, _ = integrator.step(state, STEPS[integrator.name])
    return state


@pytest.mark.parametrize("name", sorted(STEPS))
def test_thirty_steps_equal_the_recorded_trajectory(name):
    state = run(Integrator(net(), name, drag=0.3))
    scale = np.abs(RECORDED[f"{name}_positions"]).max()
    np.testing.assert_allclose(
        state.positions, RECORDED[f"{name}_positions"], rtol=0, atol=1e-12 * scale
    )
    speed = np.abs(RECORDED[f"{name}_velocities"]).max()
    np.testing.assert_allclose(
        state.velocities, RECORDED[f"{name}_velocities"], rtol=0, atol=1e-12 * speed
    )


@pytest.mark.parametrize("name", sorted(STEPS))
def test_the_class_the_factory_builds_gives_the_same_trajectory(name):
    integrator = make_integrator(net(), name, drag=0.3)
    assert type(integrator) is INTEGRATOR_CLASSES[name] and integrator.name == name
    state = run(integrator)
    np.testing.assert_allclose(
        state.positions,
        RECORDED[f"{name}_positions"],
        rtol=0,
        atol=1e-12 * np.abs(RECORDED[f"{name}_positions"]).max(),
    )


def test_the_names_are_the_classes_and_the_default_comes_first():
    assert INTEGRATORS == ("implicit", "rk4", "semi-implicit")
    assert INTEGRATOR_CLASSES == {
        "implicit": ImplicitEulerIntegrator,
        "rk4": RK4Integrator,
        "semi-implicit": SemiImplicitEulerIntegrator,
    }
    assert all(integrator_class(name).name == name for name in INTEGRATORS)


def test_switching_schemes_keeps_the_structure_and_the_numbers():
    # implicit for 10 steps, rk4 for 10, implicit again: as three fresh integrators
    # handed the state on, with one structure built
    switching = Integrator(net(), "implicit", drag=0.3)
    state = start(switching.model)
    fresh = {name: make_integrator(net(), name, drag=0.3) for name in ("implicit", "rk4")}
    reference = state
    for name in ("implicit", "rk4", "implicit"):
        switching.set_integrator(name)
        for _ in range(10):
            state, _ = switching.step(state, STEPS[name])
            reference, _ = fresh[name].step(reference, STEPS[name])
    assert switching.structure_builds == 1
    np.testing.assert_allclose(state.positions, reference.positions, rtol=0, atol=1e-12)
