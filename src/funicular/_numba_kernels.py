"""The integrators' spring kernels compiled by numba (selected by :mod:`funicular.kernels`).

Each function is one serial pass over the springs (or the free unknowns) doing what the
NumPy fallback does in several, and sums in a fixed order, so a run is reproducible; the
GIL is released (a session's viewer thread runs beside a step). Importing this module
imports numba. Arrays follow :class:`funicular.assembly.SpringsAt`: spring vectors
(3, m), positions (n, 3), ``index`` (3n,) the free unknown of each flat coordinate or −1.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "springs_at",
    "moving_spring_forces",
    "step_coefficients",
    "step_product",
    "potential",
    "damping_terms",
    "stiffness_sums",
    "measure",
    "start_point",
    "trial_point",
    "block_scatter",
]

_TINY = 1e-300
_TENSION_ONLY, _COMPRESSION_ONLY = 1, 2
_jit = numba.njit(cache=True, nogil=True)


@_jit
def _axial(length, k, rest, behavior):
    """(N, active, extension) of one spring (+ tension; a slack one carries nothing)."""
    extension = length - rest
    active = not (
        (behavior == _TENSION_ONLY and extension < 0)
        or (behavior == _COMPRESSION_ONLY and extension > 0)
    )
    return (k * extension if active else 0.0), active, extension


@_jit
def _safe(length):
    """max(length, tiny) that keeps a NaN (as np.maximum does)."""
    return _TINY if length < _TINY else length


@_jit
def springs_at(x, ends, k, rest, behavior, vectors, lengths, axial, active, forces):
    """Fill the springs at positions ``x`` (n, 3) and the pulls' sums ``forces`` (n, 3).

    Returns the elastic energy Σ ½ N e.
    """
    forces[:] = 0.0
    energy = 0.0
    for s in range(ends.shape[0]):
        i, j = ends[s, 0], ends[s, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        vectors[0, s], vectors[1, s], vectors[2, s] = dx, dy, dz
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        lengths[s] = length
        n, on, extension = _axial(length, k[s], rest[s], behavior[s])
        axial[s], active[s] = n, on
        energy += n * extension
        c = n / _safe(length)
        px, py, pz = c * dx, c * dy, c * dz
        forces[i, 0] += px
        forces[i, 1] += py
        forces[i, 2] += pz
        forces[j, 0] -= px
        forces[j, 1] -= py
        forces[j, 2] -= pz
    return 0.5 * energy


@_jit
def moving_spring_forces(x, v, ends, k, rest, behavior, damping, damped, forces):
    """Spring forces plus axial damping c (u · (v_j − v_i)) summed on the particles (n, 3)."""
    forces[:] = 0.0
    for s in range(ends.shape[0]):
        i, j = ends[s, 0], ends[s, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        n = _axial(length, k[s], rest[s], behavior[s])[0]
        safe = _safe(length)
        if damped:
            relative = (
                dx / safe * (v[j, 0] - v[i, 0])
                + dy / safe * (v[j, 1] - v[i, 1])
                + dz / safe * (v[j, 2] - v[i, 2])
            )
            n = n + damping[s] * relative
        c = n / safe
        px, py, pz = c * dx, c * dy, c * dz
        forces[i, 0] += px
        forces[i, 1] += py
        forces[i, 2] += pz
        forces[j, 0] -= px
        forces[j, 1] -= py
        forces[j, 2] -= pz


@_jit
def step_coefficients(vectors, lengths, axial, active, k, h2, u, along, across):
    """The step matrix's per-spring terms: u, a = h² (k − g'), g = h² g', g' = max(N/l, 0).

    Returns True when all of them are finite.
    """
    finite = True
    for s in range(lengths.shape[0]):
        safe = _safe(lengths[s])
        geometric = axial[s] / safe
        if geometric < 0.0:
            geometric = 0.0
        stiffness = k[s] if active[s] else 0.0
        a = h2 * (stiffness - geometric)
        g = h2 * geometric
        along[s], across[s] = a, g
        ux, uy, uz = vectors[0, s] / safe, vectors[1, s] / safe, vectors[2, s] / safe
        u[0, s], u[1, s], u[2, s] = ux, uy, uz
        if not (math.isfinite(a) and math.isfinite(g)):
            finite = False
        if not (math.isfinite(ux) and math.isfinite(uy) and math.isfinite(uz)):
            finite = False
    return finite


@_jit
def step_product(p, ends, index, u, along, across, u0, damping, damped, diagonal, out):
    """out = Gᵀ (B (G p)) + diagonal p: the step matrix times ``p`` (nf,), spring by spring."""
    out[:] = 0.0
    for s in range(ends.shape[0]):
        base_i, base_j = 3 * ends[s, 0], 3 * ends[s, 1]
        fi0, fi1, fi2 = index[base_i], index[base_i + 1], index[base_i + 2]
        fj0, fj1, fj2 = index[base_j], index[base_j + 1], index[base_j + 2]
        d0 = (p[fj0] if fj0 >= 0 else 0.0) - (p[fi0] if fi0 >= 0 else 0.0)
        d1 = (p[fj1] if fj1 >= 0 else 0.0) - (p[fi1] if fi1 >= 0 else 0.0)
        d2 = (p[fj2] if fj2 >= 0 else 0.0) - (p[fi2] if fi2 >= 0 else 0.0)
        ux, uy, uz = u[0, s], u[1, s], u[2, s]
        a = (ux * d0 + uy * d1 + uz * d2) * along[s]
        g = across[s]
        w0 = d0 * g + a * ux
        w1 = d1 * g + a * uy
        w2 = d2 * g + a * uz
        if damped:
            vx, vy, vz = u0[0, s], u0[1, s], u0[2, s]
            c = (vx * d0 + vy * d1 + vz * d2) * damping[s]
            w0 += c * vx
            w1 += c * vy
            w2 += c * vz
        if fj0 >= 0:
            out[fj0] += w0
        if fj1 >= 0:
            out[fj1] += w1
        if fj2 >= 0:
            out[fj2] += w2
        if fi0 >= 0:
            out[fi0] -= w0
        if fi1 >= 0:
            out[fi1] -= w1
        if fi2 >= 0:
            out[fi2] -= w2
    for q in range(out.shape[0]):
        out[q] += diagonal[q] * p[q]


@_jit
def potential(
    yf, xf, target, mass, forces, free, external, h, drag, use_drag, energy, grad, static, known
):
    """h² Φ without spring dampers, its gradient into ``grad`` and (unless ``known``) the
    out-of-balance force into ``static``: ½|y − target|²_M + h² (E − f·y) + ½ h c |y − x|²."""
    h2 = h * h
    hd = h * drag
    kinetic = 0.0
    work = 0.0
    dragged = 0.0
    flat = forces.reshape(-1)
    for q in range(yf.shape[0]):
        ahead = yf[q] - target[q]
        inertia = mass[q] * ahead
        kinetic += inertia * ahead
        work += external[q] * yf[q]
        if not known:
            static[q] = flat[free[q]] + external[q]
        g = inertia - h2 * static[q]
        if use_drag:
            moved = yf[q] - xf[q]
            dragged += moved * moved
            g += hd * moved
        grad[q] = g
    value = 0.5 * kinetic + h2 * (energy - work)
    if use_drag:
        value += 0.5 * hd * dragged
    return value


@_jit
def damping_terms(positions, x, ends, index, u0, damping, grad):
    """Add the spring dampers' ½ Σ c_s (u₀ · δ)² to Φ: returns it, adds its gradient."""
    value = 0.0
    for s in range(ends.shape[0]):
        i, j = ends[s, 0], ends[s, 1]
        d0 = (positions[j, 0] - x[j, 0]) - (positions[i, 0] - x[i, 0])
        d1 = (positions[j, 1] - x[j, 1]) - (positions[i, 1] - x[i, 1])
        d2 = (positions[j, 2] - x[j, 2]) - (positions[i, 2] - x[i, 2])
        vx, vy, vz = u0[0, s], u0[1, s], u0[2, s]
        rel = vx * d0 + vy * d1 + vz * d2
        value += damping[s] * (rel * rel)
        c = damping[s] * rel
        for axis in range(3):
            w = c * (vx if axis == 0 else (vy if axis == 1 else vz))
            fi, fj = index[3 * i + axis], index[3 * j + axis]
            if fj >= 0:
                grad[fj] += w
            if fi >= 0:
                grad[fi] -= w
    return 0.5 * value


@_jit
def stiffness_sums(x, ends, k, rest, behavior, out):
    """Σ over each particle's springs of k_active + |N| / l, into ``out`` (n,)."""
    out[:] = 0.0
    for s in range(ends.shape[0]):
        i, j = ends[s, 0], ends[s, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        n, on, _ = _axial(length, k[s], rest[s], behavior[s])
        value = (k[s] if on else 0.0) + abs(n) / _safe(length)
        out[i] += value
        out[j] += value


@_jit
def _max(a, b):
    """The larger of a and b, NaN when either is (as np.max)."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a > b else b


@_jit
def measure(x, v, x_before, use_before, movable, masses, static):
    """(max speed², max displacement², kinetic energy, max |static|) of a state."""
    speed2 = 0.0
    moved2 = 0.0
    kinetic = 0.0
    for r in range(movable.shape[0]):
        i = movable[r]
        s2 = v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2]
        speed2 = _max(speed2, s2)
        kinetic += masses[r] * s2
        if use_before:
            a = x[i, 0] - x_before[i, 0]
            b = x[i, 1] - x_before[i, 1]
            c = x[i, 2] - x_before[i, 2]
            moved2 = _max(moved2, a * a + b * b + c * c)
    largest = 0.0
    for q in range(static.shape[0]):
        largest = _max(largest, abs(static[q]))
    return speed2, moved2, 0.5 * kinetic, largest


@_jit
def start_point(x, v, free, h, xf, target):
    """The free unknowns ``xf`` of positions ``x`` (n, 3) and the inertial target xf + h v."""
    for q in range(free.shape[0]):
        i, axis = divmod(free[q], 3)
        position = x[i, axis]
        xf[q] = position
        target[q] = position + h * v[i, axis]


@_jit
def trial_point(y, free, yf, step, alpha, t_yf, trial):
    """``t_yf`` = yf + alpha step, and ``trial`` (n, 3): the positions ``y`` moved to it."""
    for i in range(y.shape[0]):
        trial[i, 0], trial[i, 1], trial[i, 2] = y[i, 0], y[i, 1], y[i, 2]
    for q in range(free.shape[0]):
        value = yf[q] + alpha * step[q]
        t_yf[q] = value
        i, axis = divmod(free[q], 3)
        trial[i, axis] = value


_UNIQUE = (0, 1, 2, 4, 5, 8)  # entries 00 01 02 11 12 22 of a symmetric 3×3 block
_SPREAD = (0, 1, 2, 1, 3, 4, 2, 4, 5)  # back to the 9 entries


@_jit
def block_scatter(flat, off_ij, off_ji, own_ptr, own_springs, own_slots, out):
    """CSR data of spring blocks [[B, −B], [−B, B]] (``flat``: B as (m, 9)) into ``out``.

    ``off_ij``, ``off_ji`` (m, 3, 3): the slots of each spring's two off-diagonal blocks;
    ``own_ptr``, ``own_springs``: the springs at each particle (CSR, in the order their
    blocks are summed); ``own_slots`` (n, 9): the slots of each particle's own block; −1
    marks a restrained entry. Each own entry is summed from 0 over its springs in that
    order, the order of :class:`funicular.structure.BlockScatter`'s NumPy path, so the
    two give the same data to the last bit.
    """
    out[:] = 0.0
    for s in range(flat.shape[0]):
        for r in range(3):
            for c in range(3):
                value = -flat[s, 3 * r + c]
                a = off_ij[s, r, c]
                if a >= 0:
                    out[a] = value
                b = off_ji[s, r, c]
                if b >= 0:
                    out[b] = value
    sums = np.zeros(6)
    for p in range(own_slots.shape[0]):
        for u in range(6):
            sums[u] = 0.0
        for r in range(own_ptr[p], own_ptr[p + 1]):
            s = own_springs[r]
            for u in range(6):
                sums[u] += flat[s, _UNIQUE[u]]
        for e in range(9):
            slot = own_slots[p, e]
            if slot >= 0:
                out[slot] += sums[_SPREAD[e]]
