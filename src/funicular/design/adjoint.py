"""Gradients by the adjoint of the equilibrium: one back-solve, every parameter at once.

The equilibrium x*(p) makes the energy gradient g(x, p) = ∇ₓΠ vanish on the free
dofs. For a loss ℓ(x, N, l, R) of the positions, forces, lengths and reactions,

    dℓ/dp = ∂ℓ/∂p − λᵀ ∂g_F/∂p ,        H_FF λ = ∂ℓ/∂x_F ,

where ∂ℓ/∂x gathers every path from the positions (forces and lengths through the
springs, reactions R = g on the restrained dofs through the Hessian's coupling
rows) and H_FF is the Hessian the forward solve factorised. With w = R̄ − λ
(R̄ = ∂ℓ/∂R on restrained dofs, λ on free ones) the parameters' gradients are

    spring values  (N = N(l, p)):   ∂N_s/∂p · (N̄_s + u_sᵀ (w_j − w_i))
    point loads:                    −w
    support coordinates:            x̄ − H λ      (on the restrained dofs)

The functions take a leading batch axis: a constraint Jacobian is one adjoint per
constraint row, solved with the same factorisation as a block of right-hand sides.
"""

from __future__ import annotations

import numpy as np

from .forward import DesignState, Forward
from .goals import Quantities
from .parameters import Values

__all__ = ["slot_gradients"]


def slot_gradients(
    forward: Forward,
    state: DesignState,
    values: Values,
    cotangent: Quantities,
    kinds: set[str],
) -> dict[str, np.ndarray]:
    """Gradients of a loss with respect to every model value of the named ``kinds``.

    Parameters
    ----------
    forward : Forward
        The forward solver (supports, spring–particle incidence).
    state : DesignState
        The equilibrium (and its factorised Hessian).
    values : Values
        The values it was solved for.
    cotangent : Quantities
        ∂ℓ/∂(positions, forces, lengths, reactions), with an optional batch axis.
    kinds : set of str
        Which of rest_length, force_density, stiffness, support, load to return.

    Returns
    -------
    dict
        ``kind -> (..., m)`` for spring values, ``(..., n, 3)`` for support and load.
    """
    fixed, incidence = forward.fixed, forward.incidence
    lengths = state.lengths
    u = state.vectors / np.maximum(lengths, 1e-300)[:, None]
    lbar = cotangent.lengths + cotangent.forces * state.dforce_dlength
    xbar = cotangent.positions + incidence.gather(lbar[..., None] * u)
    rbar = np.where(fixed, cotangent.reactions, 0.0)
    if np.any(rbar):
        xbar = xbar + state.product(rbar)
    lam = state.solve(xbar)
    w = rbar - lam
    out: dict[str, np.ndarray] = {}
    if kinds & {"rest_length", "stiffness", "force_density"}:
        along = np.einsum("...sa,sa->...s", incidence.diff(w), u)
        factor = cotangent.forces + along  # N̄ + uᵀ(w_j − w_i)
        active = state.active
        if "rest_length" in kinds:
            with np.errstate(divide="ignore", invalid="ignore"):
                by_ea = values.ea * lengths / values.rest**2
            dn = np.where(np.isnan(values.ea), values.k, by_ea)
            out["rest_length"] = np.where(active, -dn, 0.0) * factor
        if "stiffness" in kinds:
            out["stiffness"] = np.where(active, lengths - values.rest, 0.0) * factor
        if "force_density" in kinds:
            out["force_density"] = lengths * factor
    if "load" in kinds:
        out["load"] = -w
    if "support" in kinds:
        out["support"] = np.where(fixed, xbar - state.product(lam), 0.0)
    return out
