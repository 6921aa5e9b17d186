"""Length-true forms: rest lengths such that every spring hangs at its design length.

The paper's future work: "solutions without distortions of the original
geometry can be accomplished by updating the length of each element to
maintain its initial length". An elastic spring stretches by N / k, so the
hanging form of springs with rest length L is the form of a chain slightly
longer than L. Here the rest lengths are updated until, in equilibrium, every
spring has its design length L_d: the form of the inextensible hanging model
of those lengths.

The update keeps each spring's current force N and asks for the design length
at that force::

    L0 <- L_d - N / k                  (stiffness k given)
    L0 <- L_d · EA / (EA + N)          (axial rigidity EA given, k = EA / L0)

and re-solves from the previous form. The new forces differ from the old ones
only by the small change of shape, so the length error shrinks by about the
ratio of the springs' strain to one at each step (fast for stiff springs).
The loop stops when the largest relative length error |l - L_d| / L_d is at
most ``tolerance`` (default 1e-9, at most 1e-2: a spring further from its design
length than that is not length-true), or after ``max_iterations`` updates.

Examples
--------
>>> from funicular.examples import catenary
>>> from funicular.statics.lengthtrue import length_true
>>> model = catenary(7)
>>> lt = length_true(model, lengths="rest")
>>> lt.converged, bool(lt.length_error <= 1e-9)
(True, True)
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

from .._validate import LARGEST, SMALLEST
from ..errors import ModelError, quote
from ..linalg import pivoting_lu
from ..model import COMPRESSION_ONLY, TENSION_ONLY, Model
from ..options import MAX_TOLERANCE, tolerance_bound_message
from ..solvers.static import solve

__all__ = ["LENGTH_ERROR_MEANING", "LengthTrue", "design_lengths", "length_true", "scaled_lengths"]

#: Why a length tolerance above :data:`funicular.options.MAX_TOLERANCE` is refused.
LENGTH_ERROR_MEANING = "a relative length error above that is not length-true"

NEWTON_FROM = 1e-3  # "auto" switches to Newton once the length error is this small


class LengthTrue(NamedTuple):
    """What :func:`length_true` returns.

    Attributes
    ----------
    model : Model
        A copy of the model with the rest lengths found.
    result : Equilibrium
        Its equilibrium: the length-true form.
    design_lengths : (m,) float
    length_error : float
        Largest |l - L_d| / L_d at the answer.
    converged : bool
        Whether ``length_error <= tolerance`` (and the equilibrium converged).
    iterations : int
        Rest-length updates made.
    history : tuple of float
        ``length_error`` after the first solve and after each update.
    reason : str
    """

    model: Model
    result: Any
    design_lengths: np.ndarray
    length_error: float
    converged: bool
    iterations: int
    history: tuple
    reason: str


def design_lengths(model: Model, lengths: Any = "drawn") -> np.ndarray:
    """The design lengths: ``"drawn"`` (distances in the model), ``"rest"`` or an array (m,).

    Each must lie from :data:`~funicular._validate.SMALLEST` to
    :data:`~funicular._validate.LARGEST` (the range of a rest length).
    """
    if isinstance(lengths, str):
        if lengths == "drawn":
            x = model.positions
            out = np.linalg.norm(x[model.springs_ends[:, 1]] - x[model.springs_ends[:, 0]], axis=1)
        elif lengths == "rest":
            out = np.array(model.springs_rest_lengths, float)
        else:
            raise ModelError(f"lengths must be 'drawn', 'rest' or an array, got {quote(lengths)}")
    else:
        out = np.array(lengths, float).reshape(-1)
        if out.shape != (model.n_springs,):
            raise ModelError(f"lengths must give {model.n_springs} values, got {out.size}")
    bad = ~(np.isfinite(out) & (out > 0))
    if bad.any():
        s = int(np.flatnonzero(bad)[0])
        raise ModelError(f"spring {s} has design length {out[s]!r}; it must be positive")
    s = _outside(out)
    if s is not None:
        raise ModelError(f"spring {s} has design length {out[s]:.6g}; {_RANGE}")
    return out


_RANGE = f"a length must be from {SMALLEST:.3g} to {LARGEST:.3g}"


def _outside(lengths: np.ndarray) -> int | None:
    """The first of ``lengths`` outside the range of a rest length, or None."""
    bad = ~((lengths >= SMALLEST) & (lengths <= LARGEST))
    return int(np.argmax(bad)) if bad.any() else None


def scaled_lengths(model: Model, factor: float) -> np.ndarray:
    """``factor`` times the drawn lengths as design lengths, refused unless each is in range.

    A factor that makes a length underflow or overflow (or leave the range of
    :func:`design_lengths`) is refused naming the spring, with no floating-point
    warning.

    >>> from funicular.examples import catenary
    >>> scaled_lengths(catenary(7), 1e-300)
    Traceback (most recent call last):
    ...
    funicular.errors.ModelError: scale 1e-300 gives spring 0 the design length 1.25e-300 \
(1.25 × 1e-300); a length must be from 7.46e-155 to 1.34e+154
    """
    drawn = design_lengths(model, "drawn")
    with np.errstate(over="ignore", under="ignore"):
        out = float(factor) * drawn
    s = _outside(out)
    if s is not None:
        raise ModelError(
            f"scale {factor:g} gives spring {s} the design length {out[s]:.6g} "
            f"({drawn[s]:.6g} × {factor:g}); {_RANGE}"
        )
    return out


def _rest_lengths(model: Model, target: np.ndarray, forces: np.ndarray) -> np.ndarray:
    ea = model.springs_EA
    has_ea = np.isfinite(ea)
    k = model.springs_stiffness
    with np.errstate(divide="ignore", invalid="ignore"):
        by_ea = target * ea / (ea + forces)
        by_k = target - forces / k
    return np.where(has_ea, by_ea, by_k)


class _Anderson:
    """Anderson acceleration (type II) of the fixed point L = G(L)."""

    def __init__(self, depth: int) -> None:
        self.depth = int(depth)
        self.xs: list[np.ndarray] = []
        self.fs: list[np.ndarray] = []

    def step(self, x: np.ndarray, gx: np.ndarray) -> np.ndarray:
        """The next iterate from the current one ``x`` and its image ``gx``."""
        if self.depth <= 0:
            return gx
        f = gx - x
        self.xs.append(x.copy())
        self.fs.append(f)
        if len(self.xs) > self.depth + 1:
            self.xs.pop(0)
            self.fs.pop(0)
        if len(self.xs) < 2:
            return gx
        df = np.column_stack([b - a for a, b in zip(self.fs[:-1], self.fs[1:], strict=True)])
        dx = np.column_stack([b - a for a, b in zip(self.xs[:-1], self.xs[1:], strict=True)])
        gamma = np.linalg.lstsq(df, f, rcond=None)[0]
        out = gx - (dx + df) @ gamma
        if not np.all(np.isfinite(out) & (out > 0)):
            self.xs, self.fs = [], []
            return gx
        return out


def _inextensible_newton(
    model: Model,
    x0: np.ndarray,
    q0: np.ndarray,
    target: np.ndarray,
    tolerance: float,
    max_iterations: int,
) -> tuple[np.ndarray, np.ndarray, int, str]:
    """Newton on equilibrium with force densities q and the length constraints l = L_d.

    Unknowns: the free coordinates x and one force density q per spring (N = q l).
    Equations: Σ q (x_j - x_i) + f = 0 on the free dofs and l(x) = L_d. Returns
    (x, q, iterations, '' on success or why it stopped).
    """
    n, ends = model.n_particles, model.springs_ends
    m = len(ends)
    free = ~model.fixed
    dof = np.full((n, 3), -1, np.int64)
    nf = int(free.sum())
    dof[free] = np.arange(nf)
    f_ext = model.external_forces
    scale = float(np.sum(np.linalg.norm(f_ext, axis=1))) or 1.0
    i, j = ends[:, 0], ends[:, 1]
    di, dj = dof[i], dof[j]
    springs = np.arange(m)

    def residual(x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = x[j] - x[i]
        pull = q[:, None] * d
        r = f_ext.copy()
        np.add.at(r, i, pull)
        np.subtract.at(r, j, pull)
        return r[free], np.linalg.norm(d, axis=1) - target

    def merit(r: np.ndarray, g: np.ndarray) -> float:
        return float(np.sum((r / scale) ** 2) + np.sum((g / target) ** 2))

    x, q = x0.copy(), q0.copy()
    r, g = residual(x, q)
    merits: list[float] = []
    for it in range(max_iterations + 1):
        if (
            np.max(np.abs(g) / target, initial=0.0) <= tolerance
            and np.max(np.abs(r), initial=0.0) <= 1e-13 * scale
        ):
            return x, q, it, ""
        if it == max_iterations:
            return x, q, it, f"Newton stopped after {it} iterations"
        d = x[j] - x[i]
        u = d / np.linalg.norm(d, axis=1)[:, None]
        rows, cols, vals = [], [], []
        for a in range(3):
            for pa, pb, sign in ((di, di, -1.0), (dj, dj, -1.0), (di, dj, 1.0), (dj, di, 1.0)):
                ok = (pa[:, a] >= 0) & (pb[:, a] >= 0)
                rows.append(pa[ok, a])
                cols.append(pb[ok, a])
                vals.append(sign * q[ok])
            for p_, sign in ((di, 1.0), (dj, -1.0)):
                ok = p_[:, a] >= 0
                rows.append(p_[ok, a])
                cols.append(nf + springs[ok])
                vals.append(sign * d[ok, a])
                rows.append(nf + springs[ok])
                cols.append(p_[ok, a])
                vals.append(-sign * u[ok, a])
        jac = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(nf + m, nf + m),
        )
        rhs = -np.concatenate([r, g])
        lu_solve = pivoting_lu(jac, 0.0)
        if lu_solve is None:
            return x, q, it, "singular system (states of self-stress or loose mechanisms)"
        step = lu_solve(rhs)
        if not np.all(np.isfinite(step)) or np.linalg.norm(jac @ step - rhs) > 1e-6 * max(
            np.linalg.norm(rhs), 1e-300
        ):
            return x, q, it, "singular system (states of self-stress or loose mechanisms)"
        dx = np.zeros((n, 3))
        dx[free] = step[:nf]
        dq = step[nf:]
        phi, t = merit(r, g), 1.0
        merits.append(phi)
        if len(merits) > 4 and phi > 0.5 * merits[-4]:
            return x, q, it, "Newton stagnated (a nearly singular system)"
        for _ in range(40):
            x_new, q_new = x + t * dx, q + t * dq
            r_new, g_new = residual(x_new, q_new)
            if merit(r_new, g_new) < phi or t < 1e-6:
                break
            t *= 0.5
        x, q, r, g = x_new, q_new, r_new, g_new
    return x, q, max_iterations, f"Newton stopped after {max_iterations} iterations"


def length_true(
    model: Model,
    *,
    lengths: Any = "drawn",
    tolerance: float = 1e-9,
    max_iterations: int = 100,
    solve_tolerance: float | None = None,
    positions: np.ndarray | None = None,
    method: str = "auto",
    anderson: int = 5,
    **options: Any,
) -> LengthTrue:
    """Find rest lengths such that every spring has its design length in equilibrium.

    Parameters
    ----------
    model : Model
    lengths : "drawn", "rest" or (m,) float
        The design lengths (default: the lengths as drawn).
    tolerance : float
        Largest relative length error accepted (default 1e-9, at most 1e-2).
    max_iterations : int
        Bound on the rest-length updates (default 100).
    solve_tolerance : float, optional
        Relative residual of each equilibrium (default: ``tolerance`` / 100,
        at least 1e-13).
    positions : (n, 3) float, optional
        Start of the first solve (default: the model's positions).
    method : {"auto", "newton", "update"}
        ``"newton"``: the force-density route, Newton's method on the
        equilibrium of force densities q (N = q l) together with the length
        constraints l = L_d, from the elastic form; quadratic convergence, but
        singular where states of self-stress leave the forces undetermined.
        ``"update"``: the rest-length update iteration only. ``"auto"``
        (default): rest-length updates until the length error is below 1e-3,
        then Newton, then updates again if Newton's system is singular.
    anderson : int
        Depth of the Anderson acceleration of the updates (default 5; 0 for
        plain updates). A proposed rest length is only accepted while every
        rest length stays positive; otherwise the plain update is used.
    **options
        Passed to :func:`funicular.solve`.

    Raises
    ------
    ModelError
        For bad design lengths or tolerances, or a cable / strut whose design
        length is the wrong side of what it can carry.
    """
    if not tolerance > 0:
        raise ModelError(f"tolerance must be > 0, got {quote(tolerance)}")
    if tolerance > MAX_TOLERANCE:
        raise ModelError(
            f"tolerance {tolerance_bound_message(float(tolerance), LENGTH_ERROR_MEANING)}"
        )
    if int(max_iterations) < 0:
        raise ModelError(f"max_iterations must be >= 0, got {quote(max_iterations)}")
    if method not in ("auto", "newton", "update"):
        raise ModelError(f"method must be 'auto', 'newton' or 'update', got {quote(method)}")
    target = design_lengths(model, lengths)
    solve_tol = max(tolerance / 100.0, 1e-13) if solve_tolerance is None else solve_tolerance
    current = model.copy()
    result = solve(current, warm_start=positions, tolerance=solve_tol, **options)
    history: list[float] = []
    reason = ""
    iterations = 0
    note = ""
    newton_tried = method == "update"
    mixer = _Anderson(depth=anderson)
    while True:
        error = float(np.max(np.abs(result.lengths - target) / target, initial=0.0))
        history.append(error)
        # each equilibrium is asked for tolerance / 100, which for a small, stiff model can lie
        # below the round-off floor of its forces: at that floor it is exact to working precision
        settled = result.converged or result.roundoff_limited
        if not settled:
            reason = f"the equilibrium did not converge: {result.reason}"
            break
        if error <= tolerance:
            reason = f"every spring within {tolerance:g} of its design length"
            break
        if not newton_tried and (error <= NEWTON_FROM or method == "newton"):
            newton_tried = True
            q0 = np.asarray(result.forces) / np.asarray(result.lengths)
            x, q, steps, why = _inextensible_newton(
                current, np.asarray(result.positions), q0, target, tolerance / 10.0, 30
            )
            rest = _rest_lengths(current, target, q * target)
            if not why and not np.all(np.isfinite(rest) & (rest > 0)):
                why = "a spring would need a non-positive rest length"
            if not why:
                current = current.replace(validate=False, springs_rest_lengths=rest)
                result = solve(current, warm_start=x, tolerance=solve_tol, **options)
                note = f"force-density Newton ({steps} iterations); "
                continue
            note = f"force-density Newton failed ({why}); "
            if method == "newton":
                reason = "no rest-length updates (method='newton')"
                break
        if iterations >= int(max_iterations):
            reason = f"stopped after {iterations} updates with length error {error:.3e}"
            break
        rest = _rest_lengths(current, target, np.asarray(result.forces))
        beh = current.springs_behavior
        slack = np.asarray(result.forces) == 0
        # a slack cable or strut carries nothing: give it its design length
        rest = np.where(slack & ((beh == TENSION_ONLY) | (beh == COMPRESSION_ONLY)), target, rest)
        bad = ~(np.isfinite(rest) & (rest > 0))
        if bad.any():
            s = int(np.flatnonzero(bad)[0])
            raise ModelError(
                f"spring {s} cannot carry {result.forces[s]:.6g} at its design length "
                f"{target[s]:.6g} with a positive rest length (too soft for this load)"
            )
        rest = mixer.step(current.springs_rest_lengths, rest)
        current = current.replace(validate=False, springs_rest_lengths=rest)
        iterations += 1
        result = solve(current, warm_start=result.positions, tolerance=solve_tol, **options)
    converged = bool(settled and history[-1] <= tolerance)
    return LengthTrue(
        current, result, target, history[-1], converged, iterations, tuple(history), note + reason
    )
