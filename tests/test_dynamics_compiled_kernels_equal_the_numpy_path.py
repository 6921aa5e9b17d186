"""The compiled (numba) spring kernels give the NumPy path's numbers, to round-off.

Every kernel the integrators use — the springs at new positions, the moving-spring
forces of the explicit schemes, the step matrix's coefficients and product, the
incremental potential with drag and dampers, the rate bound and the measurement — is
run on random nets (every spring behaviour, dampers, partial supports, slack springs)
with :func:`funicular.kernels.use_kernels` set to ``"numba"`` and to ``"numpy"``, and the
two agree to 1e-12 relative; so do whole trajectories of every integrator. The choice
is read from ``FUNICULAR_KERNELS``, a bad value is refused by name, and numba is never
imported by ``import funicular``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import State, kernels
from funicular.assembly import SpringsAt, particles_moving_spring_forces, springs_of
from funicular.examples import grid
from funicular.solvers.dynamics import MotionSystem, make_integrator
from funicular.solvers.dynamics.implicit_euler import _IncrementalPotential
from funicular.solvers.dynamics.step_system import StepMatrix

SRC = str(Path(__file__).resolve().parents[1] / "src")
RTOL = 1e-12


@pytest.fixture(autouse=True)
def restore_the_kernels():
    yield
    kernels.use_kernels(None)


def both(compute):
    """``compute()`` with the compiled kernels and with NumPy's."""
    assert kernels.use_kernels("numba") == "numba"
    compiled = compute()
    assert kernels.use_kernels("numpy") == "numpy"
    return compiled, compute()


def close(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(float(np.abs(b).max(initial=0.0)), 1e-300)
    np.testing.assert_allclose(a, b, rtol=0, atol=RTOL * scale)


def random_net(seed: int):
    """A 6×6 net with random behaviours, dampers, a partial support, displaced positions."""
    rng = np.random.default_rng(seed)
    model = grid(6, inset=1, stiffness=300.0)
    m = model.n_springs
    model = model.replace(
        springs_behavior=rng.integers(0, 3, size=m),
        springs_damping=rng.uniform(0.0, 3.0, size=m) * (rng.random(m) < 0.5),
    )
    model = model.with_released(7).with_fixed(7, "y")
    x = model.positions + 0.3 * rng.normal(size=model.positions.shape)
    v = np.where(model.fixed, 0.0, rng.normal(size=x.shape))
    return model, x, v, rng


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_springs_and_their_forces_agree(seed):
    model, x, v, _ = random_net(seed)
    system = MotionSystem(model, drag=0.4)
    springs = springs_of(model)

    def evaluate():
        at = SpringsAt.of(system.incidence, springs, x)
        moving = particles_moving_spring_forces(system.incidence, springs, x, v)
        return at, moving, system.accelerations(x, v), system.rate_bound(x)

    (at, moving, accelerations, rate), (at_np, moving_np, accelerations_np, rate_np) = both(
        evaluate
    )
    for name in ("vectors", "lengths", "axial", "forces"):
        close(getattr(at, name), getattr(at_np, name))
    assert (at.active == at_np.active).all() and (~at.active).any()  # some springs slack
    close(at.energy, at_np.energy)
    close(moving, moving_np)
    close(accelerations, accelerations_np)
    close(rate, rate_np)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.7]))
def test_the_step_matrix_and_the_potential_agree(seed, drag):
    model, x, v, rng = random_net(seed)
    system = MotionSystem(model, drag=drag)
    h = 1 / 30
    free = system.free_dofs
    p = rng.normal(size=len(free))
    y = x.copy()
    y.reshape(-1)[free] += 0.05 * rng.normal(size=len(free))

    def evaluate():
        potential = _IncrementalPotential(system, x, v, h)
        at_x = SpringsAt.of(system.incidence, system.springs, x)
        at_y = SpringsAt.of(system.incidence, system.springs, y)
        start = potential(at_x, potential.xf)
        moved = potential(at_y, y.reshape(-1)[free])
        matrix = StepMatrix(
            at_y,
            system.springs.k,
            h,
            system.mass_free + h * drag,
            potential.u0,
            potential.damping,
            system.incidence,
        )
        blocks, _ = matrix.blocks()
        return start, moved, matrix @ p, blocks, matrix.finite()

    compiled, reference = both(evaluate)
    for (value, grad, static), (value_np, grad_np, static_np) in zip(
        compiled[:2], reference[:2], strict=True
    ):
        close(value, value_np)
        close(grad, grad_np)
        close(static, static_np)
    close(compiled[2], reference[2])
    close(compiled[3], reference[3])
    assert compiled[4] is reference[4] is True


def test_a_non_finite_spring_is_found_by_both():
    model, x, v, _ = random_net(5)
    x[3] = [np.inf, 0.0, 0.0]
    system = MotionSystem(model)

    def finite():
        with np.errstate(all="ignore"):
            at = SpringsAt.of(system.incidence, system.springs, x)
            matrix = StepMatrix(
                at, system.springs.k, 0.1, system.mass_free, None, None, system.incidence
            )
            return matrix.finite(), matrix.non_finite().nonzero()[0].tolist()

    compiled, reference = both(finite)
    assert compiled == reference and compiled[0] is False and compiled[1]


@pytest.mark.parametrize(
    "name, dt", [("implicit", 1 / 30), ("rk4", 1 / 15), ("semi-implicit", 1 / 30)]
)
def test_every_integrator_follows_the_same_trajectory(name, dt):
    def trajectory():
        model, _, v, _ = random_net(11)
        v[model.fixed.all(axis=1).nonzero()[0][0]] = [0.05, 0.0, 0.02]  # a support moves
        integrator = make_integrator(model, name, drag=0.3)
        state = State.of(model.positions, v)
        for _ in range(30):
            state, info = integrator.step(state, dt)
        return state.positions, state.velocities, info

    (x, v, info), (x_np, v_np, info_np) = both(trajectory)
    assert np.abs(x - random_net(11)[0].positions).max() > 0.1  # it really moved
    close(x, x_np)
    close(v, v_np)
    for field in ("max_speed", "max_displacement", "relative_residual", "kinetic_energy"):
        close(getattr(info, field), getattr(info_np, field))


def fresh(code: str, **environment: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC, **environment}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)


STEPPING = (
    "import json, sys, funicular\n"
    "from funicular.examples import grid\n"
    "from funicular.solvers.dynamics import make_integrator\n"
    "from funicular.state import initial_state\n"
    "seen = ['numba' in sys.modules]\n"
    "integrator = make_integrator(grid({side}, inset=1), 'implicit')\n"
    "integrator.step(initial_state(integrator.model), 0.1)\n"
    "seen.append('numba' in sys.modules)\n"
    "print(json.dumps([integrator.model.n_springs, *seen]))"
)


@pytest.mark.parametrize(
    "choice, side, imported",
    [("auto", 8, False), ("auto", 52, True), ("numba", 8, True), ("numpy", 52, False)],
)
def test_numba_is_imported_by_the_first_large_step_never_by_import_funicular(
    choice, side, imported
):
    proc = fresh(STEPPING.format(side=side), FUNICULAR_KERNELS=choice)
    assert proc.returncode == 0, proc.stderr
    springs, before, after = json.loads(proc.stdout)
    assert (springs >= kernels.AUTO_MIN_SPRINGS) == (side == 52)
    assert before is False and after is imported


def test_the_environment_chooses_and_a_bad_choice_is_refused_by_name():
    code = "from funicular.kernels import active_kernels\nprint(active_kernels())"
    assert fresh(code, FUNICULAR_KERNELS=" NumPy ").stdout.strip() == "numpy"
    assert fresh(code, FUNICULAR_KERNELS="numba").stdout.strip() == "numba"
    proc = fresh(code, FUNICULAR_KERNELS="fortran")
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1] == (
        "ValueError: FUNICULAR_KERNELS must be one of 'auto', 'numba', 'numpy', got 'fortran'"
    )
    with pytest.raises(
        ValueError, match=r"^kernels must be one of 'auto', 'numba', 'numpy', got 'c'$"
    ):
        kernels.use_kernels("c")


def test_without_numba_auto_falls_back_and_numba_says_why():
    code = (
        "import sys\nsys.modules['numba'] = None\n"
        "from funicular import kernels\nprint(kernels.use_kernels('auto'))\n"
        "kernels.use_kernels('numba')"
    )
    proc = fresh(code)
    assert proc.stdout.strip() == "numpy"
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1] == (
        "ImportError: the numba kernels need numba: pip install numba, or 'funicular[fast]' "
        "(import of numba halted; None in sys.modules)"
    )
