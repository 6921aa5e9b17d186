"""Small random nets for the design tests: elastic, tension-only and force-density."""

from __future__ import annotations

import numpy as np

from funicular.model import Model


def random_net(kind: str, nx: int, ny: int, seed: int) -> Model:
    """An nx × ny grid held at its four corners, perturbed, with random values.

    ``kind`` is ``"elastic"``, ``"tension_only"`` (cables, some slack at the answer)
    or ``"force_density"`` (``"compression"`` for q < 0, standing up).
    """
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float), indexing="ij")
    positions = np.column_stack([x.ravel(), y.ravel(), np.zeros(nx * ny)])
    positions[:, :2] += rng.uniform(-0.1, 0.1, (nx * ny, 2))
    index = np.arange(nx * ny).reshape(nx, ny)
    ends = np.vstack(
        [
            np.column_stack([index[:-1, :].ravel(), index[1:, :].ravel()]),
            np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()]),
        ]
    )
    n, m = nx * ny, len(ends)
    corners = [index[0, 0], index[0, -1], index[-1, 0], index[-1, -1]]
    fixed = np.zeros((n, 3), bool)
    fixed[corners] = True
    positions[corners, 2] = rng.uniform(-0.3, 0.3, 4)
    loads = rng.normal(scale=0.3, size=(n, 3))
    masses = rng.uniform(0.5, 1.5, n)
    masses[corners] = 0.0
    common = dict(positions=positions, masses=masses, fixed=fixed, loads=loads, springs_ends=ends)
    if kind in ("force_density", "compression"):
        sign = -1.0 if kind == "compression" else 1.0
        gravity = (0.0, 0.0, -9.81)
        return Model(
            **common, springs_force_density=sign * rng.uniform(2.0, 6.0, m), gravity=gravity
        )
    rest = np.linalg.norm(positions[ends[:, 1]] - positions[ends[:, 0]], axis=1)
    behavior = "tension_only" if kind == "tension_only" else "elastic"
    scale = rng.uniform(0.6, 1.0, m) if kind == "tension_only" else rng.uniform(0.9, 1.1, m)
    if kind == "tension_only":
        # a few long cables go slack once the net hangs
        scale[rng.choice(m, size=max(1, m // 6), replace=False)] = 1.8
    return Model(
        **common,
        springs_stiffness=rng.uniform(30.0, 80.0, m),
        springs_rest_lengths=rest * scale,
        springs_behavior=[behavior] * m,
    )


def settled_differences(central, steps=(1e-4, 1e-5, 1e-6)):
    """Central differences that resolve a derivative: (numeric, noise, size).

    ``central(h)`` is the central difference at step ``h``. Each step is
    Richardson-extrapolated with its half (truncation error O(h⁴)), and ``noise`` is
    how far the two disagree: the equilibrium is solved to a tolerance, which a short
    step carries over 2h, and a tension-only spring going slack within ±h puts a kink
    in the function. Steps shorten until the noise is at most 1e-3 of the derivative's
    size; a derivative at p is then checked against ``numeric`` within ``noise``, and a
    wrong one fails at every step.
    """
    for h in steps:
        half, full = central(h / 2), central(h)
        numeric = (4 * half - full) / 3
        noise = float(np.abs(half - full).max())
        size = float(np.abs(numeric).max())
        if noise <= 1e-3 * size:
            break
    return numeric, noise, size
