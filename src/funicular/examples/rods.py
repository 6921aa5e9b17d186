"""Examples with rods that bend: the cantilever oracle, a strip pushed into an arch, an
arch given bending stiffness and loaded off its funicular.

>>> from funicular import solve
>>> r = solve(cantilever(n=8, load=0.1))
>>> r.converged, round(float(-r.positions[8, 2]), 3)  # P L³ / 3 EI = 0.0333; 8 edges
(True, 0.034)
"""

from __future__ import annotations

import numpy as np

from ..builder import ModelBuilder
from ..elements import with_elements
from ..elements.rods import add_rod, place_rod
from ..errors import ModelError
from ..model import Model
from ._common import _count, _positive, check_size

__all__ = ["arch_with_bending", "bent_strip", "cantilever"]


def _size(n: int, what: str) -> int:
    n = _count(n, 2, what)
    check_size(3 * n + 4, n)
    return n


def cantilever(
    n: int = 16, load: float = 1.0, length: float = 1.0, EI: float = 1.0, EA: float = 1e4
) -> Model:
    """A rod of ``n`` edges clamped at the origin along x with a dead tip load P down,
    ``load`` = P L² / EI (the elastica test's oracle). The tip is particle ``n``."""
    n = _size(n, "cantilever: n")
    length, EI = _positive(length, "cantilever: length"), _positive(EI, "cantilever: EI")
    EA = _positive(EA, "cantilever: EA")
    load = _positive(load, "cantilever: load", zero=True)
    b = ModelBuilder(name="cantilever")
    rod = add_rod(
        b,
        [[length * i / n, 0.0, 0.0] for i in range(n + 1)],
        EI=EI,
        GJ=EI,
        EA=EA,
        start="clamped",
        normal=[0.0, 1.0, 0.0],
    )
    b.add_load(int(rod.nodes[-1]), [0.0, 0.0, -load * EI / length**2])
    return with_elements(b.build(), rod)


def bent_strip(
    n: int = 24,
    push: float = 0.3,
    length: float = 1.0,
    width: float = 0.05,
    thickness: float = 0.002,
    E: float = 1e10,
) -> Model:
    """A strip ``width`` × ``thickness`` of ``n`` edges, its clamped ends pushed together
    by ``push`` × ``length``: it stands as an elastica arch (drawn as a sine arch to
    start; its rest shape straight)."""
    from ..elements.sections import rectangle

    n = _size(n, "bent-strip: n")
    push = _positive(push, "bent-strip: push")
    if push >= 0.9:
        raise ModelError(f"bent-strip: push must be below 0.9 (of the length), got {push!r}")
    length = _positive(length, "bent-strip: length")
    section = rectangle(E=E, G=E / 2.6, b=width, h=thickness)
    b = ModelBuilder(name="bent strip")
    rod = add_rod(
        b,
        [[length * i / n, 0.0, 0.0] for i in range(n + 1)],
        section=section,
        start="clamped",
        end="clamped",
        normal=[0.0, 1.0, 0.0],
    )
    model = with_elements(b.build(), rod)
    s = np.linspace(0.0, 1.0, n + 1)
    span = length * (1 - push)
    rise = length * np.sqrt(push) / 2.0  # about the elastica's
    start = np.c_[span * s, 0 * s, rise * np.sin(np.pi * s) ** 2]
    return place_rod(model, rod, start, tangents=([1.0, 0, 0], [1.0, 0, 0]))


def arch_with_bending(
    n: int = 20,
    span: float = 10.0,
    rise: float = 3.0,
    mass: float = 1.0,
    EI: float = 5000.0,
    offset_load: float = 20.0,
) -> Model:
    """An arch of the catenary's form with the stiffness of a beam (its rest shape, so it
    stands unstressed in bending under its weight), fork supports at both ends, and a
    point load ``offset_load`` at a quarter of the span: off its funicular, it bends.
    (Much softer, EI = 500, it snaps through under its weight and hangs.)"""
    n = _size(n, "arch-with-bending: n")
    span, rise = (
        _positive(span, "arch-with-bending: span"),
        _positive(rise, "arch-with-bending: rise"),
    )
    EI = _positive(EI, "arch-with-bending: EI")
    offset_load = _positive(offset_load, "arch-with-bending: offset_load", zero=True)
    mass = _positive(mass, "arch-with-bending: mass", zero=True)
    # the catenary through the supports and the crown: z = rise − a (cosh(x / a) − 1)
    from scipy.optimize import brentq

    half = span / 2
    a = brentq(lambda a: a * (np.cosh(half / a) - 1) - rise, 1e-3 * span, 1e3 * span)
    t = np.linspace(-1.0, 1.0, n + 1)
    x = a * np.arcsinh(np.sinh(half / a) * t)  # even steps of arc length a sinh(x / a)
    points = np.c_[x + half, 0 * x, rise - a * (np.cosh(x / a) - 1)]
    b = ModelBuilder(name="arch with bending")
    rod = add_rod(
        b,
        points,
        EI=EI,
        GJ=EI,
        EA=100 * EI / (span / n) ** 2,
        mass=mass,
        start="fork",
        end="fork",
        normal=[0.0, 1.0, 0.0],
        natural=True,
    )
    b.add_load(int(rod.nodes[n // 4]), [0.0, 0.0, -offset_load])
    return with_elements(b.build(), rod)
