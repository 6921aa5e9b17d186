"""The cone program of :mod:`funicular.solvers.convex`: its algebra and Newton systems.

Second-order cones of dimension 4, vectorised over springs (a point is (m, 4), column 0
its axis), their Jordan algebra and Nesterov–Todd scaling, and :class:`InteriorPoint`,
which holds one relaxed net's cone program on its structure and solves the Newton system
of one iterate with each spring's own unknown eliminated.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..analysis import load_scale
from ..assembly import Incidence, Springs
from ..linalg import Factorizer
from ..model import Model
from ..structure import BlockScatter, Structure

__all__ = [
    "InteriorPoint",
    "Scaling",
    "cone_step",
    "jnorm",
    "jordan",
    "jordan_solve",
    "mat",
    "orthant_step",
    "scaling",
]


# -- second-order cone algebra, vectorised over springs: v is (m, 4), v[:, 0] the axis --


def jnorm(v: np.ndarray) -> np.ndarray:
    """sqrt(v0² − ‖v̄‖²), the cone's own norm (positive inside)."""
    bar = np.sqrt(np.einsum("ij,ij->i", v[:, 1:], v[:, 1:]))
    return np.sqrt(np.maximum((v[:, 0] - bar) * (v[:, 0] + bar), 0.0))


def jordan(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a ∘ b = (aᵀb, a0 b̄ + b0 ā)."""
    out = np.empty_like(a)
    out[:, 0] = np.einsum("ij,ij->i", a, b)
    out[:, 1:] = a[:, :1] * b[:, 1:] + b[:, :1] * a[:, 1:]
    return out


def jordan_solve(lam: np.ndarray, r: np.ndarray) -> np.ndarray:
    """z with lam ∘ z = r."""
    det = jnorm(lam) ** 2
    z = np.empty_like(r)
    z[:, 0] = (lam[:, 0] * r[:, 0] - np.einsum("ij,ij->i", lam[:, 1:], r[:, 1:])) / det
    z[:, 1:] = (r[:, 1:] - z[:, :1] * lam[:, 1:]) / lam[:, :1]
    return z


def mat(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per-spring products a v: (m, 4, 4) by (m, 4)."""
    return np.einsum("mij,mj->mi", a, v)


class Scaling(NamedTuple):
    """Nesterov–Todd scaling of one iterate: W, W⁻¹ (m, 4, 4) of the cones, λ = W u,
    and the slacks' scalar scaling w, λ_o."""

    w: np.ndarray
    w_inv: np.ndarray
    lam: np.ndarray
    w_o: np.ndarray
    lam_o: np.ndarray


def scaling(s: np.ndarray, u: np.ndarray, s_o: np.ndarray, u_o: np.ndarray) -> Scaling:
    ns, nu = jnorm(s), jnorm(u)
    sb, ub = s / ns[:, None], u / nu[:, None]
    gamma = np.sqrt(0.5 * (1.0 + np.einsum("ij,ij->i", sb, ub)))
    jub = ub.copy()
    jub[:, 1:] *= -1.0
    wb = (sb + jub) / (2.0 * gamma[:, None])  # the scaling point, wbᵀ J wb = 1
    # W = β (2 v vᵀ − J), a hyperbolic reflection: v = (wb + e) / sqrt(2 (wb0 + 1))
    v = wb.copy()
    v[:, 0] += 1.0
    v /= np.sqrt(2.0 * v[:, :1])
    jv = v.copy()
    jv[:, 1:] *= -1.0
    beta = np.sqrt(ns / nu)
    j = np.diag([1.0, -1.0, -1.0, -1.0])
    w = beta[:, None, None] * (2.0 * v[:, :, None] * v[:, None, :] - j)
    w_inv = (2.0 * jv[:, :, None] * jv[:, None, :] - j) / beta[:, None, None]
    return Scaling(w, w_inv, mat(w, u), np.sqrt(s_o / u_o), np.sqrt(s_o * u_o))


def cone_step(v: np.ndarray, d: np.ndarray) -> float:
    """The largest α with v + α d in the cones (v inside), vectorised."""
    a = d[:, 0] ** 2 - np.einsum("ij,ij->i", d[:, 1:], d[:, 1:])
    b = v[:, 0] * d[:, 0] - np.einsum("ij,ij->i", v[:, 1:], d[:, 1:])
    c = jnorm(v) ** 2
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        qq = -(b + np.copysign(root, b))
        r1 = qq / a
        r2 = c / qq
    roots = np.stack([r1, r2])
    roots = np.where((roots > 0) & np.isfinite(roots) & (disc >= 0), roots, np.inf)
    return float(roots.min(initial=np.inf))


def orthant_step(v: np.ndarray, d: np.ndarray) -> float:
    down = d < 0
    if not down.any():
        return math.inf
    return float(np.min(-v[down] / d[down]))


class InteriorPoint:
    """The cone program of a relaxed net on its structure, and its Newton systems."""

    def __init__(
        self, model: Model, structure: Structure, springs: Springs, factorizer: Factorizer
    ):
        self.model, self.structure, self.factorizer = model, structure, factorizer
        fd = model.springs_is_force_density
        self.cone = np.flatnonzero(~fd & (springs.k > 0))
        self.quad = np.flatnonzero(fd)
        self.m_all = len(springs.k)
        free = structure.free_dofs
        n = model.n_particles
        self.free = free
        self.k = springs.k[self.cone]
        self.rest = springs.rest_lengths[self.cone]
        self.q = springs.k[self.quad]
        self.inc = Incidence(springs.ends[self.cone], n, free)
        self.inc_q = Incidence(springs.ends[self.quad], n, free)
        self.f = model.external_forces.ravel()[free]
        self.base = np.array(model.positions, dtype=float)
        self.scatter = BlockScatter(structure)
        self.load = load_scale(model)
        rest = springs.rest_lengths[springs.k > 0]
        self.length = float(np.median(rest)) if len(rest) and np.median(rest) > 0 else 1.0

    def positions(self, x: np.ndarray) -> np.ndarray:
        out = self.base.copy()
        out.ravel()[self.free] = x
        return out

    def vectors(self, x: np.ndarray) -> np.ndarray:
        """Cone springs' vectors (m, 3)."""
        return self.inc.vectors(self.positions(x)).T

    def smooth_gradient(self, x: np.ndarray) -> np.ndarray:
        """∇_x of Σ ½ q l² − fᵀx."""
        g = -self.f
        if len(self.quad):
            d = self.inc_q.vectors(self.positions(x))
            g = g + self.inc_q.sums(self.q[None, :] * d)
        return g

    def objective(self, x: np.ndarray, t: np.ndarray) -> float:
        value = 0.5 * float(self.k @ (t * t)) - float(self.f @ x)
        if len(self.quad):
            d = self.inc_q.vectors(self.positions(x))
            value += 0.5 * float(self.q @ np.einsum("ij,ij->j", d, d))
        return value

    def start(self, x: np.ndarray):
        """A strictly feasible primal start at ``x`` and a central dual."""
        d = self.vectors(x)
        lengths = np.linalg.norm(d, axis=1)
        margin = 0.1 * np.maximum(self.rest, lengths) + 1e-3 * self.length
        t = np.maximum(lengths - self.rest, 0.0) + margin
        s = np.column_stack([self.rest + t, d])
        s_o = t.copy()
        # a force of the order a support spring carries, for the dual start
        weight = float(np.abs(self.f).sum()) + 1e-300
        at_supports = max(int(np.sum(~self.structure.free.all(axis=1)[self.inc.ends].all(1))), 1)
        tau = max(weight / at_supports, float(np.median(self.k * margin)) if len(t) else 1.0)
        u = np.zeros_like(s)
        u[:, 0] = tau
        u_o = np.full(len(t), tau)
        return t, s, u, s_o, u_o

    def residuals(self, x, t, s, u, s_o, u_o):
        d = self.vectors(x)
        r_p = s - np.column_stack([self.rest + t, d])
        r_po = s_o - t
        r_x = self.smooth_gradient(x) - self.inc.sums(u[:, 1:].T)
        r_t = self.k * t - u[:, 0] - u_o
        return r_x, r_t, r_p, r_po

    def factor(self, sc: Scaling):
        """Factorise the reduced Newton matrix of scaling ``sc``; keep what the solves
        need."""
        q = np.einsum("mij,mjk->mik", sc.w_inv, sc.w_inv)  # W⁻²
        o = 1.0 / sc.w_o**2
        a = self.k + q[:, 0, 0] + o
        c = q[:, 1:, 0]
        blocks = np.zeros((self.m_all, 3, 3))
        blocks[self.cone] = q[:, 1:, 1:] - c[:, :, None] * c[:, None, :] / a[:, None, None]
        if len(self.quad):
            blocks[self.quad] = self.q[:, None, None] * np.eye(3)
        data = self.scatter.data(blocks)
        diag = data[self.structure.diagonal_slots]
        data[self.structure.diagonal_slots] += 1e-14 * float(np.abs(diag).max(initial=1.0))
        fac = self.factorizer.factor(self.structure.matrix(data))
        return fac, q, o, a, c

    def step(self, sc: Scaling, system, res, r_c, r_co):
        """The Newton step for residuals ``res`` and complementarity targets ``r_c``."""
        fac, q, o, a, c = system
        r_x, r_t, r_p, r_po = res
        g = mat(q, r_p) + mat(sc.w_inv, jordan_solve(sc.lam, r_c))
        g_o = o * r_po + r_co / sc.lam_o / sc.w_o
        b_x = -r_x + self.inc.sums(g[:, 1:].T)
        b_t = -r_t + g[:, 0] + g_o
        rhs = b_x - self.inc.sums((c * (b_t / a)[:, None]).T)
        dx = fac.solve(rhs)
        dd = self.inc.differences(dx).T
        dt = (b_t - np.einsum("ij,ij->i", c, dd)) / a
        gdz = -np.column_stack([dt, dd])
        du = mat(q, gdz) + g
        du_o = o * (-dt) + g_o
        ds = -r_p - gdz
        ds_o = -r_po + dt
        return dx, dt, ds, du, ds_o, du_o
