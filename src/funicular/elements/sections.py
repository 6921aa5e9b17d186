"""Cross-sections of rods from a material and dimensions: EA, EI1, EI2, GJ and moduli.

Axis 1 is the rod frame's m1 (the direction to its frame particle), axis 2 is m2. A
rectangle of width ``b`` along m1 and depth ``h`` along m2 bends about m1 with
I1 = b h³ / 12 (the easy way for a lath laid flat, b > h) and about m2 with h b³ / 12.
An I-section has its flanges (width ``b``) along m1 and its web along m2: it is strong
about m1. Torsion constants: Saint-Venant's series for a rectangle (summed to
round-off), 2I for a round tube (exact), Σ b t³ / 3 of its plates for an open I-section.

>>> s = rectangle(E=10e9, G=0.6e9, b=0.05, h=0.01)
>>> round(s.EI1, 3), round(s.EI2, 1), s.EA
(41.667, 1041.7, 5000000.0)
>>> t = tube(E=210e9, G=81e9, D=0.1, t=0.005)
>>> bool(abs(t.GJ / t.G - 2 * t.EI1 / t.E) < 1e-15)
True
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..errors import ModelError

__all__ = ["Section", "i_section", "rectangle", "tube"]


class Section(NamedTuple):
    """A rod's section: material, area and second moments, and what they give.

    Attributes
    ----------
    E, G : float
        Young's and shear moduli.
    A, I1, I2, J : float
        Area, second moments about axes 1 and 2, torsion constant.
    c1, c2 : float
        Distances of the extreme fibres from axes 1 and 2.
    """

    E: float
    G: float
    A: float
    I1: float
    I2: float
    J: float
    c1: float
    c2: float

    @property
    def EA(self) -> float:
        """Axial stiffness."""
        return self.E * self.A

    @property
    def EI1(self) -> float:
        """Bending stiffness about axis 1."""
        return self.E * self.I1

    @property
    def EI2(self) -> float:
        """Bending stiffness about axis 2."""
        return self.E * self.I2

    @property
    def GJ(self) -> float:
        """Torsional stiffness."""
        return self.G * self.J

    @property
    def W1(self) -> float:
        """Elastic section modulus about axis 1 (I1 / c1)."""
        return self.I1 / self.c1

    @property
    def W2(self) -> float:
        """Elastic section modulus about axis 2 (I2 / c2)."""
        return self.I2 / self.c2


def _positive(**values: float) -> None:
    for name, v in values.items():
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ModelError(f"section {name} must be a positive number, got {v!r}")


def rectangle(*, E: float, G: float, b: float, h: float) -> Section:
    """A solid rectangle, ``b`` along axis 1, ``h`` along axis 2."""
    _positive(E=E, G=G, b=b, h=h)
    long, short = max(b, h), min(b, h)
    odd = range(1, 60, 2)  # terms fall as 1/n⁵: 30 reach round-off
    series = sum(math.tanh(n * math.pi * long / (2 * short)) / n**5 for n in odd)
    J = long * short**3 / 3.0 * (1.0 - 192.0 * short / (math.pi**5 * long) * series)
    return Section(E, G, b * h, b * h**3 / 12.0, h * b**3 / 12.0, J, h / 2.0, b / 2.0)


def tube(*, E: float, G: float, D: float, t: float) -> Section:
    """A round tube of outer diameter ``D`` and wall ``t`` (t = D/2: a solid bar)."""
    _positive(E=E, G=G, D=D, t=t)
    if t > D / 2:
        raise ModelError(f"section wall t = {t!r} is thicker than half the diameter D = {D!r}")
    d = D - 2 * t
    inertia = math.pi * (D**4 - d**4) / 64.0
    return Section(E, G, math.pi * (D**2 - d**2) / 4.0, inertia, inertia, 2 * inertia, D / 2, D / 2)


def i_section(*, E: float, G: float, h: float, b: float, tw: float, tf: float) -> Section:
    """A doubly symmetric I: depth ``h`` along axis 2, flanges ``b`` × ``tf``, web ``tw``."""
    _positive(E=E, G=G, h=h, b=b, tw=tw, tf=tf)
    if 2 * tf >= h or tw > b:
        raise ModelError(
            f"section flanges 2 tf = {2 * tf!r} must be thinner than h = {h!r} "
            f"and the web tw = {tw!r} no wider than b = {b!r}"
        )
    web = h - 2 * tf
    area = 2 * b * tf + web * tw
    strong = (b * h**3 - (b - tw) * web**3) / 12.0
    weak = (2 * tf * b**3 + web * tw**3) / 12.0
    J = (2 * b * tf**3 + web * tw**3) / 3.0
    return Section(E, G, area, strong, weak, J, h / 2.0, b / 2.0)
