"""Euler buckling of the compression members of a standing form.

The particle-spring solution "does not account for buckling, which must be
implemented as an additional consideration" (the paper). For each member in
compression the Euler load of a pin-ended strut of length L, bending
stiffness EI and effective-length factor K is

    P_cr = π² EI / (K L)²

and its utilisation is |N| / P_cr; a member with utilisation above 1 buckles.

Sections are given per spring group (:class:`Section`), with EI directly or
from a modulus E and section dimensions: a solid circle (diameter d), a tube
(outer diameter d, wall t) or a rectangle (b × h, about its weak axis). E may
be a number in the model's force / length² units, or a material name
(:data:`MATERIALS`, moduli in N/m²) read in the model's units (``force`` one of
N, kN, MN; ``length`` one of m, cm, mm).

By default the standing form is checked: the hanging result inverted, so every
hanging tension becomes a compression of the same size (Hooke's inversion).

Examples
--------
A 2 m strut with EI = 100 (kN m²) buckles at π² · 100 / 4 ≈ 246.7 kN:

>>> from funicular.statics.buckling import Section, euler_load
>>> round(euler_load(Section(EI=100.0), 2.0), 3)
246.74
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .. import _validate
from ..errors import ModelError
from ..model import Model

__all__ = [
    "MATERIALS",
    "Section",
    "Buckling",
    "second_moment",
    "euler_load",
    "parse_section",
    "buckling",
    "buckling_colors",
]

MATERIALS = {  # Young's modulus, N/m²
    "steel": 210e9,
    "stainless": 200e9,
    "aluminium": 70e9,
    "aluminum": 70e9,
    "timber": 11e9,
    "glulam": 12e9,
    "bamboo": 20e9,
    "concrete": 30e9,
    "gfrp": 25e9,
    "cfrp": 150e9,
}
_FORCE = {"N": 1.0, "kN": 1e3, "MN": 1e6}
_LENGTH = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
SHAPES = ("circle", "tube", "rectangle")


def second_moment(shape: str, *, d: float = 0.0, t: float = 0.0, b: float = 0.0, h: float = 0.0):
    """Least second moment of area I of a section.

    >>> round(second_moment("circle", d=2.0), 6)  # π d⁴ / 64
    0.785398
    >>> second_moment("rectangle", b=1.0, h=3.0)  # h b³ / 12 about the weak axis
    0.25
    """
    if shape == "circle":
        _positive(d, "d")
        return math.pi * d**4 / 64.0
    if shape == "tube":
        _positive(d, "d")
        _positive(t, "t")
        if 2 * t > d:
            raise ModelError(f"tube wall t = {t} is more than half its diameter d = {d}")
        return math.pi * (d**4 - (d - 2 * t) ** 4) / 64.0
    if shape == "rectangle":
        _positive(b, "b")
        _positive(h, "h")
        return min(b * h**3, h * b**3) / 12.0
    raise ModelError(f"unknown section shape {shape!r}; use one of {', '.join(SHAPES)}")


def _positive(value: float, what: str) -> float:
    try:
        number = _validate.number(value, what)
    except ModelError:  # not a number, or not finite: one message for all
        number = math.nan
    if not number > 0:
        raise ModelError(f"section {what} must be a positive number, got {value!r}")
    return number


@dataclass(frozen=True)
class Section:
    """A member section: ``EI`` directly, or ``E`` and a shape with its dimensions.

    ``K`` is the effective-length factor (1 for pin-ended members).
    """

    EI: float | None = None
    E: float | str | None = None
    shape: str | None = None
    d: float = 0.0
    t: float = 0.0
    b: float = 0.0
    h: float = 0.0
    K: float = 1.0

    def bending_stiffness(self, units: dict[str, str] | None = None) -> float:
        """EI in the model's units."""
        _positive(self.K, "K")
        if self.EI is not None:
            return _positive(self.EI, "EI")
        if self.E is None or self.shape is None:
            raise ModelError("a section needs EI, or E and a shape (circle, tube, rectangle)")
        inertia = second_moment(self.shape, d=self.d, t=self.t, b=self.b, h=self.h)
        return _modulus(self.E, units) * inertia


def _modulus(e: float | str, units: dict[str, str] | None) -> float:
    if not isinstance(e, str):
        return _positive(e, "E")
    name = e.lower()
    if name not in MATERIALS:
        raise ModelError(f"unknown material {e!r}; known: {', '.join(sorted(MATERIALS))}")
    units = units or {}
    force, length = units.get("force", "kN"), units.get("length", "m")
    if force not in _FORCE or length not in _LENGTH:
        raise ModelError(
            f"material {e!r} needs force in {', '.join(_FORCE)} and length in "
            f"{', '.join(_LENGTH)}; the model uses {force} and {length}: give E as a number"
        )
    return MATERIALS[name] * _LENGTH[length] ** 2 / _FORCE[force]


def euler_load(section: Section, length: float, units: dict[str, str] | None = None) -> float:
    """π² EI / (K L)² of a member of ``length``."""
    _positive(length, "member length")
    return math.pi**2 * section.bending_stiffness(units) / (section.K * length) ** 2


def parse_section(text: str) -> tuple[str, Section]:
    """Parse ``GROUP=EI:VALUE`` or ``GROUP=E:VALUE|MATERIAL,SHAPE,d=..,t=..[,K=..]``.

    The group ``*`` applies to every spring without a section of its own.

    >>> parse_section("ribs=EI:250")
    ('ribs', Section(EI=250.0, E=None, shape=None, d=0.0, t=0.0, b=0.0, h=0.0, K=1.0))
    >>> parse_section("*=steel,tube,d=0.1,t=0.005")[1].shape
    'tube'
    """
    group, sep, spec = text.partition("=")
    if not sep or not spec:
        raise ModelError(f"section {text!r}: write GROUP=EI:VALUE or GROUP=MATERIAL,SHAPE,d=...")
    fields: dict[str, Any] = {}
    parts = [p.strip() for p in spec.split(",") if p.strip()]
    for part in parts:
        if part.startswith("EI:"):
            fields["EI"] = _number(part[3:], text)
        elif part.startswith("E:"):
            fields["E"] = _number(part[2:], text)
        elif part in SHAPES:
            fields["shape"] = part
        elif part.lower() in MATERIALS:
            fields["E"] = part.lower()
        elif "=" in part:
            key, _, value = part.partition("=")
            if key not in ("d", "t", "b", "h", "K"):
                raise ModelError(f"section {text!r}: unknown dimension {key!r} (d, t, b, h, K)")
            fields[key] = _number(value, text)
        else:
            raise ModelError(f"section {text!r}: cannot read {part!r}")
    section = Section(**fields)
    section.bending_stiffness(
        {"force": "kN", "length": "m"} if isinstance(section.E, str) else None
    )
    return group.strip(), section


def _number(value: str, text: str) -> float:
    try:
        return float(value)
    except ValueError:
        raise ModelError(f"section {text!r}: {value!r} is not a number") from None


class Buckling(NamedTuple):
    """What :func:`buckling` returns (arrays over the springs, NaN where not in compression)."""

    forces: np.ndarray
    lengths: np.ndarray
    euler_loads: np.ndarray
    utilisation: np.ndarray
    flagged: list
    form: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: per compression member its force, Euler load and utilisation."""
        members = []
        for s in np.flatnonzero(np.isfinite(self.utilisation)):
            members.append(
                {
                    "spring": int(s),
                    "force": float(self.forces[s]),
                    "length": float(self.lengths[s]),
                    "euler_load": float(self.euler_loads[s]),
                    "utilisation": float(self.utilisation[s]),
                }
            )
        return {
            "form": self.form,
            "compression_members": members,
            "flagged": [int(s) for s in self.flagged],
            "max_utilisation": float(np.nanmax(self.utilisation, initial=0.0))
            if np.isfinite(self.utilisation).any()
            else 0.0,
        }


def buckling(
    model: Model,
    positions: np.ndarray,
    sections: dict[str, Section],
    *,
    forces: np.ndarray | None = None,
    standing: bool = True,
) -> Buckling:
    """Euler loads and utilisations of the compression members.

    Parameters
    ----------
    model : Model
    positions : (n, 3) float
        The hanging equilibrium (or the form to check when ``standing`` is False).
    sections : dict
        Group name -> :class:`Section`; ``"*"`` for every other group.
    forces : (m,) float, optional
        Member forces of ``positions`` (default: from the springs).
    standing : bool
        Check the inverted form (forces change sign), default True.

    Raises
    ------
    ModelError
        When a compression member's group has no section.
    """
    from ..analysis import springs_forces

    x = np.asarray(positions, float)
    f = springs_forces(model, x) if forces is None else np.asarray(forces, float)
    f = -f if standing else f.copy()
    lengths = np.linalg.norm(x[model.springs_ends[:, 1]] - x[model.springs_ends[:, 0]], axis=1)
    euler = np.full(model.n_springs, np.nan)
    cache: dict[str, float] = {}
    for s in np.flatnonzero(f < 0):
        group = str(model.springs_groups[s])
        section = sections.get(group, sections.get("*"))
        if section is None:
            raise ModelError(
                f"spring {s} (group {group!r}) is in compression but has no section; "
                "give one for its group or for '*'"
            )
        key = group if group in sections else "*"
        if key not in cache:
            cache[key] = section.bending_stiffness(model.units)
        euler[s] = math.pi**2 * cache[key] / (section.K * lengths[s]) ** 2
    with np.errstate(invalid="ignore"):
        util = np.where(np.isfinite(euler), -f / euler, np.nan)
    flagged = [int(s) for s in np.flatnonzero(np.nan_to_num(util) > 1.0)]
    return Buckling(f, lengths, euler, util, flagged, "standing" if standing else "as given")


def buckling_colors(report: Buckling) -> np.ndarray:
    """(m, 4) RGBA per spring: grey not in compression, green→red by utilisation, purple > 1."""
    out = np.tile(np.array([0.6, 0.6, 0.6, 1.0]), (len(report.utilisation), 1))
    u = report.utilisation
    comp = np.isfinite(u)
    v = np.clip(np.nan_to_num(u), 0.0, 1.0)
    out[comp, 0] = v[comp]
    out[comp, 1] = 0.8 * (1.0 - v[comp])
    out[comp, 2] = 0.1
    over = comp & (np.nan_to_num(u) > 1.0)
    out[over] = [0.55, 0.0, 0.65, 1.0]
    return out
