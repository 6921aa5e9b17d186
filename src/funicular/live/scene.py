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
[[200, 30, 30], [77, 113, 219], [170, 170, 170]]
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
    "live_result",
    "surface_triangles",
]

TENSION_COLOR = (200, 30, 30)
COMPRESSION_COLOR = (30, 80, 220)
SLACK_COLOR = (170, 170, 170)
_PALE = np.array([225.0, 215.0, 215.0])


def springs_colors(forces: np.ndarray, scale: float | None = None) -> np.ndarray:
    """(m, 3) uint8 colours: tension red, compression blue, slack (zero force) grey.

    The shade goes from pale to full colour as ``|force| / scale`` goes from 0
    to 1 (power 0.4, so that small forces stay visible); ``scale`` defaults
    to twice the upper quartile of ``|force|`` (at most the largest), so that
    a few peak forces at the supports do not wash out the rest.
    """
    f = np.asarray(forces, dtype=float)
    out = np.empty((len(f), 3), dtype=np.uint8)
    out[:] = SLACK_COLOR
    if len(f) == 0:
        return out
    if scale is None:
        scale = min(2.0 * float(np.percentile(np.abs(f), 75)), float(np.abs(f).max()))
        scale = scale if scale > 0 else float(np.abs(f).max())
    if not scale > 0:
        return out
    t = np.clip(np.abs(f) / scale, 0.0, 1.0)[:, None] ** 0.4
    tension = _PALE + t * (np.array(TENSION_COLOR, float) - _PALE)
    compression = _PALE + t * (np.array(COMPRESSION_COLOR, float) - _PALE)
    out[f > 0] = np.rint(tension[f > 0]).astype(np.uint8)
    out[f < 0] = np.rint(compression[f < 0]).astype(np.uint8)
    return out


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


def display_positions(model: Model, positions: np.ndarray, standing: bool) -> np.ndarray:
    """The positions as drawn: hanging as computed, or the standing (inverted) form."""
    if standing:
        return standing_positions(model, positions)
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


def camera_framing(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, look-at point) showing all of ``positions`` from above and aside.

    >>> eye, target = camera_framing(np.array([[0.0, 0, 0], [10.0, 0, 0]]))
    >>> target.tolist()
    [5.0, 0.0, 0.0]
    """
    p = np.asarray(positions, dtype=float)
    if len(p) == 0:
        return np.array([5.0, -5.0, 3.0]), np.zeros(3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    center = 0.5 * (lo + hi)
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
    direction = np.array([0.55, -1.0, 0.6])
    eye = center + direction / np.linalg.norm(direction) * radius * 1.9
    return eye, center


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
