"""A test-only element kind over three particles: the angle spring.

An angle spring (a, b, c) holds the cosine of the angle at b between b→a and b→c near
its rest value: energy ½ k (cos θ − c₀)², θ the angle between u = x_a − x_b and
v = x_c − x_b. Not convex, and not linear: what the time integrators and the design's
forward solve and adjoint must take through the protocol alone. Its gradient and exact
Hessian are written out by hand below (and checked against central differences).
"""

from __future__ import annotations

import numpy as np

from funicular.elements import psd_part

# particle slots (a, b, c) from the two arm vectors (u, v): a = u, b = −u − v, c = v
ARMS = np.array([[1.0, 0.0], [-1.0, -1.0], [0.0, 1.0]])


class AngleSprings:
    """Springs on the cosine of the angle at the middle particle of each (a, b, c)."""

    kind = "angle_spring"
    file_block = "angle_springs"
    arity = 3
    convex = False
    index = None

    def __init__(self, particles, k, rest_cosine) -> None:
        self.particles = np.asarray(particles, np.int64).reshape(-1, 3)
        m = len(self.particles)
        self.k = np.asarray(k, float).reshape(m)
        self.c0 = np.asarray(rest_cosine, float).reshape(m)

    @classmethod
    def at_rest(cls, particles, k, x: np.ndarray) -> AngleSprings:
        """Springs whose rest cosine is the one at positions ``x``."""
        p = np.asarray(particles, np.int64).reshape(-1, 3)
        return cls(p, k, _cosine(x[p[:, 0]] - x[p[:, 1]], x[p[:, 2]] - x[p[:, 1]])[0])

    def __len__(self) -> int:
        return len(self.particles)

    def _arms(self, x):
        p = self.particles
        return x[p[:, 0]] - x[p[:, 1]], x[p[:, 2]] - x[p[:, 1]]

    def energy(self, x: np.ndarray) -> float:
        c = _cosine(*self._arms(x))[0]
        return 0.5 * float(np.sum(self.k * (c - self.c0) ** 2))

    def _gradients(self, x):
        """cos θ, its gradients by u and by v (m, 3) each, and the arms' data."""
        u, v = self._arms(x)
        c, a, b, uh, vh = _cosine(u, v)
        gu = (vh - c[:, None] * uh) / a[:, None]
        gv = (uh - c[:, None] * vh) / b[:, None]
        return c, gu, gv, a, b, uh, vh

    def forces(self, x: np.ndarray) -> np.ndarray:
        c, gu, gv, *_ = self._gradients(x)
        pull = -(self.k * (c - self.c0))[:, None, None] * np.stack([gu, gv], axis=1)  # (m, 2, 3)
        out = np.zeros((len(x), 3))
        for slot in range(3):
            np.add.at(out, self.particles[:, slot], np.einsum("j,mjd->md", ARMS[slot], pull))
        return out

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        c, gu, gv, a, b, uh, vh = self._gradients(x)
        eye = np.eye(3)[None]
        outer = np.einsum  # readability below
        # second derivatives of cos θ by (u, u), (u, v) and (v, v)
        huu = (
            -outer("mi,mj->mij", vh, uh)
            - outer("mi,mj->mij", uh, gu) * a[:, None, None]
            - c[:, None, None] * eye
            + 2 * c[:, None, None] * outer("mi,mj->mij", uh, uh)
        ) / (a * a)[:, None, None]
        hvv = (
            -outer("mi,mj->mij", uh, vh)
            - outer("mi,mj->mij", vh, gv) * b[:, None, None]
            - c[:, None, None] * eye
            + 2 * c[:, None, None] * outer("mi,mj->mij", vh, vh)
        ) / (b * b)[:, None, None]
        pv = eye - outer("mi,mj->mij", vh, vh)
        huv = pv / (a * b)[:, None, None] - outer("mi,mj->mij", uh, gv) / a[:, None, None]
        g = np.concatenate([gu, gv], axis=1)  # (m, 6)
        hc = np.block([[huu, huv], [huv.transpose(0, 2, 1), hvv]])  # (m, 6, 6)
        k, e = self.k[:, None, None], (self.k * (c - self.c0))[:, None, None]
        h_arms = k * outer("mi,mj->mij", g, g) + e * hc
        t = np.kron(ARMS, np.eye(3))  # (9, 6): particle coordinates from arm coordinates
        blocks = np.einsum("ia,mab,jb->mij", t, h_arms, t)
        return blocks if treatment == "exact" else psd_part(blocks)

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        return self.k * (_cosine(*self._arms(x))[0] - self.c0)

    def scaled(self, factor: float) -> AngleSprings:
        return AngleSprings(self.particles, self.k * factor, self.c0)

    def attributes(self, j: int) -> list[tuple[str, float]]:
        return [("stiffness", float(self.k[j])), ("rest_cosine", float(self.c0[j]))]


def _cosine(u, v):
    a, b = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
    uh, vh = u / a[:, None], v / b[:, None]
    return np.einsum("mi,mi->m", uh, vh), a, b, uh, vh


def angle_energy(particles, k, c0, x: np.ndarray) -> float:
    """The angle springs' energy written again from its definition (an oracle)."""
    total = 0.0
    for (i, j, l), kk, cc in zip(particles, k, c0, strict=True):
        u, v = x[i] - x[j], x[l] - x[j]
        total += 0.5 * kk * (u @ v / np.sqrt((u @ u) * (v @ v)) - cc) ** 2
    return total
