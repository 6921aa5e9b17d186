"""Shell hinges: exact derivatives, and a plate that bends as plate theory says.

The hinge energy ½ k (θ − θ̄)² on the dihedral angle of two triangles
(:mod:`funicular.elements.hinges`) has its forces and Hessian blocks checked against
central differences (hypothesis: near flat, folded, any rest angle). The oracle for the
stiffness mapping k = D |e|² / (A₁ + A₂) is the small-deflection solution of a simply
supported rectangular plate under a uniform load (Navier's double sine series, summed
here): the solver's deflection at the node nearest the centre converges to it at first
order. A hanging fabric with a little bending stiffness tends
to the membrane's form as the stiffness goes to zero.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import solve
from funicular.elements import member_forces, with_elements
from funicular.elements.hinges import (
    Hinges,
    hinge_stiffness,
    net_hinges,
    plate_rigidity,
    triangles_of_net,
)
from funicular.errors import ModelError
from funicular.examples.nets import grid_net
from funicular.model import Model


def _hinge_positions(fold: float, rest_jitter: np.ndarray) -> np.ndarray:
    """Two triangles on the edge 0–1 (along x), the second wing rotated by ``fold``."""
    x = np.array(
        [[0.0, 0, 0], [1.2, 0, 0], [0.4, 0.9, 0], [0.7, -1.1 * np.cos(fold), 1.1 * np.sin(fold)]]
    )
    return x + rest_jitter


def _central(h: Hinges, x: np.ndarray, eps: float = 1e-6):
    grad = np.zeros(x.size)
    hess = np.zeros((x.size, x.size))
    for a in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp.ravel()[a] += eps
        xm.ravel()[a] -= eps
        grad[a] = (h.energy(xp) - h.energy(xm)) / (2 * eps)
        hess[:, a] = -(h.forces(xp) - h.forces(xm)).ravel() / (2 * eps)
    return grad, hess


@settings(max_examples=60, deadline=None)
@given(
    fold=st.one_of(
        st.floats(-1e-3, 1e-3),  # near flat
        st.floats(-2.8, 2.8),  # folded, either way
    ),
    rest=st.floats(-3.0, 3.0),
    k=st.floats(0.1, 10.0),
    jitter=st.lists(st.floats(-0.1, 0.1), min_size=12, max_size=12),
)
def test_forces_and_hessian_are_the_energy_derivatives(fold, rest, k, jitter):
    x = _hinge_positions(fold, np.reshape(jitter, (4, 3)))
    h = Hinges([[0, 1, 2, 3]], stiffness=[k], rest_angle=[rest])
    grad, hess = _central(h, x)
    scale = k * (1.0 + abs(h.member_forces(x)[0]) / k)
    np.testing.assert_allclose(-h.forces(x).ravel(), grad, atol=1e-6 * scale)
    block = h.hessian_blocks(x)[0]
    np.testing.assert_allclose(block, block.T, atol=1e-12 * scale)
    np.testing.assert_allclose(block, hess, atol=1e-5 * scale)
    pd = h.hessian_blocks(x, "pd")[0]
    assert np.linalg.eigvalsh(pd).min() >= -1e-10 * scale


@settings(max_examples=30, deadline=None)
@given(
    fold=st.floats(-2.5, 2.5),
    shift=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    angle=st.floats(0, 2 * np.pi),
)
def test_angle_is_the_fold_whatever_the_placement(fold, shift, angle):
    x = _hinge_positions(fold, np.zeros((4, 3)))
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array(
        [[1, 0, 0], [0, c, s], [0, -s, c]]
    )
    moved = x @ rotation.T + np.asarray(shift)
    h = Hinges([[0, 1, 2, 3]], stiffness=1.0)
    np.testing.assert_allclose(h.angles(moved), [-fold], atol=1e-9)


def test_a_rigid_motion_exerts_no_force_and_the_drawn_rest_angle_none():
    x = _hinge_positions(0.7, np.zeros((4, 3)))
    h = net_hinges([[0, 1, 2], [1, 0, 3]], x, stiffness=3.0, rest="drawn")
    assert h.energy(x) == pytest.approx(0.0, abs=1e-24)
    np.testing.assert_allclose(h.forces(x), 0.0, atol=1e-14)
    flat = net_hinges([[0, 1, 2], [1, 0, 3]], x, stiffness=3.0)
    assert flat.member_forces(x)[0] == pytest.approx(3.0 * -0.7)


def test_hinge_forces_sum_to_zero_force_and_zero_moment():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(4, 3))
    f = Hinges([[0, 1, 2, 3]], 2.0, 0.1).forces(x)
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(x, f).sum(axis=0), 0.0, atol=1e-12)


def test_net_hinges_join_the_triangles_of_a_grid_net():
    net = grid_net(4, 3)
    triangles = triangles_of_net(net.faces)
    assert triangles.shape == (2 * 3 * 2, 3)
    h = net_hinges(triangles, net.positions, rigidity=2.0)
    # the inner edges: the 6 quads' diagonals, 2 inner columns of 2 edges, 1 inner row of 3
    assert len(h) == 6 + 2 * 2 + 1 * 3
    np.testing.assert_allclose(h.angles(net.positions), 0.0, atol=1e-15)
    np.testing.assert_allclose(
        h.stiffness, hinge_stiffness(h.particles, net.positions, 2.0), rtol=1e-15
    )
    # a leg of two half-squares: k = D 1² / 1; a diagonal: D 2 / 1
    assert sorted(set(np.round(h.stiffness, 12))) == [2.0, 4.0]


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: Hinges([[0, 1, 1, 2]], 1.0), "hinge 0: its four particles must differ"),
        (lambda: Hinges([[0, 1, 2, 3]], -1.0), "hinge 0: stiffness must be a number >= 0"),
        (lambda: Hinges([[0, 1, 2, 3]], 1.0, 4.0), "hinge 0: rest angle must be in (-pi, pi]"),
        (
            lambda: net_hinges([[0, 1, 2]], np.zeros((3, 3))),
            "net hinges: give one of rigidity and stiffness",
        ),
        (
            lambda: net_hinges([[0, 1, 2], [1, 0, 3], [0, 1, 4]], np.eye(5, 3), stiffness=1.0),
            "triangle 2: edge 0-1 is in three triangles",
        ),
        (lambda: triangles_of_net([[0, 1]]), "face 0: a face needs at least 3 particles"),
    ],
)
def test_bad_hinges_are_refused_naming_the_item(call, message):
    with pytest.raises(ModelError, match="^" + message.replace("(", r"\(").replace(")", r"\)")):
        call()


# -- the oracle: a simply supported plate under a uniform load --------------------------


def navier_deflection(x: float, y: float, a: float, b: float, q: float, d: float) -> float:
    """w(x, y) of a simply supported a × b plate under q (Timoshenko's Navier series)."""
    m = np.arange(1, 400, 2)[:, None]
    n = np.arange(1, 400, 2)[None, :]
    terms = (
        np.sin(m * np.pi * x / a)
        * np.sin(n * np.pi * y / b)
        / (m * n * (m**2 / a**2 + n**2 / b**2) ** 2)
    )
    return float(16 * q / (np.pi**6 * d) * terms.sum())


def triangle_plate(columns: int) -> tuple[np.ndarray, np.ndarray, float]:
    """A unit-wide plate of rows of equilateral triangles (odd rows offset by half a side,
    a half triangle at each end), as many rows as make it about square."""
    h = 1.0 / columns
    rows = int(round(columns * 2 / np.sqrt(3)))
    rows += rows % 2
    points, lines = [], []
    for r in range(rows + 1):
        xs = np.arange(columns + 1) * h
        if r % 2:
            xs = np.concatenate([[0.0], (np.arange(columns) + 0.5) * h, [1.0]])
        lines.append(list(range(len(points), len(points) + len(xs))))
        points.extend([xi, r * h * np.sqrt(3) / 2, 0.0] for xi in xs)
    pts = np.array(points)
    triangles = []
    for lo, hi in zip(lines[:-1], lines[1:], strict=True):
        a = b = 0
        while a < len(lo) - 1 or b < len(hi) - 1:
            if b == len(hi) - 1 or (a < len(lo) - 1 and pts[lo[a + 1], 0] <= pts[hi[b + 1], 0]):
                triangles.append([lo[a], lo[a + 1], hi[b]])
                a += 1
            else:
                triangles.append([lo[a], hi[b + 1], hi[b]])
                b += 1
    return pts, np.array(triangles), rows * h * np.sqrt(3) / 2


def plate_model(columns: int, q: float, modulus: float, thickness: float):
    """The plate as a model: membrane springs on the triangles' edges, hinges of rigidity
    D, the boundary pinned, the load q lumped (a third of each triangle on its corners)."""
    x, triangles, depth = triangle_plate(columns)
    edges = np.unique(np.sort(triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    area = 0.5 * np.linalg.norm(
        np.cross(x[triangles[:, 1]] - x[triangles[:, 0]], x[triangles[:, 2]] - x[triangles[:, 0]]),
        axis=1,
    )
    loads = np.zeros_like(x)
    np.add.at(loads[:, 2], triangles.ravel(), -np.repeat(q * area / 3, 3))
    edge = (np.isclose(x[:, 0], 0) | np.isclose(x[:, 0], 1)) | (
        np.isclose(x[:, 1], 0) | np.isclose(x[:, 1], depth)
    )
    lengths = np.linalg.norm(x[edges[:, 1]] - x[edges[:, 0]], axis=1)
    model = Model(
        positions=x,
        masses=np.zeros(len(x)),
        fixed=np.repeat(edge[:, None], 3, axis=1),
        loads=loads,
        springs_ends=edges,
        springs_EA=np.full(len(edges), modulus * thickness),
        springs_rest_lengths=lengths,
    )
    d = plate_rigidity(modulus, thickness, 0.3)
    return with_elements(model, net_hinges(triangles, x, rigidity=d)), d, depth


def test_a_simply_supported_plate_deflects_as_navier_and_converges():
    errors = []
    # deflection ~ 1e-3 of the thickness: the membrane's stiffening, of order (w / t)²,
    # is below 1e-4 of the bending
    modulus, thickness, q = 1e4, 0.05, 1e-3
    for columns in (8, 16, 32):
        model, d, depth = plate_model(columns, q, modulus, thickness)
        # the membrane is stiff against so small a load: no softened stages needed
        result = solve(model, continuation=False, tolerance=1e-8)
        assert result.converged and result.stable
        x0 = model.positions
        centre = int(np.argmin(np.linalg.norm(x0[:, :2] - [0.5, depth / 2], axis=1)))
        w = -result.positions[centre, 2]
        exact = navier_deflection(x0[centre, 0], x0[centre, 1], 1.0, depth, q, d)
        assert exact < 1e-3 * thickness  # small deflection
        errors.append(abs(w / exact - 1))
    # 6.6 %, 4.0 %, 2.3 %: converging at first order (ratios tending to 2; 1.2 % and 0.6 %
    # at 64 and 128 across, by the same mapping)
    assert errors[-1] < 0.025
    assert 1.5 < errors[0] / errors[1] < 2.2 and 1.6 < errors[1] / errors[2] < 2.2


def test_hinge_moments_are_reported_and_balance_the_load_path():
    model, d, depth = plate_model(8, 1e-2, 1e4, 0.05)
    result = solve(model)
    moments = member_forces(model, result.positions)["hinge"]
    assert np.all(np.isfinite(moments)) and np.abs(moments).max() > 0
    # reactions balance the load (hinges are internal: no net force)
    total = result.state.reactions.sum(axis=0) + model.loads.sum(axis=0)
    np.testing.assert_allclose(total, 0.0, atol=1e-9 * np.abs(model.loads).sum())


def test_a_fabric_with_a_little_bending_stiffness_tends_to_the_membrane():
    net = grid_net(7, 7, supports="corners", stiffness=50.0, mass=0.1)
    membrane = solve(net).positions
    triangles = triangles_of_net(net.faces)
    gaps = []
    for k in (1e-2, 1e-3, 1e-4):
        bent = solve(with_elements(net, net_hinges(triangles, net.positions, stiffness=k)))
        assert bent.converged
        gaps.append(float(np.abs(bent.positions - membrane).max()))
    assert gaps[0] > gaps[1] > gaps[2]
    # linear in the stiffness as it goes to zero
    assert 5 < gaps[0] / gaps[1] < 20 and 5 < gaps[1] / gaps[2] < 20
