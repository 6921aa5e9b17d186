"""The interior point's cone algebra: Nesterov–Todd scaling, the Jordan product's inverse,
and the longest step inside the cones, checked against their definitions."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.solvers.convex_cones import (
    cone_step,
    jnorm,
    jordan,
    jordan_solve,
    mat,
    scaling,
)

J = np.diag([1.0, -1.0, -1.0, -1.0])


def interior(rng, m):
    v = rng.normal(size=(m, 4)) * rng.uniform(0.01, 100.0, size=(m, 1))
    v[:, 0] = np.linalg.norm(v[:, 1:], axis=1) * (1.0 + rng.uniform(1e-3, 2.0, m))
    return v


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_nesterov_todd_scaling_maps_both_points_to_one(seed):
    rng = np.random.default_rng(seed)
    s, u = interior(rng, 6), interior(rng, 6)
    sc = scaling(s, u, np.ones(6), np.ones(6))
    lam = mat(sc.w, u)
    np.testing.assert_allclose(lam, mat(sc.w_inv, s), rtol=1e-9, atol=1e-9 * np.abs(lam).max())
    np.testing.assert_allclose(
        np.einsum("mij,mjk->mik", sc.w, sc.w_inv), np.broadcast_to(np.eye(4), (6, 4, 4)), atol=1e-9
    )
    # W is a scaled hyperbolic rotation: it keeps the cone, Wᵀ J W = β² J
    beta2 = jnorm(s) / jnorm(u)
    wjw = np.einsum("mji,jk,mkl->mil", sc.w, J, sc.w)
    np.testing.assert_allclose(wjw, beta2[:, None, None] * J, rtol=1e-8, atol=1e-8)
    assert np.all(lam[:, 0] > np.linalg.norm(lam[:, 1:], axis=1))


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_jordan_products_inverse_solves_it(seed):
    rng = np.random.default_rng(seed)
    lam, r = interior(rng, 5), rng.normal(size=(5, 4))
    np.testing.assert_allclose(jordan(lam, jordan_solve(lam, r)), r, atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_longest_step_ends_on_the_cones_boundary(seed):
    rng = np.random.default_rng(seed)
    v, d = interior(rng, 4), rng.normal(size=(4, 4)) * 50.0
    alpha = cone_step(v, d)
    if np.isfinite(alpha):
        end = v + alpha * d
        gap = end[:, 0] - np.linalg.norm(end[:, 1:], axis=1)
        assert gap.min() >= -1e-8 * np.abs(end).max()
        assert np.abs(gap).min() <= 1e-8 * np.abs(end).max()
        inside = v + 0.99 * alpha * d
        assert np.all(inside[:, 0] > np.linalg.norm(inside[:, 1:], axis=1))
    else:  # the whole ray stays inside
        far = v + 1e6 * d
        assert np.all(far[:, 0] >= np.linalg.norm(far[:, 1:], axis=1))
