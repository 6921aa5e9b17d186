"""Drawings of the statics: the form and force diagrams, states of self-stress and mechanisms.

Every function draws on a fresh matplotlib figure (never pyplot's global
state) and returns it; the computations they draw live in
:mod:`funicular.statics`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ModelError
from ..model import Model
from ..statics.determinacy import Determinacy
from ..statics.graphic import ForceDiagram, force_diagram

__all__ = ["force_polygon_figure", "plot_states", "plot_statics"]


def _finish(fig: Any, path: Any) -> Any:
    """Lay ``fig`` out, write it to ``path`` when given, return it."""
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig


def plot_states(
    model: Model,
    positions: np.ndarray | None,
    result: Determinacy,
    path: Any = None,
    *,
    count: int = 3,
):
    """Draw up to ``count`` states of self-stress and mechanisms of ``result``.

    Self-stress: members blue in tension, red in compression, line width by
    |t|. Mechanisms: the displacement of each particle as an arrow. Planar
    networks are drawn in their plane, spatial ones in 3D. Returns the
    matplotlib figure; writes it to ``path`` when given.
    """
    from matplotlib.figure import Figure

    x = model.positions if positions is None else np.asarray(positions, float)
    states = [("self-stress", k) for k in range(min(count, result.self_stress.shape[1]))]
    states += [("mechanism", k) for k in range(min(count, len(result.mechanism_modes)))]
    if not states:
        raise ModelError("nothing to draw: no state of self-stress and no mechanism mode")
    axes = list(result.axes)
    spatial = len(axes) == 3
    fig = Figure(figsize=(4.2 * len(states), 4.2))
    size = float(np.ptp(x, axis=0).max()) or 1.0
    for panel, (kind, k) in enumerate(states, start=1):
        ax = fig.add_subplot(1, len(states), panel, **({"projection": "3d"} if spatial else {}))
        if kind == "self-stress":
            t = result.self_stress[:, k]
            big = float(np.abs(t).max()) or 1.0
            for s, (i, j) in enumerate(model.springs_ends):
                colour = "tab:blue" if t[s] > 0 else "tab:red" if t[s] < 0 else "0.8"
                width = 0.5 + 3.0 * abs(t[s]) / big
                ax.plot(*x[[i, j]][:, axes].T, color=colour, lw=width)
        else:
            for i, j in model.springs_ends:
                ax.plot(*x[[i, j]][:, axes].T, color="0.6", lw=0.8)
            d = result.mechanism_modes[k][:, axes]
            scale = 0.15 * size / (float(np.abs(d).max()) or 1.0)
            base = x[:, axes]
            if spatial:
                ax.quiver(*base.T, *(scale * d).T, color="tab:green")
            else:
                ax.quiver(
                    *base.T,
                    *(scale * d).T,
                    color="tab:green",
                    angles="xy",
                    scale_units="xy",
                    scale=1.0,
                )
        if not spatial:
            _frame(ax, x[:, axes], size)
        ax.set_title(f"{kind} {k + 1}")
    return _finish(fig, path)


def _frame(ax: Any, points: np.ndarray, size: float) -> None:
    """Equal axes round ``points``, with a margin: never an empty extent.

    A form with no width along an axis (a chain hanging straight down from two
    coincident supports) would leave matplotlib an empty view, whose transform
    cannot be inverted (arrows are drawn through it).
    """
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = (low + high) / 2, max(float((high - low).max()), size) * 0.6
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")


def plot_statics(
    diagram: ForceDiagram,
    path: Any = None,
    *,
    overlays: list[ForceDiagram] | None = None,
    utilisation: np.ndarray | None = None,
    title: str = "",
):
    """Draw the form diagram beside its force diagram (the paper's Fig. 4).

    Tension members are red, compression members blue, as in every figure
    (solid in the form, thick in the force diagram); external forces are grey arrows. Each
    diagram in ``overlays`` (the same network in another equilibrium, e.g. with
    a self-stress) is drawn dashed over the force diagram, its points that
    moved labelled with primes (c', d'). With ``utilisation`` (b,) members
    with a buckling utilisation above 1 are drawn in orange.

    Returns the matplotlib figure; writes it to ``path`` when given.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5.2))
    ax_form, ax_force = fig.subplots(1, 2)
    d = diagram
    form = d.form
    ends_spaces = d.member_spaces
    colours = np.where(d.forces > 0, "tab:red", np.where(d.forces < 0, "tab:blue", "0.6"))
    if utilisation is not None:
        colours = np.where(np.asarray(utilisation) > 1.0, "tab:orange", colours)
    # form diagram: members and their Bow's labels via the spaces' letters
    for s, (i, j) in enumerate(d.members):
        ax_form.plot(*form[[i, j]].T, color=colours[s], lw=2)
    ax_form.plot(*form.T, "o", color="k", ms=3)
    for e in d.externals:
        i, f = e["particle"], e["force"]
        u = f / np.linalg.norm(f) * d.ray_length
        if e["direction"] > 0:
            start, delta = form[i], u
        else:
            start, delta = form[i] - u, u
        ax_form.plot(*np.array([start, start + delta]).T, alpha=0.0)
        ax_form.annotate(
            "",
            xy=start + delta,
            xytext=start,
            arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 1.2},
        )
    ax_form.plot(*d.anchors.T, alpha=0.0)
    for name, anchor in zip(d.spaces, d.anchors, strict=True):
        ax_form.text(*anchor, name, ha="center", va="center", fontsize=11, weight="bold")
    ax_form.set_aspect("equal")
    ax_form.set_title("form diagram")
    # force diagram
    pts = d.points
    for s, (lft, rgt) in enumerate(ends_spaces):
        ax_force.plot(*pts[[lft, rgt]].T, color=colours[s], lw=2.5)
    for e in d.externals:
        lft, rgt = e["spaces"]
        ax_force.plot(*pts[[lft, rgt]].T, color="0.4", lw=1.2)
    for k, name in enumerate(d.spaces):
        ax_force.text(*pts[k], " " + name.lower(), fontsize=11, va="bottom")
    ax_force.plot(*pts.T, ".", color="k", ms=3)
    for o in overlays or []:
        ospan = float(np.ptp(pts, axis=0).max()) or 1.0
        for s, (lft, rgt) in enumerate(o.member_spaces):
            c = "tab:red" if o.forces[s] > 0 else "tab:blue" if o.forces[s] < 0 else "0.6"
            ax_force.plot(*o.points[[lft, rgt]].T, color=c, lw=1.2, ls="--")
        for k, name in enumerate(o.spaces):
            if k < len(pts) and np.linalg.norm(o.points[k] - pts[k]) <= 1e-6 * ospan:
                continue
            ax_force.text(*o.points[k], " " + name.lower() + "'", fontsize=11, va="top")
    ax_force.set_aspect("equal")
    ax_force.set_title("force diagram (red tension, blue compression)")
    if title:
        fig.suptitle(title)
    return _finish(fig, path)


def force_polygon_figure(
    model: Model,
    positions: np.ndarray | None = None,
    *,
    overlays: list[tuple[Model, np.ndarray]] | None = None,
    title: str | None = None,
):
    """Form and force diagrams of ``model`` at ``positions`` as a matplotlib figure.

    ``overlays``: other (model, positions) equilibria of the same network,
    drawn dashed with primed letters (the paper's c'd').
    """
    diagram = force_diagram(model, positions)
    others = [force_diagram(m, x) for m, x in (overlays or [])]
    return plot_statics(diagram, overlays=others, title=model.name if title is None else title)
