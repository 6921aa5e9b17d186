"""Remedies for compression in hanging forms (the paper's section 6).

Elastic springs push as well as pull, so a hanging net may hold compression
members. The paper lists the remedies implemented here:

- :func:`tension_only` / :func:`solve_tension_only`: every spring becomes a
  cable (slack when shorter than its rest length) and the equilibrium is
  found again; the members that went slack are reported.
- :func:`remove_compression`: remove the compression members and re-solve,
  round after round until none remains, or until a removal would leave a
  mechanism (a part of the network that nothing holds), in which case the
  members needed to hold it are named and kept.
- :func:`subdivide_compression`: split a compression member into two springs
  joined by a new particle; a compressed two-spring strut with a free joint
  is unstable, so the joint moves aside and the pair can only pull. Done one
  member at a time (the most compressed first), re-solving after each.
- :func:`mesh_pattern`: particles joined to more than three springs, the
  source of static indeterminacy in a spatial net (three or fewer per
  particle keep a hanging network determinate).

Every remedy returns a :class:`Remedy` whose ``before`` and ``after`` are
:func:`form_report` dictionaries: counts of tension / compression / slack
members, the largest forces and the height of the form.

Examples
--------
>>> from funicular.examples import chain
>>> from funicular.statics.remedies import solve_tension_only
>>> r = solve_tension_only(chain(6, rest_length=2.0))
>>> r.after["compression"], r.converged
(0, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis import forces_summary, vertical_axis
from ..errors import ModelError
from ..model import TENSION_ONLY, Model
from ..solvers.static import solve, unsupported_particles

__all__ = [
    "Remedy",
    "form_report",
    "tension_only",
    "solve_tension_only",
    "remove_compression",
    "subdivide_compression",
    "mesh_pattern",
]


@dataclass(frozen=True, kw_only=True)
class Remedy:
    """What a remedy returns (built with keywords: ten fields are too many to pass by place).

    Attributes
    ----------
    model : Model
        The changed model (springs made cables, removed, or subdivided).
    result : Equilibrium
        Its equilibrium.
    before, after : dict
        :func:`form_report` of the original and of the remedied form.
    changed : list of int
        Springs of the *original* model that went slack / were removed / were subdivided.
    needed : list of int
        Compression springs that could not be removed without a mechanism.
    rounds : int
        Re-solves done after the first solve.
    converged : bool
        Whether the final equilibrium converged.
    reason : str
        Why the remedy stopped.
    history : list of dict
        One entry per round: what changed and how much compression remained.
    """

    model: Model
    result: Any
    before: dict
    after: dict
    changed: list
    needed: list
    rounds: int
    converged: bool
    reason: str
    history: list


def form_report(model: Model, result: Any) -> dict[str, Any]:
    """Counts and extremes of a solved form: tension / compression / slack, forces, height.

    ``height`` is the lowest particle's level along gravity relative to the
    supports' mean level (negative below them): the sag of a hanging form (0
    for a model of no particles).
    """
    axis = vertical_axis(model)
    up = -np.sign(model.gravity[axis]) if model.gravity[axis] else 1.0
    z = result.positions[:, axis] * up
    supports = model.fixed.any(axis=1)
    level = float(z[supports].mean()) if supports.any() else 0.0
    report: dict[str, Any] = dict(forces_summary(np.asarray(result.forces)))
    report.update(
        {
            "springs": int(model.n_springs),
            "particles": int(model.n_particles),
            "height": float(z.min() - level) if len(z) else 0.0,  # no particles: no sag
            "converged": bool(result.converged),
        }
    )
    return report


def _height_change(before: dict, after: dict) -> float:
    return after["height"] - before["height"]


def tension_only(model: Model) -> Model:
    """A copy of ``model`` with every spring a cable (tension only)."""
    behavior = np.full(model.n_springs, TENSION_ONLY, np.int8)
    return model.replace(validate=False, springs_behavior=behavior)


def _solve(model: Model, positions: np.ndarray | None, options: dict) -> Any:
    return solve(model, warm_start=positions, **options)


def solve_tension_only(model: Model, *, before: Any = None, **options: Any) -> Remedy:
    """Make every spring a cable and find the equilibrium again.

    Parameters
    ----------
    model : Model
    before : Equilibrium, optional
        The elastic solution, if already known (solved otherwise).
    **options
        Passed to :func:`funicular.solve`.
    """
    first = before if before is not None else _solve(model, None, options)
    cables = tension_only(model)
    result = _solve(cables, first.positions, options)
    slack = np.flatnonzero(np.asarray(result.forces) == 0).tolist()
    b, a = form_report(model, first), form_report(cables, result)
    went_slack = [int(s) for s in slack]
    return Remedy(
        model=cables,
        result=result,
        before=b,
        after=a,
        changed=went_slack,
        needed=[],
        rounds=1,
        converged=bool(result.converged),
        reason=f"{len(went_slack)} member(s) slack as cables; "
        f"height change {_height_change(b, a):+.6g}",
        history=[{"round": 1, "slack": went_slack, "compression": a["compression"]}],
    )


def _subset(model: Model, keep: np.ndarray) -> Model:
    """A copy of ``model`` with only the springs where ``keep`` is True."""
    return model.select_springs(keep)


def remove_compression(
    model: Model, *, max_rounds: int = 50, before: Any = None, **options: Any
) -> Remedy:
    """Remove compression members and re-solve until none remains.

    Each round removes every member in compression. When removing them would
    leave particles that nothing holds (along some axis with a load), the
    members touching those particles are kept as *needed* and the rest are
    removed; if nothing at all can be removed, the remedy stops and says so.
    When the form left after a removal finds no equilibrium, that round's
    members are put back, marked *needed*, and the rounds go on without them.

    Parameters
    ----------
    model : Model
    max_rounds : int
        Bound on the re-solves (default 50).
    before : Equilibrium, optional
        The elastic solution, if already known.
    **options
        Passed to :func:`funicular.solve`.
    """
    if max_rounds < 1:
        raise ModelError(f"max_rounds must be >= 1, got {max_rounds}")
    first = before if before is not None else _solve(model, None, options)
    original = np.arange(model.n_springs)  # original index of each current spring
    current, result = model, first
    removed: list[int] = []
    needed: set[int] = set()
    history: list[dict] = []
    reason = "no compression member"
    rounds = 0
    while True:
        f = np.asarray(result.forces)
        compressed = np.flatnonzero((f < 0) & ~np.isin(original, list(needed)))
        if compressed.size == 0:
            reason = (
                "no compression member left"
                if not needed
                else f"compression only in {len(needed)} member(s) needed against a mechanism"
            )
            break
        if rounds >= max_rounds:
            reason = (
                f"stopped after {max_rounds} rounds with {compressed.size} compression member(s)"
            )
            break
        keep = np.ones(current.n_springs, bool)
        keep[compressed] = False
        trial = _subset(current, keep)
        falling, _ = unsupported_particles(trial)
        if falling:
            touching = np.isin(current.springs_ends, falling).any(axis=1)
            hold = compressed[touching[compressed]]
            needed.update(int(original[s]) for s in hold)
            keep[hold] = True
            if keep.all():
                reason = (
                    "a mechanism would appear: members "
                    + ", ".join(str(s) for s in sorted(needed))
                    + " are needed to hold particles "
                    + ", ".join(str(int(i)) for i in falling[:12])
                )
                break
            trial = _subset(current, keep)
        gone = original[~keep].tolist()
        rounds += 1
        attempt = _solve(trial, result.positions, options)
        history.append(
            {
                "round": rounds,
                "removed": [int(s) for s in gone],
                "compression": int(np.sum(np.asarray(attempt.forces) < 0)),
                "converged": bool(attempt.converged),
            }
        )
        if not attempt.converged:
            # the removal left a form with no equilibrium: keep these members, go on without
            needed.update(int(s) for s in gone)
            history[-1]["restored"] = [int(s) for s in gone]
            continue
        removed.extend(int(s) for s in gone)
        original = original[keep]
        current, result = trial, attempt
    b, a = form_report(model, first), form_report(current, result)
    return Remedy(
        model=current,
        result=result,
        before=b,
        after=a,
        changed=sorted(removed),
        needed=sorted(needed),
        rounds=rounds,
        converged=bool(result.converged),
        reason=f"{reason}; {len(removed)} member(s) removed; "
        f"height change {_height_change(b, a):+.6g}",
        history=history,
    )


def _subdivide(model: Model, s: int, offset: float, mass_fraction: float) -> Model:
    """Split spring ``s`` in two (:meth:`Model.subdivided`), the joint moved along gravity."""
    i, j = (int(v) for v in model.springs_ends[s])
    x = model.positions
    mid = 0.5 * (x[i] + x[j])
    g = model.gravity
    gn = float(np.linalg.norm(g))
    if gn > 0:
        mid = mid + offset * float(np.linalg.norm(x[j] - x[i])) * g / gn
    masses = model.masses[model.masses > 0]
    mass = mass_fraction * (float(masses.mean()) if masses.size else 1.0)
    return model.subdivided(s, 2, mass=mass, points=mid[None])


def subdivide_compression(
    model: Model,
    *,
    max_rounds: int = 100,
    offset: float = 1e-2,
    mass_fraction: float = 1e-3,
    before: Any = None,
    **options: Any,
) -> Remedy:
    """Subdivide compression members one by one, re-solving after each.

    Each round splits the most compressed member into two springs (each half
    the rest length and twice the stiffness, so the pair is as stiff as the
    member) joined by a new particle of ``mass_fraction`` × the mean mass,
    started ``offset`` × the member length from the middle along gravity. The
    new joint cannot hold the pair straight in compression, so it moves aside.

    Parameters
    ----------
    model : Model
    max_rounds : int
        Bound on the subdivisions (default 100).
    offset, mass_fraction : float
        Start offset and mass of each new particle (see above).
    before : Equilibrium, optional
        The elastic solution, if already known.
    **options
        Passed to :func:`funicular.solve`.

    Notes
    -----
    Springs keep their indices; each subdivision appends one spring (the
    second half) and one particle, so ``changed`` lists original indices.
    """
    if max_rounds < 1:
        raise ModelError(f"max_rounds must be >= 1, got {max_rounds}")
    first = before if before is not None else _solve(model, None, options)
    current, result = model, first
    origin = list(range(model.n_springs))  # original spring of each current spring
    changed: list[int] = []
    history: list[dict] = []
    rounds = 0
    reason = "no compression member"
    while True:
        f = np.asarray(result.forces)
        if not np.any(f < 0):
            reason = "no compression member left"
            break
        if rounds >= max_rounds:
            reason = f"stopped after {max_rounds} subdivisions with {int(np.sum(f < 0))} left"
            break
        s = int(np.argmin(f))
        staged = current.replace(validate=False, positions=np.array(result.positions, float))
        current = _subdivide(staged, s, offset, mass_fraction)
        origin.append(origin[s])
        changed.append(origin[s])
        rounds += 1
        start = current.positions.copy()
        result = _solve(current, start, options)
        history.append(
            {
                "round": rounds,
                "subdivided": origin[s],
                "force": float(f[s]),
                "compression": int(np.sum(np.asarray(result.forces) < 0)),
                "converged": bool(result.converged),
            }
        )
        if not result.converged:
            reason = f"the equilibrium did not converge after subdividing: {result.reason}"
            break
    b, a = form_report(model, first), form_report(current, result)
    unique = sorted(set(changed))
    return Remedy(
        model=current,
        result=result,
        before=b,
        after=a,
        changed=unique,
        needed=[],
        rounds=rounds,
        converged=bool(result.converged),
        reason=f"{reason}; {rounds} subdivision(s) of {len(unique)} member(s); "
        f"height change {_height_change(b, a):+.6g}",
        history=history,
    )


def mesh_pattern(model: Model, *, limit: int = 3) -> dict[str, Any]:
    """Flag free particles with more than ``limit`` springs (default 3).

    In a spatial hanging network each particle with three springs or fewer
    keeps the network statically determinate (the paper); particles with more
    are where states of self-stress, and so compression, can arise.

    Returns
    -------
    dict
        ``flagged`` (particle indices), ``degrees`` (histogram
        {springs per particle: count} over the free particles) and ``note``.

    >>> from funicular.examples import grid
    >>> mesh_pattern(grid(4, inset=0))["flagged"]
    [5, 6, 9, 10]
    """
    degree = np.bincount(model.springs_ends.ravel(), minlength=model.n_particles)
    free = ~model.fixed.all(axis=1)
    flagged = np.flatnonzero(free & (degree > limit)).tolist()
    values, counts = np.unique(degree[free], return_counts=True)
    note = (
        f"{len(flagged)} free particle(s) with more than {limit} springs: "
        "sources of static indeterminacy"
        if flagged
        else f"every free particle has at most {limit} springs"
    )
    return {
        "flagged": [int(i) for i in flagged],
        "degrees": {int(v): int(c) for v, c in zip(values, counts, strict=True)},
        "note": note,
    }
