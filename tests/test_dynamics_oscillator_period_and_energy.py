"""One mass on one spring: the period is 2π√(m/k); energy behaves as each integrator's theory says.

Backward Euler multiplies the amplitude by 1/√(1 + (ωh)²) per step (it damps), RK4 loses
energy at O((ωh)⁶) per step (slowly, monotonically), symplectic Euler keeps it within O(ωh)
without drift.
"""

import math

import numpy as np
import pytest

from funicular import Model, ModelBuilder
from funicular.solvers.dynamics import StopRules, simulate

M, K, AMPLITUDE = 2.0, 200.0, 0.1
OMEGA = math.sqrt(K / M)
PERIOD = 2 * math.pi / OMEGA


def oscillator() -> Model:
    builder = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    builder.add_particle([0.0, 0.0, 0.0], fixed=True, mass=0.0)
    builder.add_particle([1.0 + AMPLITUDE, 0.0, 0.0], mass=M)
    builder.add_spring(0, 1, stiffness=K, rest_length=1.0)
    return builder.build()


def run(integrator, dt, periods):
    energies, times, xs = [], [], []

    def progress(state, info):
        x = state.positions[1, 0] - 1.0
        energies.append(info.kinetic_energy + 0.5 * K * x * x)
        times.append(state.time)
        xs.append(x)

    out = simulate(
        oscillator(),
        integrator=integrator,
        dt=dt,
        stop=StopRules(max_time=periods * PERIOD),
        progress=progress,
    )
    assert out.stopped_by == "max_time"
    return np.array(times), np.array(xs), np.array(energies)


def measured_period(t, x):
    """Mean spacing of upward zero crossings (linear interpolation)."""
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    assert len(crossings) >= 2
    return float(np.diff(crossings).mean())


@pytest.mark.parametrize(("integrator", "steps_per_period"), [("implicit", 300), ("rk4", 100)])
def test_period_matches_two_pi_root_m_over_k(integrator, steps_per_period):
    t, x, _ = run(integrator, PERIOD / steps_per_period, 3.2)
    assert abs(measured_period(t, x) / PERIOD - 1) < 1e-3


def test_backward_euler_damps_as_its_amplification_factor_says():
    """Energy falls by exactly 1 / (1 + (ωh)²) a step, to round-off.

    The step is fully implicit: v' = v − h ω² x', x' = x + h v' (force at the new
    position, position moved with the new velocity; no drag, no spring damping). In
    (ω x, v) that is (I + ωh J) (ω x', v') = (ω x, v) with J a quarter turn, and
    I + ωh J is √(1 + (ωh)²) times a rotation: each step scales E = ½ k x² + ½ m v²
    by exactly 1 / (1 + (ωh)²) (the eigenvalues 1 / (1 ∓ iωh) have |λ|² that value).
    The spring stays on the x axis, where its energy ½ k (l − L)² is exactly quadratic,
    so the step's one Newton solve is exact.
    """
    dt = PERIOD / 100
    t, x, e = run("implicit", dt, 2.0)
    e0 = 0.5 * K * AMPLITUDE**2
    h = np.diff(t, prepend=0.0)  # each step's length (the last one may be cut to max_time)
    factors = 1.0 / (1.0 + (OMEGA * h) ** 2)
    before = np.concatenate([[e0], e[:-1]])
    np.testing.assert_allclose(e / before, factors, rtol=1e-12, atol=0)
    np.testing.assert_allclose(e, e0 * np.cumprod(factors), rtol=1e-11, atol=0)
    assert len(e) == 200 and t[-1] == pytest.approx(2.0 * PERIOD, rel=1e-12)


def test_rk4_energy_drifts_slowly_downwards():
    t, x, e = run("rk4", PERIOD / 50, 10.0)
    e0 = 0.5 * K * AMPLITUDE**2
    assert np.all(np.diff(e) <= 1e-15 * e0)
    assert 0 < 1 - e[-1] / e0 < 1e-4


def test_symplectic_euler_energy_oscillates_without_drift():
    dt = PERIOD / 100
    t, x, e = run("semi-implicit", dt, 20.0)
    e0 = 0.5 * K * AMPLITUDE**2
    assert np.abs(e / e0 - 1).max() < 2 * OMEGA * dt
    first, last = e[: len(e) // 10].mean(), e[-len(e) // 10 :].mean()
    assert abs(last - first) / e0 < 1e-3
