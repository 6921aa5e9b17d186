"""Figures of an optimisation: the form before and after, the loss, each goal's error.

Drawn on fresh Agg figures like :mod:`funicular.plots.figures` (headless, thread-safe);
:func:`funicular.plots.figures.save` writes them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model import Model
from .figures import _figure, _force_label, _force_norm, draw_form, planar_axes

__all__ = ["optimization_figure"]


def optimization_figure(model: Model, before: Any, result: Any, *, title: str | None = None) -> Any:
    """Before / after forms (coloured by force), the loss history and the goals' errors.

    Parameters
    ----------
    model : Model
        The model as drawn (before optimising).
    before : Equilibrium
        Its equilibrium before optimising.
    result : Optimization
        What :func:`funicular.design.optimize` returned.
    """
    x0 = np.asarray(before.positions, float)
    x1 = np.asarray(result.equilibrium.positions, float)
    f0, f1 = np.asarray(before.forces), np.asarray(result.equilibrium.forces)
    plane = planar_axes(np.vstack([x0, x1]))
    fig = _figure(12.0, 8.5)
    kw = {} if plane else {"projection": "3d"}
    axes = [fig.add_subplot(2, 2, 1, **kw), fig.add_subplot(2, 2, 2, **kw)]
    norm = _force_norm(np.concatenate([f0, f1]))
    draw_form(axes[0], model, x0, f0, plane=plane, norm=norm,
              title=f"before: loss {result.loss_initial:.3g}")  # fmt: skip
    lines = draw_form(axes[1], result.model, x1, f1, plane=plane, norm=norm,
                      title=f"after: loss {result.loss:.3g}")  # fmt: skip
    if not plane:  # one view box for both, so that the change reads at a glance
        both = np.vstack([x0, x1])
        low, high = both.min(axis=0), both.max(axis=0)
        for ax in axes:
            ax.set_xlim(low[0], high[0])
            ax.set_ylim(low[1], high[1])
            ax.set_zlim(low[2], high[2] + 1e-9)
    bar = fig.colorbar(lines, ax=axes, shrink=0.8, location="right", aspect=30)
    bar.set_label(_force_label(model))
    ax = fig.add_subplot(2, 2, 3)
    history = np.maximum(np.asarray(result.history, float), np.finfo(float).tiny)
    ax.semilogy(np.arange(len(history)), history, color="black")
    ax.axhline(max(result.loss, np.finfo(float).tiny), color="tab:green", lw=0.8, ls="--",
               label=f"result: {result.loss:.3g}")  # fmt: skip
    ax.legend(loc="upper right")
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss")
    ax.set_title(f"{result.method}: {result.iterations} iterations, {result.seconds:.2f} s")
    ax.grid(True, which="both", alpha=0.3)
    ax = fig.add_subplot(2, 2, 4)
    goals = result.goals
    labels = [f"{g['goal']} {g['kind']}" for g in goals]
    width = 0.38
    at = np.arange(len(goals))
    floor = np.finfo(float).tiny
    ax.bar(at - width / 2, [max(g["relative_worst_initial"], floor) for g in goals], width,
           color="0.7", label="before")  # fmt: skip
    ax.bar(at + width / 2, [max(g["relative_worst"], floor) for g in goals], width,
           color="tab:green", label="after")  # fmt: skip
    ax.set_yscale("log")
    ax.set_xticks(at, labels, rotation=20, ha="right")
    ax.set_ylabel("worst error / the goal's scale (span, mean member force)")
    ax.set_title("goals")
    ax.legend()
    fig.suptitle(title if title is not None else f"design by goals: {model.name or 'model'}")
    return fig
