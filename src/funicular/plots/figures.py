"""Matplotlib views of forms and results (PNG and SVG, no display needed).

Every function draws on a fresh :class:`matplotlib.figure.Figure` with the Agg
canvas (never pyplot's global state), so it works on a headless machine and
from threads; matplotlib is imported only when a figure is drawn.
:func:`save` writes a figure as ``BASE.png`` and ``BASE.svg``, each through a
temporary file and a rename.

Colours: tension is red, compression blue, the shade grows with the force;
supports are black triangles.

Examples
--------
>>> from funicular import solve
>>> from funicular.examples import build
>>> from funicular.plots.figures import form_figure
>>> model = build("three-bar")
>>> fig = form_figure(model, solve(model))
>>> len(fig.axes)  # hanging, standing, colour bar
3
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import springs_forces, standing_positions, vertical_axis
from ..model import Model, write_text_atomic
from ..statics.catenary import catenary_comparison, catenary_study
from ..statics.determinacy import PLANE_RTOL, plane_axes

__all__ = [
    "save",
    "draw_form",
    "form_figure",
    "convergence_figure",
    "catenary_comparison",
    "catenary_study",
    "catenary_figure",
    "snapshots_figure",
    "three_bar_forces",
    "three_bar_figure",
    "height_contour_figure",
    "planar_axes",
    "net_corners",
]


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Any, base: str | os.PathLike) -> list[Path]:
    """Write ``fig`` as ``base.png`` and ``base.svg`` (atomically); return the paths."""
    base = Path(base)
    paths = []
    for ext in ("png", "svg"):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=ext)
        path = base.with_name(base.name + "." + ext)
        write_text_atomic(path, buffer.getvalue())
        paths.append(path)
    return paths


def planar_axes(positions: np.ndarray, tol: float = PLANE_RTOL) -> tuple[int, int] | None:
    """The two axes spanning a planar form (x-z, y-z or x-y), or None for a 3D form.

    :func:`funicular.statics.determinacy.plane_axes` decides, with the same
    tolerance, so a figure draws in 2D exactly the forms the analyses treat as planar.
    """
    axes = plane_axes(positions, rtol=tol)
    return (axes[0], axes[1]) if len(axes) == 2 else None


def _force_colormap():
    import matplotlib
    from matplotlib.colors import ListedColormap

    blues = matplotlib.colormaps["Blues"](np.linspace(1.0, 0.35, 128))
    reds = matplotlib.colormaps["Reds"](np.linspace(0.35, 1.0, 128))
    return ListedColormap(np.vstack([blues, reds]), name="funicular_forces")


def _force_norm(forces: np.ndarray):
    from matplotlib.colors import Normalize

    top = float(np.abs(forces).max(initial=0.0)) or 1.0
    return Normalize(vmin=-top, vmax=top)


def draw_form(
    ax: Any,
    model: Model,
    positions: np.ndarray,
    forces: np.ndarray,
    *,
    plane: tuple[int, int] | None = None,
    norm: Any = None,
    title: str = "",
    supports: bool = True,
    linewidth: float = 1.6,
) -> Any:
    """Draw the springs of ``model`` at ``positions`` coloured by ``forces`` on ``ax``.

    ``ax`` is a 2D axes when ``plane`` (two axis numbers) is given, a 3D one
    otherwise. Returns the line collection (for a colour bar).
    """
    cmap = _force_colormap()
    norm = norm or _force_norm(forces)
    ends = model.springs_ends
    names = "xyz"
    axis = vertical_axis(model)
    support_mask = model.fixed[:, axis] if model.n_particles else np.zeros(0, bool)
    if plane is not None:
        from matplotlib.collections import LineCollection

        segments = positions[ends][:, :, list(plane)]
        lines = LineCollection(segments, cmap=cmap, norm=norm, linewidths=linewidth)
        lines.set_array(np.asarray(forces, float))
        ax.add_collection(lines)
        free = ~model.fixed.all(axis=1)
        ax.plot(*positions[free][:, list(plane)].T, "o", ms=2.0, color="0.25", zorder=3)
        if supports and support_mask.any():
            ax.plot(
                *positions[support_mask][:, list(plane)].T,
                "^", ms=8, color="black", zorder=4, label="support",
            )  # fmt: skip
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.set_xlabel(f"{names[plane[0]]} [{model.units.get('length', '')}]")
        ax.set_ylabel(f"{names[plane[1]]} [{model.units.get('length', '')}]")
    else:
        from mpl_toolkits.mplot3d.art3d import Line3DCollection

        lines = Line3DCollection(positions[ends], cmap=cmap, norm=norm, linewidths=linewidth)
        lines.set_array(np.asarray(forces, float))
        ax.add_collection3d(lines)
        if supports and support_mask.any():
            ax.scatter(
                *positions[support_mask].T, marker="^", s=40, color="black", depthshade=False
            )
        _equal_3d(ax, positions)
        for a, setter in enumerate((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel)):
            setter(names[a])
    if title:
        ax.set_title(title)
    return lines


def _equal_3d(ax: Any, positions: np.ndarray) -> None:
    """Same scale on the three axes: limits from the data, box shaped like the data."""
    low, high = positions.min(axis=0), positions.max(axis=0)
    extent = high - low
    extent = np.maximum(extent, 0.02 * float(extent.max() or 1.0))
    centre = 0.5 * (low + high)
    ax.set_xlim(centre[0] - extent[0] / 2, centre[0] + extent[0] / 2)
    ax.set_ylim(centre[1] - extent[1] / 2, centre[1] + extent[1] / 2)
    ax.set_zlim(centre[2] - extent[2] / 2, centre[2] + extent[2] / 2)
    ax.set_box_aspect(tuple(extent / extent.max()))


def _force_label(model: Model) -> str:
    unit = model.units.get("force", "")
    return f"axial force [{unit}]  (+ tension red, − compression blue)"


def form_figure(
    model: Model,
    result: Any,
    *,
    positions: np.ndarray | None = None,
    forces: np.ndarray | None = None,
    title: str | None = None,
) -> Any:
    """The hanging form and, beside it, the inverted standing form, coloured by force.

    ``result`` is an :class:`~funicular.solvers.static.Equilibrium` (or None
    with ``positions``). In the standing form every force changes sign.
    """
    x = np.asarray(result.positions if positions is None else positions, float)
    f = np.asarray(
        (result.forces if result is not None else springs_forces(model, x)) if forces is None
        else forces
    )  # fmt: skip
    plane = planar_axes(x)
    up = standing_positions(model, x)
    fig = _figure(12.0, 5.0)
    kw = {} if plane else {"projection": "3d"}
    axes = [fig.add_subplot(1, 2, 1, **kw), fig.add_subplot(1, 2, 2, **kw)]
    norm = _force_norm(f)
    t, c = int((f > 0).sum()), int((f < 0).sum())
    lines = draw_form(
        axes[0], model, x, f, plane=plane, norm=norm,
        title=f"hanging form: {t} in tension, {c} in compression",
    )  # fmt: skip
    draw_form(
        axes[1], model, up, -f, plane=plane, norm=norm,
        title=f"standing (inverted) form: {t} in compression, {c} in tension",
    )  # fmt: skip
    bar = fig.colorbar(lines, ax=axes, shrink=0.8, location="bottom", aspect=40)
    bar.set_label(_force_label(model))
    fig.suptitle(title if title is not None else (model.name or "form"))
    return fig


def convergence_figure(result: Any, *, tolerance: float | None = None, title: str = "") -> Any:
    """Relative residual against iteration (log scale) of a static solve."""
    fig = _figure(6.0, 4.0)
    ax = fig.add_subplot()
    history = np.maximum(np.asarray(result.history, float), np.finfo(float).tiny)
    ax.semilogy(np.arange(len(history)), history, "o-", ms=3)
    if tolerance is not None:
        ax.axhline(tolerance, color="0.4", ls="--", lw=1, label=f"tolerance {tolerance:g}")
        ax.legend()
    ax.set_xlabel("iteration")
    ax.set_ylabel("relative residual (largest out-of-balance force / total load)")
    ax.set_title(title or f"convergence: {result.reason}")
    ax.grid(True, which="both", alpha=0.3)
    return fig


# --------------------------------------------------------------------- catenary (Fig. 6)
def catenary_figure(
    model: Model, positions: np.ndarray, study: list[dict[str, float]] | None = None
) -> Any:
    """The paper's Fig. 6: particles against the catenary, the % of sag table and the split."""
    c = catenary_comparison(model, positions)
    fig = _figure(13.0, 5.5)
    grid = fig.add_gridspec(1, 3, width_ratios=[1.5, 1.0, 1.2])
    ax = fig.add_subplot(grid[0])
    ax.plot(*c["curve"].T, "-", color="0.5", lw=1.2, label="inextensible catenary (same L, span)")
    ax.plot(
        *c["rigid"].T, "s", mfc="none", color="tab:green", ms=7, label="rigid links, same loads"
    )
    ax.plot(c["x"], c["z"], "o", color="tab:red", ms=4, label="particle-spring equilibrium")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x [{model.units.get('length', '')}]")
    ax.set_ylabel(f"z [{model.units.get('length', '')}]")
    ax.legend(loc="upper center", fontsize=8)
    ax.set_title(
        f"{len(c['x'])} masses, L = {c['length']:g}, span {c['span']:g}, sag {c['sag']:.4g}"
    )
    table_ax = fig.add_subplot(grid[1])
    table_ax.axis("off")
    rows = [
        [f"{i + 1}", f"{t:+.4f}", f"{d:+.4f}", f"{e:+.4f}"]
        for i, (t, d, e) in enumerate(
            zip(c["total"], c["discretisation"], c["extension"], strict=True)
        )
    ]
    table = table_ax.table(
        cellText=rows,
        colLabels=["mass", "total %", "lumping %", "stretch %"],
        loc="center",
    )
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table_ax.set_title("vertical difference from the catenary, % of sag")
    study_ax = fig.add_subplot(grid[2])
    if study:
        for ea in sorted({r["EA"] for r in study}):
            sel = [r for r in study if r["EA"] == ea]
            n = [r["masses"] for r in sel]
            study_ax.loglog(n, [r["total"] for r in sel], "o-", label=f"total, EA = {ea:g}")
        sel = [r for r in study if r["EA"] == max(r["EA"] for r in study)]
        study_ax.loglog(
            [r["masses"] for r in sel], [r["discretisation"] for r in sel], "k--",
            label="lumping alone (k → ∞)",
        )  # fmt: skip
        study_ax.set_xticks(sorted({r["masses"] for r in study}))
        study_ax.set_xticklabels([str(v) for v in sorted({r["masses"] for r in study})])
        study_ax.minorticks_off()
        study_ax.set_xlabel("number of masses")
        study_ax.set_ylabel("largest difference, % of sag")
        study_ax.legend(fontsize=8)
        study_ax.grid(True, which="both", alpha=0.3)
        study_ax.set_title("lumping ~ 1/n², stretch ~ 1/EA: both vanish")
    else:
        study_ax.axis("off")
    fig.suptitle("hanging chain vs. the catenary (paper, Fig. 6)")
    return fig


# ------------------------------------------------------------------ snapshots (Fig. 2)
def snapshots_figure(
    model: Model,
    times: Sequence[float],
    positions: Sequence[np.ndarray],
    *,
    equilibrium: np.ndarray | None = None,
    title: str = "",
) -> Any:
    """Forms at several times as the model falls (the paper's Fig. 2), side by side."""
    x = [np.asarray(p, float) for p in positions]
    stack = np.concatenate(x + ([equilibrium] if equilibrium is not None else []))
    plane = planar_axes(stack) or (0, 2)
    fig = _figure(4.0 * len(x), 3.8)
    axes = [fig.add_subplot(1, len(x), i + 1) for i in range(len(x))]
    low, high = stack[:, list(plane)].min(axis=0), stack[:, list(plane)].max(axis=0)
    pad = 0.05 * float((high - low).max())
    for ax, t, p in zip(axes, times, x, strict=True):
        if equilibrium is not None:
            ax.plot(*equilibrium[:, list(plane)].T, "-", color="0.75", lw=1, label="equilibrium")
        lines = p[model.springs_ends][:, :, list(plane)]
        for seg in lines:
            ax.plot(*seg.T, "-", color="tab:red", lw=1)
        ax.plot(*p[:, list(plane)].T, "o", ms=2.5, color="black")
        ax.set_xlim(low[0] - pad, high[0] + pad)
        ax.set_ylim(low[1] - pad, high[1] + pad)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t:g} s")
        ax.set_xlabel("xyz"[plane[0]])
    axes[0].set_ylabel("xyz"[plane[1]])
    if equilibrium is not None:
        axes[0].legend(loc="lower left", fontsize=8)
    fig.suptitle(title or f"{model.name}: released from the drawn position")
    return fig


# ---------------------------------------------------------------------- three bars (Fig. 4)
def three_bar_forces(model: Model, forces: np.ndarray) -> dict[str, float]:
    """Bar forces by Bow's name (``BC``, ``CD``, ``AD``) from the spring groups."""
    out = {}
    for s, group in enumerate(model.springs_groups):
        out[str(group) or f"spring {s}"] = float(forces[s])
    return out


def three_bar_figure(variants: Sequence[tuple[str, Model, Any]]) -> Any:
    """The three-bar form diagram with Bow's notation and each variant's bar forces.

    ``variants`` is a list of ``(label, model, result)``; the forms are drawn
    side by side, with the space labels A-D round the loaded node, and a table
    of the forces in BC, CD and AD for every variant.
    """
    fig = _figure(5.0 * len(variants) + 3.5, 5.0)
    grid = fig.add_gridspec(1, len(variants) + 1)
    forces_all = np.concatenate([np.asarray(r.forces) for _, _, r in variants])
    norm = _force_norm(forces_all)
    lines = None
    for i, (label, model, result) in enumerate(variants):
        ax = fig.add_subplot(grid[i])
        x = np.asarray(result.positions)
        lines = draw_form(ax, model, x, result.forces, plane=(0, 2), norm=norm, linewidth=3.0)
        node = int(np.flatnonzero(~model.fixed.all(axis=1))[0])
        p = x[node, [0, 2]]
        load = model.external_forces[node, [0, 2]]
        size = 0.25 * float(np.ptp(x[:, 2]) or 1.0)
        direction = load / (np.linalg.norm(load) or 1.0)
        ax.annotate(
            "", xy=p + direction * size, xytext=p,
            arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.5},
        )  # fmt: skip
        # Bow's space labels: angular gaps between the load and the bars, clockwise
        rays = {"load": math.atan2(direction[1], direction[0])}
        for s, group in enumerate(model.springs_groups):
            other = x[model.springs_ends[s][model.springs_ends[s] != node][0], [0, 2]]
            rays[str(group)] = math.atan2(*(other - p)[::-1])
        order = sorted(rays, key=lambda k: (rays["load"] - rays[k]) % (2 * math.pi))
        letters = "BCDA"
        for j, name in enumerate(order):
            a0 = rays[name]
            a1 = rays[order[(j + 1) % len(order)]]
            gap = (a0 - a1) % (2 * math.pi)
            mid = a0 - gap / 2
            ax.text(
                *(p + 1.2 * size * np.array([math.cos(mid), math.sin(mid)])),
                letters[j % 4], fontsize=14, ha="center", va="center", weight="bold",
            )  # fmt: skip
        for s, group in enumerate(model.springs_groups):
            mid = x[model.springs_ends[s]].mean(axis=0)[[0, 2]]
            ax.text(*mid, f" {group}\n {result.forces[s]:+.3f}", fontsize=9, color="0.15")
        ax.set_title(label)
    table_ax = fig.add_subplot(grid[-1])
    table_ax.axis("off")
    names = [str(g) for g in variants[0][1].springs_groups]
    cells = [
        [name] + [f"{three_bar_forces(m, r.forces)[name]:+.4f}" for _, m, r in variants]
        for name in names
    ]
    table = table_ax.table(
        cellText=cells, colLabels=["bar"] + [lab for lab, _, _ in variants], loc="center"
    )
    table.auto_set_font_size(False)
    table.set_fontsize(9)
    table.scale(1.0, 1.6)
    unit = variants[0][1].units.get("force", "")
    table_ax.set_title(f"bar forces [{unit}] (+ tension)")
    if lines is not None:
        bar = fig.colorbar(lines, ax=fig.axes[: len(variants)], location="bottom", shrink=0.8)
        bar.set_label(_force_label(variants[0][1]))
    fig.suptitle("point load on three bars, Bow's notation (paper, Fig. 4)")
    return fig


# ---------------------------------------------------------------------- grid shell (Fig. 7)
def height_contour_figure(model: Model, positions: np.ndarray, *, title: str = "") -> Any:
    """The standing (inverted) form as a shaded surface and a plan with height contours."""
    from matplotlib.tri import Triangulation

    up = standing_positions(model, positions)
    axis = vertical_axis(model)
    base = float(up[model.fixed[:, axis], axis].mean()) if model.fixed[:, axis].any() else 0.0
    z = up[:, 2] - base
    triangles = []
    for face in model.faces:
        for k in range(1, len(face) - 1):
            triangles.append((face[0], face[k], face[k + 1]))
    fig = _figure(12.0, 5.2)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    supports = model.fixed[:, axis]
    # the plan is drawn over the net as drawn (flat), where hanging folds do not overlap
    drawn_flat = float(np.ptp(model.positions[:, 2])) <= 1e-9 * float(np.ptp(model.positions))
    plan = model.positions if drawn_flat else up
    if triangles:
        tri = Triangulation(up[:, 0], up[:, 1], np.array(triangles))
        ax3.plot_trisurf(tri, up[:, 2], cmap="viridis", linewidth=0.1, edgecolor="0.3", alpha=0.95)
        flat = Triangulation(plan[:, 0], plan[:, 1], np.array(triangles))
        levels = ax2.tricontourf(flat, z, levels=14, cmap="viridis")
        ax2.tricontour(flat, z, levels=[0.0], colors="white", linewidths=1.2)
    else:
        levels = ax2.tricontourf(plan[:, 0], plan[:, 1], z, levels=14, cmap="viridis")
    ax3.scatter(*up[supports].T, marker="^", s=40, color="red", depthshade=False)
    _equal_3d(ax3, up)
    ax3.set_title("standing form")
    ax2.plot(*plan[supports][:, :2].T, "^", color="red", ms=8, label="supports")
    ax2.set_xlabel("x as drawn" if drawn_flat else "x")
    ax2.set_ylabel("y as drawn" if drawn_flat else "y")
    ax2.set_aspect("equal")
    ax2.legend(loc="upper right", fontsize=8)
    unit = model.units.get("length", "")
    corners = net_corners(model)
    ax2.set_title(
        f"height above the supports [{unit}]; white: the supports' level\n"
        + (
            f"corners rise to {float(z[corners].min()):.3g} .. {float(z[corners].max()):.3g}, "
            if corners.size
            else ""
        )
        + f"highest point {float(z.max()):.3g}"
    )
    bar = fig.colorbar(levels, ax=ax2)
    bar.set_label(f"height [{unit}]")
    fig.suptitle(title or f"{model.name}: the inverted shell")
    return fig


def net_corners(model: Model) -> np.ndarray:
    """Free particles joined by exactly two springs: the corners of a grid (may be empty)."""
    degree = np.bincount(model.springs_ends.ravel(), minlength=model.n_particles)
    return np.flatnonzero((degree == 2) & ~model.fixed.all(axis=1))
