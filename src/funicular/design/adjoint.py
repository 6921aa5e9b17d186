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

import numpy as np

from .forward import DesignState, Forward
from .goals import Quantities
from .parameters import Values

__all__ = ["slot_gradients", "slot_tangents"]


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
    u = _unit(state)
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
            out["rest_length"] = _dforce_drest(state, values) * factor
        if "stiffness" in kinds:
            out["stiffness"] = np.where(active, lengths - values.rest, 0.0) * factor
        if "force_density" in kinds:
            out["force_density"] = lengths * factor
    if "load" in kinds:
        out["load"] = -w
    if "support" in kinds:
        out["support"] = np.where(fixed, xbar - state.product(lam), 0.0)
    return out


def slot_tangents(
    forward: Forward,
    state: DesignState,
    values: Values,
    tangents: dict[str, np.ndarray],
) -> Quantities:
    """The change of the equilibrium's quantities for a change of the model values.

    Parameters
    ----------
    forward, state, values
        As for :func:`slot_gradients`.
    tangents : dict
        ``kind -> change``: (..., m) for rest_length, stiffness, force_density;
        (..., n, 3) for support (restrained coordinates) and load. Missing kinds do
        not change.

    Returns
    -------
    Quantities
        d(positions, forces, lengths, reactions), with the tangents' leading shape.
    """
    fixed, incidence = forward.fixed, forward.incidence
    lengths = state.lengths
    u = _unit(state)
    active = state.active
    direct = None  # ∂N/∂p δp at the fixed geometry
    for kind, change in tangents.items():
        if kind == "rest_length":
            part = _dforce_drest(state, values) * change
        elif kind == "stiffness":
            part = np.where(active, lengths - values.rest, 0.0) * change
        elif kind == "force_density":
            part = lengths * change
        else:
            continue
        direct = part if direct is None else direct + part
    lead = next(iter(tangents.values())).shape if tangents else ()
    kind0 = next(iter(tangents), "rest_length")
    lead = lead[:-1] if kind0 in ("rest_length", "stiffness", "force_density") else lead[:-2]
    n = len(fixed)
    dg = np.zeros(lead + (n, 3))  # ∂g/∂p δp on every dof
    if direct is not None:
        dg = dg + incidence.gather(direct[..., None] * u)
    if "load" in tangents:
        dg = dg - tangents["load"]
    dx0 = np.where(fixed, tangents["support"], 0.0) if "support" in tangents else None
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


def _dforce_drest(state: DesignState, values: Values) -> np.ndarray:
    """∂N/∂L at the fixed geometry: −k, or −EA·l/L² for springs given by EA; 0 when slack."""
    with np.errstate(divide="ignore", invalid="ignore"):
        by_ea = values.ea * state.lengths / values.rest**2
    dn = np.where(np.isnan(values.ea), values.k, by_ea)
    return np.where(state.active, -dn, 0.0)
