"""What the live viewer draws, as plain arrays: no viser, no threads.

Springs become coloured line segments (tension red, compression blue, slack
grey, the shade growing with the force), supports become markers, a click
ray picks the nearest particle or spring. Everything here is a vectorised
function of (model, positions, forces) so it can be tested without a browser
and stays fast at 10⁵ particles.

Examples
--------
>>> import numpy as np
>>> springs_colors(np.array([2.0, -1.0, 0.0])).tolist()
[[200, 30, 30], [20, 60, 200], [170, 170, 170]]
>>> pick_particle((0, 0, 10), (0, 0, -1), np.array([[0.0, 0, 0], [1.0, 0, 0]]))
0
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis import standing_positions
from ..io.result import StateResult, state_result
from ..model import Model

__all__ = [
    "TENSION_COLOR",
    "COMPRESSION_COLOR",
    "SLACK_COLOR",
    "springs_colors",
    "springs_segments",
    "decimation",
    "display_positions",
    "pick_particle",
    "pick_spring",
    "camera_framing",
    "camera_view",
    "VIEWS",
    "force_scales",
    "force_legend",
    "legend_html",
    "load_arrows",
    "support_ticks",
    "mirror_particles",
    "snap",
    "live_result",
    "surface_triangles",
    "TENSION_PALE",
    "COMPRESSION_PALE",
    "BUCKLING_COLOR",
]

TENSION_COLOR = (200, 30, 30)
COMPRESSION_COLOR = (20, 60, 200)
SLACK_COLOR = (170, 170, 170)
#: The shade of the smallest non-zero force, on each side of zero.
TENSION_PALE = (240, 160, 150)
COMPRESSION_PALE = (140, 170, 240)
#: Markers of members that carry nothing (slack) and of members whose force
#: goes against the form (compression in a hanging net: a cable there buckles).
BUCKLING_COLOR = (150, 0, 170)


def force_scales(forces: np.ndarray) -> tuple[float, float]:
    """(tension scale, compression scale): the forces drawn at full colour on each side.

    Each side is scaled on its own, so that a small compression next to a large
    tension still shows in full blue: twice the upper quartile of that side's
    magnitudes (the lower of the two middle values when they fall between), at
    most its largest; 0 for a side with no member.

    >>> force_scales(np.array([1.0, 2.0, 3.0, 4.0, -0.5]))
    (4.0, 0.5)
    """
    f = np.asarray(forces, dtype=float)
    out = []
    for side in (f[f > 0], -f[f < 0]):
        if len(side) == 0:
            out.append(0.0)
            continue
        largest = float(side.max())
        k = int(0.75 * (len(side) - 1))
        scale = min(2.0 * float(np.partition(side, k)[k]), largest)
        out.append(scale if scale > 0 else largest)
    return out[0], out[1]


_LEVELS = 256  # shades per side


def _shades() -> np.ndarray:
    """(1 + 2 levels, 3) uint8: slack, then tension pale to full, then compression."""
    t = (np.arange(_LEVELS) / (_LEVELS - 1))[:, None] ** 0.5
    rows = [np.array([SLACK_COLOR], float)]
    for pale, full in ((TENSION_PALE, TENSION_COLOR), (COMPRESSION_PALE, COMPRESSION_COLOR)):
        rows.append(np.array(pale, float) + t * (np.array(full, float) - np.array(pale, float)))
    return np.rint(np.concatenate(rows)).astype(np.uint8)


_SHADES = _shades()


def springs_colors(
    forces: np.ndarray, scale: float | tuple[float, float] | None = None
) -> np.ndarray:
    """(m, 3) uint8 colours: tension red, compression blue, slack (zero force) grey.

    The shade goes from pale to full colour as ``|force| / scale`` goes from 0
    to 1 (power 0.5, in 256 steps); ``scale`` is one number for both sides or a
    pair (tension, compression), by default :func:`force_scales`, so that a few
    peak forces at the supports do not wash out the rest and a small compression
    is as plain as a large tension. A side whose scale is 0 is drawn at full colour.
    """
    f = np.asarray(forces, dtype=float)
    if len(f) == 0:
        return np.empty((0, 3), dtype=np.uint8)
    if scale is None:
        scale = force_scales(f)
    pair = (float(scale), float(scale)) if np.ndim(scale) == 0 else tuple(map(float, scale))
    inverse = [1.0 / v if v > 0 else np.inf for v in pair]
    with np.errstate(invalid="ignore"):
        t = np.abs(f) * np.where(f > 0, inverse[0], inverse[1])
    t = np.nan_to_num(t, nan=1.0, posinf=1.0)
    level = np.rint(np.minimum(t, 1.0) * (_LEVELS - 1)).astype(np.intp)
    index = np.where(f > 0, 1 + level, np.where(f < 0, 1 + _LEVELS + level, 0))
    return _SHADES[index]


def springs_segments(positions: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(m, 2, 3) float32 end points of the springs ``ends`` (m, 2)."""
    return np.asarray(positions, dtype=np.float32)[np.asarray(ends, dtype=np.intp)]


def decimation(count: int, budget: int) -> np.ndarray:
    """Indices of at most ``budget`` items out of ``count``, evenly strided.

    >>> decimation(10, 4).tolist()
    [0, 3, 6, 9]
    >>> len(decimation(5, 100))
    5
    """
    count, budget = int(count), max(1, int(budget))
    if count <= budget:
        return np.arange(count)
    return np.arange(0, count, math.ceil(count / budget))


def display_positions(
    model: Model, positions: np.ndarray, standing: bool, datum: float | None = None
) -> np.ndarray:
    """The positions as drawn: hanging as computed, or the standing (inverted) form, mirrored
    about ``datum`` (default: the highest support's level)."""
    if standing:
        return standing_positions(model, positions, datum=datum)
    return np.asarray(positions, dtype=float)


def _ray(origin, direction) -> tuple[np.ndarray, np.ndarray]:
    o = np.asarray(origin, dtype=float).reshape(3)
    d = np.asarray(direction, dtype=float).reshape(3)
    norm = float(np.linalg.norm(d))
    if not norm > 0 or not np.isfinite(o).all():
        raise ValueError("a pick ray needs a finite origin and a non-zero direction")
    return o, d / norm


def pick_particle(origin, direction, positions: np.ndarray, tolerance: float = 0.02) -> int | None:
    """The particle nearest to the ray ``origin + t direction`` (t > 0), or None.

    Nearness is angular (distance from the ray / distance along it), so the
    same ``tolerance`` (radians) works at every zoom; among the particles within
    it the one closest in angle wins.
    """
    o, d = _ray(origin, direction)
    p = np.asarray(positions, dtype=float)
    if len(p) == 0:
        return None
    v = p - o
    t = v @ d
    off = np.linalg.norm(v - t[:, None] * d, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        angle = np.where(t > 0, off / t, np.inf)
    best = int(np.argmin(angle))
    return best if angle[best] <= tolerance else None


def pick_spring(
    origin, direction, positions: np.ndarray, ends: np.ndarray, tolerance: float = 0.015
) -> int | None:
    """The spring whose segment passes nearest the ray (angularly), or None."""
    o, d = _ray(origin, direction)
    ends = np.asarray(ends, dtype=np.intp)
    if len(ends) == 0:
        return None
    p = np.asarray(positions, dtype=float)
    a = p[ends[:, 0]] - o
    u = p[ends[:, 1]] - p[ends[:, 0]]
    # Closest points between the ray o + t d and the segments a + s u, s in [0, 1].
    uu = np.einsum("ij,ij->i", u, u)
    ud = u @ d
    ad = a @ d
    au = np.einsum("ij,ij->i", a, u)
    denom = uu - ud * ud
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12 * np.maximum(uu, 1e-300), (ad * ud - au) / denom, 0.0)
    s = np.clip(np.nan_to_num(s), 0.0, 1.0)
    q = a + s[:, None] * u
    t = q @ d
    off = np.linalg.norm(q - t[:, None] * d, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        angle = np.where(t > 0, off / t, np.inf)
    best = int(np.argmin(angle))
    return best if angle[best] <= tolerance else None


#: View presets: the direction from the look-at point to the eye (z is up). The top
#: view leans a thousandth off the vertical, so that the screen's up is +y and the
#: camera still orbits about z.
VIEWS: dict[str, tuple[float, float, float]] = {
    "iso": (0.55, -1.0, 0.6),
    "top": (0.0, -1e-3, 1.0),
    "front": (0.0, -1.0, 0.0),
    "side": (1.0, 0.0, 0.0),
}


def camera_view(
    positions: np.ndarray,
    view: str = "iso",
    *,
    fov: float = 1.3,
    aspect: float = 1.0,
    margin: float = 1.1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(eye, look-at point, up direction) that fit all of ``positions`` in the view ``view``.

    ``view`` is one of :data:`VIEWS` (iso, top, front, side). The bounding
    sphere of the positions, enlarged by ``margin``, fits inside a camera of
    vertical field of view ``fov`` (radians) on a canvas of width / height
    ``aspect``: the narrower of the two angles decides the distance.

    >>> eye, target, up = camera_view(np.array([[0.0, 0, 0], [2.0, 0, 0]]), "top")
    >>> target.tolist(), up.tolist(), bool(eye[2] > 1)
    ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], True)
    >>> camera_view(np.zeros((1, 3)), "below")
    Traceback (most recent call last):
    ...
    ValueError: unknown view 'below': one of iso, top, front, side
    """
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}: one of {', '.join(VIEWS)}")
    direction, up = np.array(VIEWS[view], dtype=float), np.array([0.0, 0.0, 1.0])
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) == 0:
        p = np.array([[-5.0, -5.0, 0.0], [5.0, 5.0, 0.0]])
    lo, hi = p.min(axis=0), p.max(axis=0)
    center = 0.5 * (lo + hi)
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3) * float(margin)
    half_v = 0.5 * float(fov)
    half_h = math.atan(math.tan(half_v) * max(float(aspect), 1e-3))
    distance = radius / math.sin(min(half_v, half_h))
    eye = center + direction / np.linalg.norm(direction) * distance
    return eye, center, up


def camera_framing(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, look-at point) showing all of ``positions`` from above and aside.

    The iso view of :func:`camera_view` on a square canvas.

    >>> eye, target = camera_framing(np.array([[0.0, 0, 0], [10.0, 0, 0]]))
    >>> target.tolist()
    [5.0, 0.0, 0.0]
    """
    eye, center, _ = camera_view(positions, "iso")
    return eye, center


def force_legend(forces: np.ndarray, *, standing: bool = False) -> dict:
    """The figures the legend shows for the member ``forces`` as drawn.

    ``forces`` are those of the view (negated for the standing form). Returns
    the colour scales (:func:`force_scales`), the largest tension and
    compression, the slack members (zero force) and the members whose force
    goes against the form (``against``: compression in a hanging net, where a
    cable buckles; tension in a standing form, where a vault member pulls).

    >>> fig = force_legend(np.array([3.0, -1.0, 0.0]))
    >>> fig["max_tension"], fig["max_compression"], fig["slack"], fig["against"]
    (3.0, 1.0, 1, 1)
    >>> force_legend(np.array([3.0, -1.0, 0.0]), standing=True)["against"]
    1
    """
    f = np.asarray(forces, dtype=float)
    tension_scale, compression_scale = force_scales(f)
    against = f > 0 if standing else f < 0
    return {
        "tension_scale": tension_scale,
        "compression_scale": compression_scale,
        "max_tension": float(f.max(initial=0.0)),
        "max_compression": float(max(0.0, -f.min(initial=0.0))),
        "slack": int(np.count_nonzero(f == 0)),
        "against": int(np.count_nonzero(against)),
        "members": len(f),
        "standing": bool(standing),
    }


def _rgb(color) -> str:
    return "rgb({},{},{})".format(*(int(c) for c in color))


def _figure(value: float) -> str:
    return f"{value:,.4g}" if abs(value) < 1e5 else f"{value:.3e}"


def legend_html(figures: dict, unit: str, *, largest_load: float = 0.0) -> str:
    """The legend of the scene as HTML: the colour scale of the member forces with its
    numbers and ``unit``, tension and compression named, the slack and buckling markers,
    the load arrows and the support symbols.

    ``figures`` is :func:`force_legend`'s; ``largest_load`` the largest point load
    (the length the load arrows are scaled to).
    """
    import html

    u = html.escape(unit or "force units")
    form = "standing form" if figures["standing"] else "hanging form"
    c, t = figures["compression_scale"], figures["tension_scale"]
    bar = ", ".join(
        _rgb(x) for x in (COMPRESSION_COLOR, COMPRESSION_PALE, SLACK_COLOR, TENSION_PALE,
                          TENSION_COLOR)
    )  # fmt: skip
    more_c = "≤ " if figures["max_compression"] > c else ""
    more_t = "≥ " if figures["max_tension"] > t else ""
    against = (
        "tension in a standing form (a vault member there pulls)"
        if figures["standing"]
        else "compression in a hanging net (a cable there buckles)"
    )
    rows = [
        f"<div><b>Member forces ({u})</b> · {form}</div>",
        f'<div style="height:14px;border-radius:3px;margin:4px 0 2px 0;'
        f'background:linear-gradient(to right, {bar})"></div>',
        '<div style="display:flex;justify-content:space-between">'
        f'<span data-legend="compression">{more_c}{_figure(-c) if c else "0"}</span><span>0</span>'
        f'<span data-legend="tension">{more_t}{_figure(t)}</span></div>',
        '<div style="display:flex;justify-content:space-between;font-weight:600">'
        f'<span style="color:{_rgb(COMPRESSION_COLOR)}">◀ compression</span>'
        f'<span style="color:{_rgb(TENSION_COLOR)}">tension ▶</span></div>',
        f"<div>max tension {_figure(figures['max_tension'])} {u} · max compression "
        f"{_figure(figures['max_compression'])} {u}</div>",
        f'<div><span style="color:{_rgb(SLACK_COLOR)}">●</span> slack (no force): '
        f"{figures['slack']:,} of {figures['members']:,}</div>",
        f'<div><span style="color:{_rgb(BUCKLING_COLOR)}">◆</span> buckling: '
        f"{figures['against']:,} in {against}</div>",
    ]
    if largest_load > 0:
        rows.append(
            f'<div><span style="color:{_rgb(LOAD_COLOR)}">➘</span> point loads, the longest '
            f"arrow {_figure(largest_load)} {u}</div>"
        )
    rows.append("<div>supports: ■ fixed in x, y, z · ◆ partly fixed (a bar per fixed axis)</div>")
    return '<div style="font-size:12px;line-height:1.35">' + "".join(rows) + "</div>"


LOAD_COLOR = (0, 140, 70)


def load_arrows(
    positions: np.ndarray, loads: np.ndarray, length: float
) -> tuple[np.ndarray, float]:
    """((5 k, 2, 3) line segments, largest load): an arrow onto each loaded particle.

    Each arrow ends at its particle and points along its load; the largest
    load's arrow is ``length`` long, the others in proportion. An arrow is five
    segments: its shaft, then a head of four strokes (two crossed V's, seen from
    any side) a quarter of its length.

    >>> arrows, largest = load_arrows(np.zeros((2, 3)), np.array([[0, 0, -4.0], [0, 0, 0]]), 2.0)
    >>> arrows.shape, largest, arrows[0].tolist()
    ((5, 2, 3), 4.0, [[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]])
    """
    p = np.asarray(positions, dtype=float)
    w = np.asarray(loads, dtype=float)
    loaded = np.flatnonzero(w.any(axis=1))
    if len(loaded) == 0:
        return np.zeros((0, 2, 3), np.float32), 0.0
    size = np.linalg.norm(w[loaded], axis=1)
    largest = float(size.max())
    tips = p[loaded]
    vectors = w[loaded] / largest * float(length)
    tails = tips - vectors
    unit = w[loaded] / size[:, None]
    # two directions across each arrow
    helper = np.where(np.abs(unit[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    across = np.cross(unit, helper)
    across /= np.linalg.norm(across, axis=1)[:, None]
    other = np.cross(unit, across)
    head = 0.25 * np.linalg.norm(vectors, axis=1)[:, None]
    back = tips - unit * head
    segments = [np.stack([tails, tips], axis=1)]
    for side in (across, -across, other, -other):
        segments.append(np.stack([back + 0.5 * head * side, tips], axis=1))
    return np.concatenate(segments).astype(np.float32), largest


def support_ticks(positions: np.ndarray, fixed: np.ndarray, length: float) -> np.ndarray:
    """(k, 2, 3) bars, one along each restrained axis of each support, ``length`` long.

    >>> support_ticks(np.zeros((2, 3)), np.array([[False, False, True], [False] * 3]), 2.0).tolist()
    [[[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]]
    """
    p = np.asarray(positions, dtype=float)
    rows, axes = np.nonzero(np.asarray(fixed, dtype=bool))
    offset = np.zeros((len(rows), 3))
    offset[np.arange(len(rows)), axes] = 0.5 * float(length)
    return np.stack([p[rows] - offset, p[rows] + offset], axis=1).astype(np.float32)


def mirror_particles(
    positions: np.ndarray, chosen, axes: str, tolerance: float
) -> tuple[list[int], list[int]]:
    """(mirrors, unmatched): the particles at the mirror images of ``chosen``.

    The mirror is taken through the middle of the bounding box of ``positions``:
    ``axes`` "x" flips x, "y" flips y, "xy" flips both (the point image through the
    vertical axis). A mirror image farther than ``tolerance`` from every particle
    leaves its particle in ``unmatched``.

    >>> x = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0], [4, 0, 0]])
    >>> mirror_particles(x, [0, 1], "x", 0.1)
    ([3, 2], [])
    >>> mirror_particles(x, [0], "z", 0.1)
    Traceback (most recent call last):
    ...
    ValueError: mirror axes must be 'x', 'y' or 'xy', got 'z'
    """
    if axes not in ("x", "y", "xy"):
        raise ValueError(f"mirror axes must be 'x', 'y' or 'xy', got {axes!r}")
    p = np.asarray(positions, dtype=float)
    chosen = [int(i) for i in chosen]
    if len(p) == 0 or not chosen:
        return [], []
    center = 0.5 * (p.min(axis=0) + p.max(axis=0))
    flip = np.array(["x" in axes, "y" in axes, False])
    images = np.where(flip, 2.0 * center - p[chosen], p[chosen])
    from scipy.spatial import cKDTree

    distance, nearest = cKDTree(p).query(images)
    mirrors = [int(j) for j, d in zip(nearest, distance, strict=True) if d <= tolerance]
    unmatched = [i for i, d in zip(chosen, distance, strict=True) if d > tolerance]
    return mirrors, unmatched


def snap(point, step: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """``point`` with each coordinate at the nearest grid line ``origin + k step``.

    >>> snap((0.26, -0.74, 1.0), 0.5).tolist()
    [0.5, -0.5, 1.0]
    """
    p = np.asarray(point, dtype=float)
    o = np.asarray(origin, dtype=float)
    if not step > 0:
        return p.copy()
    return o + np.round((p - o) / float(step)) * float(step)


def live_result(
    model: Model, positions: np.ndarray, *, settled: bool, steps: int, time: float
) -> StateResult:
    """A result of the current live form, with forces and reactions computed afresh."""
    state = "settled" if settled else "still moving"
    return state_result(
        model,
        positions,
        converged=settled,
        iterations=steps,
        reason=f"live session at t = {time:.6g} s after {steps} steps ({state})",
    )


def surface_triangles(faces) -> np.ndarray:
    """(k, 3) triangles of the model's faces (polygons fanned from their first corner)."""
    tris = [(f[0], f[i], f[i + 1]) for f in faces if len(f) >= 3 for i in range(1, len(f) - 1)]
    return np.array(tris, dtype=np.int64).reshape(-1, 3)
