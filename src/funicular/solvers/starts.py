"""Starts for the static solver: the drawn form, or the drawn plan with a sag.

A flat drawing is far from its hanging form: its springs carry no force, so the
first Newton steps see no stiffness across the net and creep. The *force-density
sag* start keeps the drawn positions and adds ``t Φ``, where Φ is the form of the
same network with every force density 1 under the model's loads, held at zero
displacement on the restrained axes:

    (Bᵀ B)_ff Φ_f = f_f      per axis, on that axis's free particles,

the force-density system of :mod:`funicular.solvers.force_density` with every q = 1:
one factorisation of the network's Laplacian per loaded axis (shared by the axes whose
restraints agree). The amplitude ``t ≥ 0`` is the one of least total potential
energy along that line, found by a bracket on a log scale and a golden-section
search: no choice of force density is needed, and the start is never higher in
energy than the drawing.

This is a start, not an answer: the damped Newton iteration of
:mod:`funicular.solvers.static` goes on from it, and may end in a different
equilibrium than from the drawing where the net has several (a crumpled flap).
:func:`least_energy` says when the answer is provably the lowest one.
"""

from __future__ import annotations

import math

import numpy as np

from ..assembly import springs_energy
from ..errors import SolverError
from ..model import TENSION_ONLY
from ..options import STARTS  # noqa: F401 - the starts are named with the options
from ._newton import Problem

__all__ = ["STARTS", "least_energy", "sag_start"]

#: The static solver's starts: the drawn positions, or the drawn plan with a sag.

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_BRACKET = np.logspace(-2.0, 4.0, 25)  # amplitudes, in moves of one rest length
_REFINE = 40  # golden-section steps: the bracket shrinks by 0.618⁴⁰ ≈ 4e-9


def sag_shape(problem: Problem, backend: str | None) -> tuple[np.ndarray | None, int]:
    """Φ (n, 3): the unit-force-density form's displacement under the loads (None when
    some loaded axis has a part held by nothing along it), and the factorisations made.

    The force-density system of :mod:`funicular.solvers.force_density` with every q = 1
    and the supports at the origin; an axis that carries no load has no sag and is held
    throughout, so it costs no factorisation and needs no support.
    """
    from .force_density import FDSystem

    model = problem.model
    ends = problem.springs.ends
    if len(ends) == 0:
        return None, 0
    external = problem.external
    loaded = np.any(external * ~model.fixed, axis=0)
    system = FDSystem(ends, model.fixed | ~loaded, backend=backend)
    try:
        form = system.solve(np.ones(len(ends)), np.zeros_like(external), external)
    except SolverError:  # a part held by nothing along a loaded axis
        form = None
    made = system.factorizations
    if form is None or form.factorization.definiteness != "positive":
        return None, made
    return form.positions, made


def sag_start(problem: Problem, x: np.ndarray, backend: str | None) -> tuple[np.ndarray, int]:
    """``x + t Φ`` at the amplitude ``t ≥ 0`` of least energy (``x`` itself when no sag
    lowers it, or when Φ does not exist); and the factorisations it took."""
    phi, factorizations = sag_shape(problem, backend)
    if phi is None or not np.any(phi):
        return x, factorizations
    energy = _line_energy(problem, x, phi)
    length = float(np.median(problem.springs.rest_lengths))
    if not length > 0:
        length = float(np.ptp(x, axis=0).max(initial=0.0)) or 1.0
    unit = length / float(np.abs(phi).max())
    amplitudes = unit * _BRACKET
    energies = np.array([energy(t) for t in amplitudes])
    best = int(np.argmin(energies))
    if not energies[best] < energy(0.0):
        return x, factorizations
    low = amplitudes[best - 1] if best > 0 else 0.0
    high = amplitudes[min(best + 1, len(amplitudes) - 1)]
    t = _golden_section(energy, low, high)
    if energy(t) > energies[best]:
        t = float(amplitudes[best])
    return x + t * phi, factorizations


def _line_energy(problem: Problem, x: np.ndarray, phi: np.ndarray):
    """The total potential energy at ``x + t Φ`` as a function of ``t`` (springs as vectors)."""
    springs = problem.springs
    ends = springs.ends
    d0 = x[ends[:, 1]] - x[ends[:, 0]]
    dphi = phi[ends[:, 1]] - phi[ends[:, 0]]
    free = problem.free
    loads = problem.external.ravel()[free]
    work0 = float(loads @ x.ravel()[free])
    work1 = float(loads @ phi.ravel()[free])

    def energy(t: float) -> float:
        d = d0 + t * dphi
        lengths = np.sqrt(np.einsum("ij,ij->i", d, d))
        return springs_energy(lengths, springs) - work0 - t * work1

    return energy


def _golden_section(f, low: float, high: float) -> float:
    """The minimum of a unimodal ``f`` on [low, high] (a bounded number of steps)."""
    a, b = low, high
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(_REFINE):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


def least_energy(problem: Problem, lengths: np.ndarray) -> bool:
    """For an equilibrium whose springs have ``lengths``: True when it is provably the lowest.

    Where no spring that resists compression is shorter than its rest length, the
    energy equals its convex relaxation — each elastic spring's or cable's ½ k (l − L)²
    kept only where l > L (a convex, non-decreasing function of the convex l, so convex
    in the positions), struts dropped — and the relaxation is nowhere above the energy.
    An equilibrium there is a stationary point of the convex relaxation, so its minimum,
    and no form of the model has less energy. Cables (tension-only springs) may be
    slack; a strut (compression-only) must be slack; force-density springs (rest length
    0) are convex as they are, and so must every element set beyond the spring table be
    (:attr:`Problem.others_convex`). The equilibrium is to the solver's tolerance, and so
    is the claim.
    """
    if not problem.others_convex:
        return False
    springs = problem.springs
    short = lengths < springs.rest_lengths * (1.0 - 1e-12)
    compressed = short & (springs.behavior != TENSION_ONLY) & (springs.k > 0)
    return not compressed.any()
