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

:func:`slot_tangents` is the same linearisation run forwards (a Jacobian–vector
product, where the adjoint is its transpose): for a change δp of the values, the
change of the equilibrium solves H_FF δx_F = −(∂g_F/∂p δp + H_FR δx_R), one
back-solve with the same factorisation, and the forces, lengths and reactions
follow. A Gauss–Newton optimiser needs both directions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .forward import DesignState, Forward
from .goals import Quantities
from .parameters import Values

__all__ = ["Pieces", "slot_gradients", "slot_tangents"]


class Pieces(NamedTuple):
    """What every parameter kind's gradient is made of (its :meth:`gradient` reads these).

    Attributes
    ----------
    state : DesignState
    values : Values
    fixed : (n, 3) bool
    xbar : (..., n, 3)
        ∂ℓ/∂x with every path through forces, lengths and reactions.
    lam : (..., n, 3)
        The adjoint solution H_FF⁻¹ x̄_F (zero on restrained dofs).
    w : (..., n, 3)
        R̄ − λ.
    factor : (..., m) or None
        N̄ + uᵀ(w_j − w_i) (None when no spring value is a parameter).
    """

    state: DesignState
    values: Values
    fixed: np.ndarray
    xbar: np.ndarray
    lam: np.ndarray
    w: np.ndarray
    factor: np.ndarray | None


def slot_gradients(
    forward: Forward,
    state: DesignState,
    values: Values,
    cotangent: Quantities,
    kinds: set[type],
) -> dict[type, np.ndarray]:
    """Gradients of a loss with respect to every model value of the parameter classes ``kinds``.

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
    kinds : set of Parameter classes
        Which kinds to return (each computes its own from the :class:`Pieces`).

    Returns
    -------
    dict
        ``class -> (..., m)`` for spring values, ``(..., n, 3)`` for support and load.
    """
    fixed, incidence = forward.fixed, forward.incidence
    u = _unit(state)
    lbar = cotangent.lengths + cotangent.forces * state.dforce_dlength
    xbar = cotangent.positions + incidence.gather(lbar[..., None] * u)
    rbar = np.where(fixed, cotangent.reactions, 0.0)
    if np.any(rbar):
        xbar = xbar + state.product(rbar)
    lam = state.solve(xbar)
    w = rbar - lam
    factor = None
    if any(kind.rank == 1 for kind in kinds):
        along = np.einsum("...sa,sa->...s", incidence.diff(w), u)
        factor = cotangent.forces + along  # N̄ + uᵀ(w_j − w_i)
    pieces = Pieces(state, values, fixed, xbar, lam, w, factor)
    return {kind: kind.gradient(pieces) for kind in kinds}


def slot_tangents(
    forward: Forward,
    state: DesignState,
    values: Values,
    tangents: dict[type, np.ndarray],
) -> Quantities:
    """The change of the equilibrium's quantities for a change of the model values.

    Parameters
    ----------
    forward, state, values
        As for :func:`slot_gradients`.
    tangents : dict
        ``parameter class -> change``: (..., m) for spring values, (..., n, 3) for
        support (restrained coordinates) and load. Missing kinds do not change.

    Returns
    -------
    Quantities
        d(positions, forces, lengths, reactions), with the tangents' leading shape.
    """
    fixed, incidence = forward.fixed, forward.incidence
    u = _unit(state)
    parts: dict[str, np.ndarray | None] = {"force": None, "load": None, "support": None}
    for kind, change in tangents.items():
        kind.tangent(change, state, values, parts)
    direct = parts["force"]  # ∂N/∂p δp at the fixed geometry
    lead: tuple[int, ...] = ()
    if tangents:
        kind0, change0 = next(iter(tangents.items()))
        lead = change0.shape[: -kind0.rank]
    n = len(fixed)
    dg = np.zeros(lead + (n, 3))  # ∂g/∂p δp on every dof
    if direct is not None:
        dg = dg + incidence.gather(direct[..., None] * u)
    if parts["load"] is not None:
        dg = dg - parts["load"]
    dx0 = np.where(fixed, parts["support"], 0.0) if parts["support"] is not None else None
    rhs = dg if dx0 is None else dg + state.product(dx0)
    dx = -state.solve(rhs)
    if dx0 is not None:
        dx = dx + dx0
    dl = np.einsum("...sa,sa->...s", incidence.diff(dx), u)
    dn = state.dforce_dlength * dl
    if direct is not None:
        dn = dn + direct
    dr = np.where(fixed, dg + state.product(dx), 0.0)
    return Quantities(dx, dn, dl, dr)


def _unit(state: DesignState) -> np.ndarray:
    return state.vectors / np.maximum(state.lengths, 1e-300)[:, None]
