"""Rod models the rod tests share: straight rods along x, drawn at their rest shape."""

from __future__ import annotations

import numpy as np

from funicular import ModelBuilder
from funicular.elements import with_elements
from funicular.elements.rods import add_rod


def straight_rod(n: int, length: float = 1.0, **options):
    """A model of one straight rod of ``n`` edges along x from the origin, and its rod.

    ``options`` go to :func:`add_rod` (stiffnesses, ends, normal, mass); ``load`` is put
    on its last particle and ``slide`` frees that particle along x."""
    load = options.pop("load", None)
    slide = options.pop("slide", False)
    b = ModelBuilder()
    rod = add_rod(b, [[length * i / n, 0.0, 0.0] for i in range(n + 1)], **options)
    if slide:
        b.release(int(rod.nodes[-1]), "x")
    if load is not None:
        b.add_load(int(rod.nodes[-1]), load)
    return with_elements(b.build(), rod), rod


def central_gradient(f, x: np.ndarray, h: float) -> np.ndarray:
    """Central differences of the scalar ``f`` at ``x``, coordinate by coordinate."""
    out = np.zeros(x.shape)
    for k in range(x.size):
        up, down = x.copy(), x.copy()
        up.ravel()[k] += h
        down.ravel()[k] -= h
        out.ravel()[k] = (f(up) - f(down)) / (2 * h)
    return out
