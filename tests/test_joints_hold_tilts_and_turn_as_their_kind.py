"""Joints where rods cross: a spring turns by M / k_ψ, a scissor turns freely, every joint
holds the tilts.

Two stiff rods meet at a shared particle: A clamped along x, B along y from A's end.
A dead load at B's tip turns B about the joint's normal (z); its moment about the
joint, the cross product of B's arm and the load at the answer, is what the joint must
carry (statics of B). A spring joint carries it as k_ψ Δψ; a scissor joint has a free
turn (a zero eigenvalue whose vector turns B about the joint) but under a load out of
the plane behaves as the rigid one, since both hold the tilts.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import ModelBuilder, solve
from funicular.elements import with_elements
from funicular.elements._jet import variables
from funicular.elements.joints import Joints, joint, joint_measures
from funicular.elements.rods import add_rod, buckling_mode
from funicular.errors import ModelError
from rod_models import central_gradient

STIFF = {"EI": 1e4, "GJ": 1e4, "EA": 1e6}


def crossing(kind: str, load, turn: float = 0.0, tip_fixed: str | None = None):
    b = ModelBuilder()
    a = add_rod(b, [[0, 0, 0], [0.5, 0, 0], [1, 0, 0]], start="clamped", **STIFF)
    r = add_rod(b, [[1, 0, 0], [1, 0.5, 0], [1, 1, 0]], shared={0: int(a.nodes[-1])}, **STIFF)
    j = joint(a, 2, r, 0, kind, turn=turn)
    b.add_load(int(r.nodes[-1]), load)
    if tip_fixed:
        b.fix(int(r.nodes[-1]), tip_fixed)
    return with_elements(b.build(), a, r, j), a, r, j


def solved(model):
    result = solve(model, continuation=False)
    # stiff rods against a soft load: the solver may stop at the round-off floor
    assert (result.converged or result.roundoff_limited) and result.stable
    assert result.relative_residual < 1e-7
    return result


@given(force=st.floats(0.01, 0.1), turn=st.floats(1.0, 5.0))
@settings(max_examples=4, deadline=None)
def test_a_spring_joint_turns_by_the_moment_over_its_stiffness(force, turn):
    model, _, rod, j = crossing("spring", [-force, 0.0, 0.0], turn)
    x = solved(model).positions
    arm = x[rod.nodes[-1]] - x[rod.nodes[0]]
    moment = np.cross(arm, [-force, 0.0, 0.0])[2]
    assert j.moments(x)[0] == pytest.approx(moment, rel=1e-5)
    turned = joint_measures(variables(x[j.particles], 0))[2][0] - j.rest[0, 2]
    assert turn * turned == pytest.approx(moment, rel=1e-5)


def test_a_rigid_joint_carries_the_moment_and_hardly_turns():
    model, _, rod, j = crossing("rigid", [-0.2, 0.0, 0.0])
    x = solved(model).positions
    turned = joint_measures(variables(x[j.particles], 0))[2][0] - j.rest[0, 2]
    moment = np.cross(x[rod.nodes[-1]] - x[rod.nodes[0]], [-0.2, 0.0, 0.0])[2]
    assert j.turn[0] * turned == pytest.approx(moment, rel=1e-5)
    assert abs(turned) < 1e-4


def test_a_scissor_turns_freely_about_the_normal_and_nothing_else():
    model, _, rod, _ = crossing("scissor", [0.0, 0.0, 0.0])
    lowest, mode = buckling_mode(model, model.positions)
    assert abs(lowest) < 1e-9 * STIFF["EI"]
    tip = mode[rod.nodes[-1]]  # B turning about z through the joint at (1, 0, 0)
    assert abs(tip[0]) > 0.99 * np.abs(mode).max() and abs(tip[1]) < 1e-6 and abs(tip[2]) < 1e-6
    rigid, _, _, _ = crossing("rigid", [0.0, 0.0, 0.0])
    assert buckling_mode(rigid, rigid.positions)[0] > 1.0


def test_out_of_the_plane_a_scissor_holds_as_a_rigid_joint_does():
    scissor, _, rod, _ = crossing("scissor", [0.0, 0.0, -0.03], tip_fixed="x")
    rigid, _, _, _ = crossing("rigid", [0.0, 0.0, -0.03], tip_fixed="x")
    xs, xr = solved(scissor).positions, solved(rigid).positions
    assert xs[rod.nodes[-1], 2] < -1e-6  # it bends and twists the rods, and stands
    np.testing.assert_allclose(xs, xr, rtol=0, atol=1e-9)


@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=15, deadline=None)
def test_joint_forces_and_blocks_are_central_differences_of_the_energy(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(6, 3))
    joints = Joints(
        [[0, 1, 2, 3, 4, 5]],
        rng.uniform(0.5, 2.0),
        rng.uniform(0.0, 2.0),
        [rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-1, 1)],
    )
    gradient = central_gradient(joints.energy, x, 1e-6)
    np.testing.assert_allclose(joints.forces(x), -gradient, atol=1e-6 * np.abs(gradient).max())
    slope = np.zeros((18, 18))
    for k in range(18):
        up, down = x.copy(), x.copy()
        up.ravel()[k] += 1e-6
        down.ravel()[k] -= 1e-6
        slope[:, k] = -(joints.forces(up) - joints.forces(down)).ravel() / 2e-6
    np.testing.assert_allclose(joints.hessian_blocks(x)[0], slope, atol=1e-5 * np.abs(slope).max())


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda a, r: joint(a, 2, r, 0, "glued"),
            "joint kind must be one of rigid, scissor, spring, got 'glued'",
        ),
        (
            lambda a, r: joint(a, 1, r, 0),
            "a joint joins rods at one particle: point 1 of the first rod is particle 1, "
            "point 0 of the second is 2",
        ),
        (
            lambda a, r: joint(a, 2, r, 0, "spring"),
            "a spring joint needs a turn stiffness > 0, got 0.0",
        ),
        (lambda a, r: joint(a, 5, r, 0), "a joint names point 5 of a rod of 3 points"),
        (
            lambda a, r: Joints([[0, 1, 2, 3, 4, 5]], -1.0, 0.0, 0.0),
            "joint 0: stiffness must be > 0, got -1.0",
        ),
    ],
)
def test_bad_joints_are_refused_naming_the_item(call, message):
    _, a, r, _ = crossing("scissor", [0.0, 0.0, 0.0])
    with pytest.raises(ModelError) as error:
        call(a, r)
    assert str(error.value) == message
