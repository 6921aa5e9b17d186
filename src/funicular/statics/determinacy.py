"""Static and kinematic determinacy of a pin-jointed network (any dimension).

The equilibrium matrix ``A`` of a network at a geometry maps the bar forces
t (m,), + tension, to the forces the bars exert on the free degrees of
freedom; in equilibrium with the applied loads f (on the free dofs)::

    A t = f,       A[:, s] = -u_s on the free dofs of particle i,  +u_s on those of j

for spring s from particle i to j with unit vector u_s = (x_j - x_i) / l_s. Its
transpose is the compatibility matrix: Aᵀ d = e (elongations from small
displacements). With r the rank of A (size n_free × b):

- s = b - r independent states of self-stress (A t = 0): forces that need no load;
- m = n_free - r inextensional mechanisms (Aᵀ d = 0): motions that stretch no bar;
- Maxwell's counting rule b - d·j + c = s - m holds (d = 2 in a plane, 3 in space).

The network is *statically determinate* when s = 0 (equilibrium alone fixes the
forces, as in the paper's chain networks with three springs per junction); it
is also a mechanism when m > 0, which is how hanging chains and nets find
their form: they move under the loads until tension stiffens every mechanism.

The rank comes from a dense SVD with the tolerance σ_max · max(n_free, b) · ε
(numpy's ``matrix_rank`` rule; ``rtol`` overrides the factor of σ_max). For
networks with more than ``dense_limit`` free dofs (default 400) an SVD would
cost O(n³). There s is counted instead as the number of eigenvalues of the
sparse b × b matrix AᵀA below (1e-7 σ)² (σ² ≥ σ_max², the Gershgorin bound),
found by shift-invert Lanczos, up to 12 of them; m then follows from the
counting rule. When all 12 are that small, or beyond ``sparse_limit`` free
dofs, s and m are reported as lower bounds (max(0, ±(b - d·j + c)) for the
counting rule) with ``exact = False``. The sparse route returns the
self-stress basis but no mechanism modes.

Examples
--------
A triangle pinned at one corner and on a roller at another is just rigid:

>>> import numpy as np
>>> from funicular import Model
>>> from funicular.statics.determinacy import determinacy
>>> m = Model(positions=[[0, 0, 0], [2, 0, 0], [1, 0, 1]], springs_ends=[[0, 1], [1, 2], [2, 0]],
...           springs_stiffness=[1.0] * 3, fixed=[[1, 1, 1], [0, 1, 1], [0, 1, 0]])
>>> d = determinacy(m)
>>> d.dimension, d.self_stress_states, d.mechanisms, d.determinate
(2, 0, 0, True)
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

from ..errors import ModelError
from ..model import Model

__all__ = [
    "Determinacy",
    "equilibrium_matrix",
    "PLANE_RTOL",
    "plane_axes",
    "determinacy",
    "determinacy_summary",
    "add_self_stress",
]

DENSE_LIMIT = 400
SPARSE_LIMIT = 300_000
SUMMARY_SPARSE_LIMIT = 30_000  # the command-line summary stays within a few seconds
SPARSE_STATES = 12  # the sparse route counts at most this many states of self-stress
SPARSE_RTOL = 1e-7  # singular values below SPARSE_RTOL · σ_max count as zero there


class Determinacy(NamedTuple):
    """What :func:`determinacy` returns.

    Attributes
    ----------
    dimension : int
        2 for a network lying in a coordinate plane, else 3.
    axes : tuple of int
        The coordinate axes analysed (e.g. (0, 2) for the x-z plane).
    bars, joints, constraints : int
        b, j and c of the counting rule (c counts restrained dofs within ``axes``).
    free_dofs : int
        d·j - c.
    counting : int
        b - d·j + c, which equals s - m.
    rank : int or None
        Rank of the equilibrium matrix (None when not computed).
    self_stress_states, mechanisms : int
        s and m (lower bounds when ``exact`` is False).
    determinate : bool
        s == 0: statically determinate.
    exact : bool
        Whether s and m come from the rank (True) or only from the counting rule.
    method : str
        ``"svd"``, ``"sparse"`` (s from the smallest eigenvalues of AᵀA) or ``"counting"``.
    tolerance : float
        Singular values at or below it count as zero.
    singular_values : (min(n_free, b),) float
        Of the equilibrium matrix, decreasing (empty when not computed).
    self_stress : (b, s) float
        Orthonormal basis of the states of self-stress (bar forces, + tension).
    mechanism_modes : (m, n, 3) float
        Orthonormal basis of the inextensional mechanisms as particle displacements
        (dense route only; empty otherwise).
    note : str
        A sentence on what the numbers mean for this network.
    """

    dimension: int
    axes: tuple
    bars: int
    joints: int
    constraints: int
    free_dofs: int
    counting: int
    rank: int | None
    self_stress_states: int
    mechanisms: int
    determinate: bool
    exact: bool
    method: str
    tolerance: float
    singular_values: np.ndarray
    self_stress: np.ndarray
    mechanism_modes: np.ndarray
    note: str

    def to_dict(self) -> dict[str, Any]:
        """The JSON-friendly part (counts, flags and words; no bases)."""
        return {
            "self_stress_states": int(self.self_stress_states),
            "mechanisms": int(self.mechanisms),
            "determinate": bool(self.determinate),
            "exact": bool(self.exact),
            "dimension": int(self.dimension),
            "axes": "".join("xyz"[a] for a in self.axes),
            "bars": int(self.bars),
            "joints": int(self.joints),
            "constraints": int(self.constraints),
            "free_dofs": int(self.free_dofs),
            "counting_rule": int(self.counting),
            "rank": None if self.rank is None else int(self.rank),
            "method": self.method,
            "tolerance": float(self.tolerance),
            "note": self.note,
        }


#: A network lies in a coordinate plane when the spread of its coordinates across the
#: plane is at most this times its overall size: well above the round-off a solve or a
#: file leaves on a drawn plane, far below any out-of-plane shape a designer means.
PLANE_RTOL = 1e-9


def plane_axes(positions: np.ndarray, *, rtol: float = PLANE_RTOL) -> tuple[int, ...]:
    """The axes spanned by a network: two for one lying in a coordinate plane, else (0, 1, 2).

    The one planarity test of funicular (the analyses and the figures both use
    it). A network is planar along axis a when the spread of its coordinates
    along a is at most ``rtol`` (:data:`PLANE_RTOL`) times its overall size. Of
    the two candidate planes of a straight line, the x-z plane (hanging chains)
    is preferred, then y-z.

    >>> plane_axes(np.array([[0.0, 0, 0], [1, 0, -1], [2, 0, 0]]))
    (0, 2)
    >>> plane_axes(np.array([[0.0, 1e-12, 0], [1, 0, -1], [2, 0, 0]]))
    (0, 2)
    >>> plane_axes(np.array([[0.0, 1e-3, 0], [1, 0, -1], [2, 0, 0]]))
    (0, 1, 2)
    """
    x = np.asarray(positions, float)
    if len(x) == 0:
        return (0, 1, 2)
    spread = x.max(axis=0) - x.min(axis=0)
    size = float(spread.max())
    flat = spread <= rtol * max(size, np.finfo(float).tiny)
    for normal in (1, 0, 2):  # prefer x-z, then y-z, then x-y
        if flat[normal]:
            return tuple(a for a in range(3) if a != normal)
    return (0, 1, 2)


def _free_map(model: Model, axes: tuple[int, ...]) -> tuple[np.ndarray, int]:
    """(n, len(axes)) index of each free dof among the analysed axes (-1 when restrained)."""
    free = ~model.fixed[:, list(axes)]
    index = np.full(free.shape, -1, np.int64)
    index[free] = np.arange(int(free.sum()))
    return index, int(free.sum())


def equilibrium_matrix(
    model: Model, positions: np.ndarray | None = None, *, axes: tuple[int, ...] | None = None
) -> sp.csr_matrix:
    """The equilibrium matrix A (n_free × b) at ``positions`` (default the model's).

    Rows are the free dofs along ``axes`` (default: :func:`plane_axes`), in
    particle order then axis order; columns are the springs. ``A @ t`` is the
    load on the free dofs that bar forces ``t`` (+ tension) balance.

    Raises
    ------
    ModelError
        When a spring has zero length (no direction).
    """
    x = model.positions if positions is None else np.asarray(positions, float)
    axes = plane_axes(x) if axes is None else tuple(axes)
    index, nf = _free_map(model, axes)
    ends = model.springs_ends
    d = x[ends[:, 1]] - x[ends[:, 0]]
    lengths = np.linalg.norm(d, axis=1)
    if np.any(lengths == 0):
        s = int(np.flatnonzero(lengths == 0)[0])
        raise ModelError(f"spring {s} has zero length: its direction is undefined")
    u = (d / lengths[:, None])[:, list(axes)]
    rows, cols, vals = [], [], []
    springs = np.arange(len(ends))
    for end, sign in ((0, -1.0), (1, 1.0)):
        dof = index[ends[:, end]]
        keep = dof >= 0
        rows.append(dof[keep])
        cols.append(np.broadcast_to(springs[:, None], dof.shape)[keep])
        vals.append(sign * u[keep])
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(nf, len(ends)),
    )


def determinacy(
    model: Model,
    positions: np.ndarray | None = None,
    *,
    dimension: int | None = None,
    rtol: float | None = None,
    dense_limit: int = DENSE_LIMIT,
    sparse_limit: int = SPARSE_LIMIT,
) -> Determinacy:
    """Rank of the equilibrium matrix, s, m and their bases.

    Parameters
    ----------
    model : Model
    positions : (n, 3) float, optional
        The geometry to analyse (default the model's drawn positions); pass an
        equilibrium's positions to analyse the hanging form.
    dimension : {2, 3}, optional
        Force a planar (2) or spatial (3) analysis; default: 2 when the network
        lies in a coordinate plane.
    rtol : float, optional
        Singular values ≤ ``rtol`` · σ_max count as zero; default max(n_free, b) · ε.
    dense_limit : int
        Largest number of free dofs analysed by dense SVD (default 400).
    sparse_limit : int
        Beyond ``dense_limit`` and up to this many free dofs (default 300000),
        s is counted by a sparse eigen-solver (see the module notes); beyond it
        only the counting rule is evaluated.
    """
    x = model.positions if positions is None else np.asarray(positions, float)
    if x.shape != model.positions.shape:
        raise ModelError(f"positions must have shape {model.positions.shape}, got {x.shape}")
    axes = plane_axes(x)
    if len(axes) == 2 and dimension is None:
        normal = ({0, 1, 2} - set(axes)).pop()
        if np.any(model.external_forces[:, normal] != 0):
            axes = (0, 1, 2)  # a flat net loaded out of its plane is spatial
    if dimension is not None:
        if dimension not in (2, 3):
            raise ModelError(f"dimension must be 2 or 3, got {dimension!r}")
        if dimension == 3:
            axes = (0, 1, 2)
        elif len(axes) != 2:
            raise ModelError("the network does not lie in a coordinate plane; use dimension=3")
    dim = len(axes)
    b, j = model.n_springs, model.n_particles
    c = int(model.fixed[:, list(axes)].sum())
    nf = dim * j - c
    count = b - nf
    n = model.n_particles
    if nf > dense_limit:
        return _sparse_determinacy(model, x, axes, b, j, c, nf, count, sparse_limit)
    A = equilibrium_matrix(model, x, axes=axes).toarray()
    if min(A.shape) == 0:
        sv = np.zeros(0)
        rank = 0
        tol = 0.0
        u_full = np.eye(nf)
        vt_full = np.eye(b)
    else:
        u_full, sv, vt_full = np.linalg.svd(A, full_matrices=True)
        factor = max(nf, b) * np.finfo(float).eps if rtol is None else float(rtol)
        tol = float(sv[0] * factor) if len(sv) else 0.0
        rank = int(np.sum(sv > tol))
    s_count, m_count = b - rank, nf - rank
    self_stress = vt_full[rank:].T.copy()
    modes = np.zeros((m_count, n, 3))
    if m_count:
        index, _ = _free_map(model, axes)
        basis = u_full[:, rank:]
        for k, a in enumerate(axes):
            free = index[:, k] >= 0
            modes[:, free, a] = basis[index[free, k]].T
    return Determinacy(
        dim,
        axes,
        b,
        j,
        c,
        nf,
        count,
        rank,
        s_count,
        m_count,
        s_count == 0,
        True,
        "svd",
        tol,
        sv,
        self_stress,
        modes,
        _words(s_count, m_count, exact=True).lstrip("; "),
    )


def _sparse_determinacy(model, x, axes, b, j, c, nf, count, sparse_limit) -> Determinacy:
    import scipy.sparse.linalg as spla

    dim, n = len(axes), model.n_particles
    empty = (np.zeros(0), np.zeros((b, 0)), np.zeros((0, n, 3)))
    s_low, m_low = max(0, count), max(0, -count)
    if nf <= sparse_limit and b > SPARSE_STATES + 1:
        A = equilibrium_matrix(model, x, axes=axes)
        gram = (A.T @ A).tocsc()
        top = float(spla.norm(gram, 1))  # ≥ λ_max
        shift = 1e-10 * top
        k = SPARSE_STATES
        try:
            values, vectors = spla.eigsh(gram, k=k, sigma=-shift, which="LM")
        except (RuntimeError, spla.ArpackError, spla.ArpackNoConvergence):
            values = None
        if values is not None:
            tol = SPARSE_RTOL * np.sqrt(top)  # Gershgorin bound on σ_max²: no extra solve
            small = values < tol * tol
            zero = int(np.sum(small))
            if zero < k:
                s_count, m_count = zero, zero - count
                basis = np.linalg.qr(vectors[:, small])[0] if zero else np.zeros((b, 0))
                return Determinacy(
                    dim,
                    axes,
                    b,
                    j,
                    c,
                    nf,
                    count,
                    b - zero,
                    s_count,
                    m_count,
                    s_count == 0,
                    True,
                    "sparse",
                    float(tol),
                    np.zeros(0),
                    basis,
                    np.zeros((0, n, 3)),
                    _words(s_count, m_count, exact=True).lstrip("; "),
                )
            s_low = max(s_low, k)
            m_low = max(m_low, k - count)
    note = (
        f"{nf} free dofs: counting rule only (b - {dim}j + c = {count}), so at least "
        f"{s_low} state(s) of self-stress and {m_low} mechanism(s)"
    )
    return Determinacy(
        dim,
        axes,
        b,
        j,
        c,
        nf,
        count,
        None,
        s_low,
        m_low,
        False,
        False,
        "counting",
        float("nan"),
        *empty,
        note + _words(s_low, m_low, exact=False),
    )


def _words(s: int, m: int, *, exact: bool) -> str:
    at_least = "" if exact else "at least "
    if s == 0 and exact:
        statics = "statically determinate: equilibrium alone fixes the forces"
    elif s == 0:
        statics = "static determinacy unknown without the rank"
    else:
        statics = (
            f"statically indeterminate with {at_least}{s} state(s) of self-stress: "
            "the forces depend on lengths and stiffnesses"
        )
    if m == 0:
        kinematics = "no mechanism" if exact else ""
    else:
        kinematics = (
            f"{at_least}{m} inextensional mechanism(s): the form moves under load until "
            "tension stiffens them"
        )
    return "; " + "; ".join(p for p in (statics, kinematics) if p)


def determinacy_summary(model: Model, positions: np.ndarray | None = None) -> tuple[str, str]:
    """One line on determinacy and a warning ('' when m = 0) for the command line.

    Cheap for big models: beyond :data:`DENSE_LIMIT` free dofs s is counted by a
    sparse eigen-solver, beyond :data:`SUMMARY_SPARSE_LIMIT` (about 10⁴
    particles) by the counting rule only.
    """
    d = determinacy(model, positions, sparse_limit=SUMMARY_SPARSE_LIMIT)
    plane = "".join("xyz"[a] for a in d.axes)
    kind = "determinate" if d.determinate else "indeterminate"
    if not d.exact:
        kind = "determinacy from the counting rule only"
    line = (
        f"network: {kind} ({'planar ' + plane if d.dimension == 2 else 'spatial'}; "
        f"b = {d.bars}, j = {d.joints}, c = {d.constraints}, "
        f"s = {d.self_stress_states}{'' if d.exact else '+'}, "
        f"m = {d.mechanisms}{'' if d.exact else '+'})"
    )
    if not d.exact:
        line += f"; {d.free_dofs} free dofs: bounds only, `funicular statics` ranks A sparsely"
    warning = ""
    from ..elements import element_sets, general_sets

    beyond = general_sets(element_sets(model))
    if beyond:  # rods, hinges, links also hold the form: a springs' mechanism may not move
        count: dict[str, int] = {}
        for s in beyond:
            count[s.kind] = count.get(s.kind, 0) + len(s)
        kinds = ", ".join(f"{n} {kind!r}" for kind, n in sorted(count.items()))
        return line + f"; springs only: the model's {kinds} elements also hold it", ""
    if d.mechanisms > 0:
        moving = ""
        if d.mechanism_modes.shape[0]:
            amplitude = np.linalg.norm(d.mechanism_modes, axis=2).max(axis=0)
            movers = np.flatnonzero(amplitude > 1e-8)
            shown = ", ".join(str(int(i)) for i in movers[:12])
            more = f" and {len(movers) - 12} more" if len(movers) > 12 else ""
            moving = f"; particles that move: {shown}{more}"
        warning = (
            f"warning: {d.mechanisms}{'' if d.exact else '+'} inextensional mechanism(s) at this "
            f"geometry: the form will move (fall) until the springs' tension holds it{moving}"
        )
        from ..solvers.static import unsupported_particles

        falling, _ = unsupported_particles(model)
        if falling:
            shown = ", ".join(str(int(i)) for i in falling[:12])
            more = f" and {len(falling) - 12} more" if len(falling) > 12 else ""
            warning += f"; nothing holds particles {shown}{more}: they fall for ever"
    return line, warning


def add_self_stress(
    model: Model,
    positions: np.ndarray,
    amplitudes: Any,
    *,
    states: np.ndarray | None = None,
    forces: np.ndarray | None = None,
) -> tuple[Model, np.ndarray]:
    """Prestress a form by adding states of self-stress, keeping its geometry.

    The bar forces become t + S α (S the self-stress basis at ``positions``,
    α the ``amplitudes``); the rest lengths are changed so that every spring
    carries its new force at its current length. The returned model has the
    form as its positions, and it is in equilibrium there to round-off.

    Parameters
    ----------
    model : Model
    positions : (n, 3) float
        An equilibrium form of ``model``.
    amplitudes : (s,) float
        One amplitude (a force) per state.
    states : (b, s) float, optional
        The states to add (default: the basis from :func:`determinacy`).
    forces : (b,) float, optional
        The current forces (default: from the model at ``positions``).

    Returns
    -------
    model : Model
        A copy with ``positions`` and the new rest lengths.
    forces : (b,) float
        The new bar forces.

    Raises
    ------
    ModelError
        When the amplitudes do not match the states, a spring would need a
        non-positive rest length, or a cable / strut would have to change sign.
    """
    from ..analysis import springs_forces

    x = np.asarray(positions, float)
    if states is None:
        states = determinacy(model, x).self_stress
    states = np.asarray(states, float).reshape(model.n_springs, -1)
    alpha = np.atleast_1d(np.asarray(amplitudes, float))
    if alpha.shape != (states.shape[1],):
        raise ModelError(
            f"{states.shape[1]} state(s) of self-stress need as many amplitudes, got {len(alpha)}"
        )
    t = springs_forces(model, x) if forces is None else np.asarray(forces, float)
    new = t + states @ alpha
    lengths = np.linalg.norm(x[model.springs_ends[:, 1]] - x[model.springs_ends[:, 0]], axis=1)
    from ..model import COMPRESSION_ONLY, TENSION_ONLY

    wrong = ((model.springs_behavior == TENSION_ONLY) & (new < 0)) | (
        (model.springs_behavior == COMPRESSION_ONLY) & (new > 0)
    )
    if wrong.any():
        s = int(np.flatnonzero(wrong)[0])
        raise ModelError(
            f"spring {s} is a {('cable', 'strut')[model.springs_behavior[s] == COMPRESSION_ONLY]} "
            f"but would carry {new[s]:.6g}; choose other amplitudes"
        )
    ea = model.springs_EA
    has_ea = np.isfinite(ea)
    rest = np.where(
        has_ea,
        lengths * ea / np.where(has_ea, ea + new, 1.0),
        lengths - new / np.where(has_ea, 1.0, model.springs_stiffness),
    )
    if np.any(~(rest > 0)):
        s = int(np.flatnonzero(~(rest > 0))[0])
        raise ModelError(
            f"spring {s} would need rest length {rest[s]:.6g} to carry {new[s]:.6g}; "
            "the amplitude is too large for its stiffness"
        )
    return model.replace(validate=False, positions=x, springs_rest_lengths=rest), new
