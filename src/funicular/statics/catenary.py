"""The exact catenary and the chain of rigid links that a particle chain is measured against.

The paper's Fig. 6 compares a chain of a few masses on springs with the
catenary of the same length and weight. The distance between them splits
exactly into what lumping the weight into masses costs (the chain of rigid
links with the same point loads, solved exactly) and what the springs'
stretch adds; :func:`catenary_comparison` computes both and
:func:`catenary_study` tabulates them as the chain is cut finer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..analysis import vertical_axis
from ..model import Model

__all__ = ["catenary_comparison", "catenary_study"]


def _catenary_parameter(span: float, length: float) -> float:
    """a = H / w of the inextensible catenary: L = 2 a sinh(l / (2a))."""
    from scipy.optimize import brentq

    def gap(u: float) -> float:  # u = l / (2a)
        return math.sinh(u) / u - length / span

    u = brentq(gap, 1e-12, 50.0, xtol=1e-15, rtol=1e-15, maxiter=200)
    return span / (2.0 * u)


def _inextensible_chain(n: int, a: float, load: float, span: float) -> np.ndarray:
    """(n + 1, 2) x, z of n rigid links of length a with equal point loads, level supports."""
    from scipy.optimize import brentq

    v = load * ((n - 1) / 2.0 - np.arange(n))  # vertical force in link j (upwards at the left)

    def gap(h: float) -> float:
        return float(np.sum(a * h / np.hypot(h, v))) - span

    h = brentq(gap, 1e-12 * load, 1e12 * load, xtol=1e-14 * load, rtol=1e-15, maxiter=500)
    t = np.hypot(h, v)
    dx, dz = a * h / t, -a * v / t
    return np.column_stack(
        [np.concatenate([[0.0], np.cumsum(dx)]), np.concatenate([[0.0], np.cumsum(dz)])]
    )


def catenary_comparison(model: Model, positions: np.ndarray) -> dict[str, Any]:
    """Compare a hanging chain (a :func:`~funicular.examples.catenary` model) with the catenary.

    The reference is the inextensible catenary of the chain's total rest length
    L between the same supports, with weight per unit length w = P / a (P one
    particle's weight, a one spring's rest length). At each particle the
    vertical distance to the catenary, as % of the catenary's sag f, is split
    into two parts that add up exactly:

    - ``discretisation``: the same distance for the chain of rigid links
      (k → ∞) with the same point loads, solved exactly — what lumping the
      weight into a few masses costs;
    - ``extension``: the rest, due to the springs stretching under their forces.

    Returns a dict with ``x``, ``z`` (particles), ``z_catenary`` (at the
    particles' x), ``sag``, ``total``, ``discretisation``, ``extension`` (each
    (n,) % of sag, interior particles), ``curve`` ((200, 2) the catenary),
    ``rigid`` ((n + 2, 2) rigid-link chain), ``a`` (catenary parameter).
    """
    axis = vertical_axis(model)
    free = np.flatnonzero(~model.fixed[:, axis])
    supports = np.flatnonzero(model.fixed[:, axis])
    left, right = supports[np.argsort(positions[supports, 0])][[0, -1]]
    span = float(positions[right, 0] - positions[left, 0])
    level = float(positions[left, 2])
    rest = model.springs_rest_lengths
    length, a_link = float(rest.sum()), float(rest.mean())
    weight = float(np.abs(model.external_forces[free, axis]).mean())
    a = _catenary_parameter(span, length)
    cosh0 = math.cosh(span / (2 * a))

    def z_cat(x: np.ndarray) -> np.ndarray:
        return a * (np.cosh((x - span / 2) / a) - cosh0)

    sag = a * (cosh0 - 1.0)
    order = free[np.argsort(positions[free, 0])]
    x = positions[order, 0] - positions[left, 0]
    z = positions[order, 2] - level
    rigid = _inextensible_chain(len(rest), a_link, weight, span)
    total = (z - z_cat(x)) / sag * 100.0
    disc = (rigid[1:-1, 1] - z_cat(rigid[1:-1, 0])) / sag * 100.0
    xs = np.linspace(0.0, span, 200)
    return {
        "x": x,
        "z": z,
        "z_catenary": z_cat(x),
        "sag": sag,
        "total": total,
        "discretisation": disc,
        "extension": total - disc,
        "curve": np.column_stack([xs, z_cat(xs)]),
        "rigid": rigid,
        "a": a,
        "span": span,
        "length": length,
    }


def catenary_study(
    masses: Sequence[int] = (7, 15, 31, 63),
    EA: Sequence[float] = (1.5e4, 1.5e5, 1.5e6),
    *,
    length: float = 12.0,
    span: float = 10.0,
    mass_per_length: float = 1.0 / 1.5,
    gravity: float = 9.81,
) -> list[dict[str, Any]]:
    """Largest deviation from the catenary (% of sag) as the mass count and EA grow.

    The chain keeps its length, its weight per unit length and its axial
    rigidity while it is cut finer: with n masses each spring has rest length
    a = ``length`` / (n + 1), stiffness k = EA / a and each particle mass
    ``mass_per_length`` · a (the defaults are those of ``catenary-7``:
    1 t per particle, k = 10⁶ kN/m). Each model is solved to 1e-9.

    Returns one row per (masses, EA): ``masses``, ``EA``, ``total``,
    ``discretisation``, ``extension`` (largest absolute value of each, % of
    sag), ``converged`` and ``relative_residual``.
    """
    from ..examples import catenary
    from ..solvers.static import solve

    rows = []
    for n in masses:
        a = length / (int(n) + 1)
        for ea in EA:
            model = catenary(
                int(n), length=length, span=span, mass=mass_per_length * a,
                stiffness=float(ea) / a, gravity=gravity,
            )  # fmt: skip
            result = solve(model)
            c = catenary_comparison(model, result.positions)
            rows.append(
                {
                    "masses": int(n),
                    "EA": float(ea),
                    "total": float(np.abs(c["total"]).max()),
                    "discretisation": float(np.abs(c["discretisation"]).max()),
                    "extension": float(np.abs(c["extension"]).max()),
                    "converged": bool(result.converged),
                    "relative_residual": float(result.relative_residual),
                }
            )
    return rows
