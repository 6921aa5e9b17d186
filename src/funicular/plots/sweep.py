"""Figures of a sweep: a gallery of the forms and metrics against the parameters.

Both read a sweep's output folder (see :mod:`funicular.sweep`) and write a PNG
(or any format matplotlib knows, by the file's suffix). matplotlib is imported
only when a figure is drawn, and through its object API (no pyplot state).
"""

from __future__ import annotations

import math
import os
import textwrap
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelError
from ..sweep.table import best_variant, read_journal, read_spec

__all__ = ["check_forms", "gallery", "gallery_rows", "metrics_plot", "project", "read_form"]


def _load(directory: str | os.PathLike) -> tuple[Path, dict[str, Any], list[dict[str, Any]]]:
    directory = Path(directory)
    spec_path = directory / "sweep.json"
    if not spec_path.exists():
        raise ModelError(f"{directory} is not a sweep folder (no sweep.json)")
    spec = read_spec(spec_path)
    rows = [r for _, r in sorted(read_journal(directory / "rows.jsonl", spec).items())]
    if not rows:
        raise ModelError(f"{directory} holds no finished variant yet")
    names = [p["name"] for p in spec["parameters"]]
    rows.sort(key=lambda r: (tuple(r[n] for n in names), r["variant"]))
    return directory, spec, rows


def project(positions: np.ndarray, planar: str | None = None) -> np.ndarray:
    """(n, 2) drawing coordinates: the x–z or y–z elevation, or an isometric view.

    >>> project(np.array([[1.0, 0.0, 2.0]]), planar="xz").tolist()
    [[1.0, 2.0]]
    """
    x, y, z = positions[:, 0], positions[:, 1], positions[:, 2]
    if planar == "xz":
        return np.column_stack([x, z])
    if planar == "yz":
        return np.column_stack([y, z])
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    return np.column_stack([(x - y) * c, (x + y) * s + z])


def _view(forms: list[dict[str, np.ndarray]]) -> str | None:
    points = np.concatenate([f["positions"] for f in forms])
    extent = np.ptp(points, axis=0)
    size = float(extent.max(initial=0.0)) or 1.0
    if extent[1] <= 1e-9 * size:
        return "xz"
    if extent[0] <= 1e-9 * size:
        return "yz"
    return None


def _form(directory: Path, variant: int) -> dict[str, np.ndarray] | None:
    path = directory / "forms" / f"variant-{variant:05d}.npz"
    if not path.exists():
        return None
    return read_form(path)


def read_form(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """A variant's form file (``forms/variant-NNNNN.npz``), checked before it is drawn.

    The arrays are read without unpickling anything (a form holds numbers only):
    ``positions`` (n, 3) and ``forces`` (m,) finite-or-NaN floats, ``ends`` (m, 2)
    particle indices below n.

    Raises
    ------
    ModelError
        Naming the file, when it is not such a form (not an npz archive, pickled
        objects, a missing array, wrong shapes).
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            if not hasattr(data, "files"):
                raise ValueError("it holds one array, not a form's archive")
            missing = [k for k in _FORM_ARRAYS if k not in data.files]
            if missing:
                raise ValueError(f"it has no {', '.join(missing)}")
            form = {k: np.asarray(data[k]) for k in _FORM_ARRAYS}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ModelError(f"{path}: not a variant's form: {_reason(exc)}") from None
    positions, forces, ends = form["positions"], form["forces"], form["ends"]
    numbers = all(a.dtype.kind in "fiu" for a in form.values())
    if not (numbers and positions.ndim == 2 and positions.shape[1:] == (3,)):
        raise ModelError(f"{path}: not a variant's form: positions are not (n, 3) numbers")
    if not (ends.ndim == 2 and ends.shape[1:] == (2,) and forces.shape == (len(ends),)):
        raise ModelError(f"{path}: not a variant's form: ends and forces do not match")
    if ends.dtype.kind not in "iu" or (
        ends.size and not 0 <= ends.min() <= ends.max() < len(positions)
    ):
        raise ModelError(f"{path}: not a variant's form: ends are not particle indices")
    return form


_FORM_ARRAYS = ("positions", "forces", "ends")


def _reason(exc: BaseException) -> str:
    text = str(exc).strip()
    if isinstance(exc, zipfile.BadZipFile):
        return "it is not a whole .npz (zip) archive"
    if isinstance(exc, EOFError):
        return "it is empty or cut short"
    if "Object arrays" in text:
        return "it holds Python objects, and a form holds numbers only"
    if "pickle" in text:
        return "it is not an .npz archive of arrays (reading it would unpickle Python objects)"
    return text or type(exc).__name__


def check_forms(directory: str | os.PathLike) -> int:
    """Read every form in a sweep folder's ``forms/`` (:func:`read_form`); return how many.

    Run before a resumed sweep draws its figures, so that a corrupt form is refused
    before anything is written.
    """
    forms = Path(directory) / "forms"
    paths = sorted(forms.glob("*.npz")) if forms.is_dir() else []
    for path in paths:
        read_form(path)
    return len(paths)


def _label(row: dict[str, Any], names: list[str]) -> str:
    return "\n".join(f"{n} = {row[n]:.4g}" for n in names)


def gallery_rows(
    rows: list[dict[str, Any]], max_panels: int, best: dict[str, Any] | None = None
) -> list[dict[str, Any]]:
    """The rows the gallery draws: all, or ``max_panels`` evenly spaced ones with ``best``.

    >>> [r["variant"] for r in gallery_rows([{"variant": k} for k in range(10)], 4)]
    [0, 3, 6, 9]
    """
    if max_panels < 1:
        raise ModelError(f"max_panels must be >= 1, got {max_panels}")
    if len(rows) <= max_panels:
        return list(rows)
    picks = [int(i) for i in np.linspace(0, len(rows) - 1, max_panels).round()]
    if best is not None and best in rows and rows.index(best) not in picks:
        index = rows.index(best)
        nearest = min(range(len(picks)), key=lambda i: abs(picks[i] - index))
        picks[nearest] = index
    return [rows[i] for i in sorted(set(picks))]


def gallery(
    directory: str | os.PathLike,
    path: str | os.PathLike,
    *,
    metric: str = "load_path",
    max_panels: int = 36,
    dpi: int = 110,
) -> Path:
    """Small multiples of the forms, coloured by force, ordered by the parameters.

    Red is tension, blue compression, on one colour scale for all panels. The
    variant with the smallest ``metric`` among the converged ones is framed.
    With more than ``max_panels`` variants, evenly spaced ones are drawn (the
    best always among them).

    Returns the path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    from ..model import write_text_atomic

    directory, spec, rows = _load(directory)
    names = [p["name"] for p in spec["parameters"]]
    best = best_variant(rows, metric)
    rows = gallery_rows(rows, max_panels, best)
    forms = {r["variant"]: _form(directory, r["variant"]) for r in rows}
    drawn = [f for f in forms.values() if f is not None]
    view = _view(drawn) if drawn else None
    fmax = max((float(np.abs(f["forces"]).max(initial=0.0)) for f in drawn), default=0.0) or 1.0
    norm = Normalize(-fmax, fmax)
    cmap = "coolwarm"

    count = len(rows)
    cols = max(1, math.ceil(math.sqrt(count)))
    lines = math.ceil(count / cols)
    fig = Figure(figsize=(2.4 * cols, 2.2 * lines + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(lines, cols, squeeze=False)).ravel()
    for ax in axes[count:]:
        ax.set_axis_off()
    for ax, row in zip(axes, rows, strict=False):
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_aspect("equal", adjustable="datalim")
        form = forms[row["variant"]]
        title = f"#{row['variant']}  " + _label(row, names)
        if form is None:
            ax.text(
                0.5,
                0.5,
                "failed:\n"
                + textwrap.fill((row.get("error") or row.get("reason") or "not solved")[:120], 30),
                ha="center",
                va="center",
                fontsize=6,
                transform=ax.transAxes,
            )
        else:
            uv = project(form["positions"], view)
            segments = uv[form["ends"]]
            lc = LineCollection(segments, cmap=cmap, norm=norm, linewidths=0.8)
            lc.set_array(form["forces"])
            ax.add_collection(lc)
            ax.autoscale_view()
            if not row.get("converged"):
                title += "\n(not converged)"
        ax.set_title(title, fontsize=7)
        is_best = best is not None and row["variant"] == best["variant"]
        for spine in ax.spines.values():
            spine.set_edgecolor("goldenrod" if is_best else "0.8")
            spine.set_linewidth(2.5 if is_best else 0.6)
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cmap),
        ax=list(axes[:count]),
        orientation="horizontal",
        shrink=0.6,
        label="force (+ tension, − compression)" + (f"; framed: least {metric}" if best else ""),
    )
    fig.suptitle(f"{spec['target']}: {spec['variants']} variants", fontsize=10)
    return _save(fig, path, dpi, write_text_atomic)


def _save(fig: Any, path: str | os.PathLike, dpi: int, write: Any) -> Path:
    import io

    path = Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi, format=path.suffix.lstrip(".") or "png")
    write(path, buffer.getvalue())
    return path


def metrics_plot(
    directory: str | os.PathLike,
    path: str | os.PathLike,
    *,
    metrics: list[str] | tuple[str, ...] = ("load_path", "sag"),
    best: str = "load_path",
    dpi: int = 110,
) -> Path:
    """Chosen metrics against the first swept parameter, marking the best variant.

    A grid sweep draws one line per combination of the other parameters (up to
    eight labelled; more are drawn thin and grey); a random sweep is a scatter
    plot coloured by the second parameter. Variants that did not converge are
    left out. The converged variant with the least ``best`` is starred.

    Returns the path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..model import write_text_atomic
    from ..sweep import METRICS

    for m in metrics:
        if m not in METRICS or METRICS[m][0] not in ("float", "int"):
            raise ModelError(f"{m!r} is not a numeric metric of the sweep table")
    directory, spec, rows = _load(directory)
    names = [p["name"] for p in spec["parameters"]]
    x_name, others = names[0], names[1:]
    good = [r for r in rows if r.get("converged")]
    winner = best_variant(rows, best)
    fig = Figure(figsize=(5.5, 2.8 * len(metrics) + 0.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(len(metrics), 1, squeeze=False)).ravel()
    for ax, m in zip(axes, metrics, strict=True):
        if spec["mode"] == "random" and others:
            sc = ax.scatter(
                [r[x_name] for r in good],
                [r[m] for r in good],
                c=[r[others[0]] for r in good],
                s=12,
                cmap="viridis",
            )
            fig.colorbar(sc, ax=ax, label=others[0])
        else:
            series: dict[tuple, list[dict[str, Any]]] = {}
            for r in good:
                series.setdefault(tuple(r[n] for n in others), []).append(r)
            many = len(series) > 8
            for key, points in series.items():
                points.sort(key=lambda r: r[x_name])
                label = ", ".join(f"{n}={v:.4g}" for n, v in zip(others, key, strict=True))
                ax.plot(
                    [r[x_name] for r in points],
                    [r[m] for r in points],
                    marker="" if many else "o",
                    markersize=3,
                    linewidth=0.6 if many else 1.2,
                    color="0.6" if many else None,
                    label=None if (many or not label) else label,
                )
            if others and not many and series:  # no line, no legend (matplotlib warns)
                ax.legend(fontsize=7)
        if winner is not None:
            ax.plot(
                [winner[x_name]],
                [winner[m]],
                marker="*",
                markersize=14,
                color="goldenrod",
                markeredgecolor="k",
                linestyle="none",
                label=f"least {best}: #{winner['variant']}",
            )
            ax.legend(fontsize=7)
        ax.set_xlabel(x_name)
        ax.set_ylabel(m.replace("_", " "))
        ax.grid(True, linewidth=0.3)
    left_out = len(rows) - len(good)
    note = f" ({left_out} not converged, left out)" if left_out else ""
    fig.suptitle(f"{spec['target']}: metrics of {len(rows)} variants{note}", fontsize=10)
    return _save(fig, path, dpi, write_text_atomic)
