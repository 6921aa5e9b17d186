"""Built-in models: the paper's structures as parametrised builders.

Each builder returns a :class:`~funicular.model.Model` drawn in its start
position (a straight line, a flat net); the solver finds the hanging form.
Every builder parameter has the paper's value (or a value that reproduces the
paper's observation) as its default. :data:`EXAMPLES` maps the command-line
names to ``(builder, one-line description, defaults)``; :func:`build` makes
one by name with any builder parameter overridden. The generated nets to draw
from (flat grids, radial nets, chains; the live viewer's *Create*) are in
:mod:`.nets`.

Axes: x horizontal, y horizontal, z up; gravity acts along -z. Planar
examples lie in the x-z plane and restrain y on their free particles, so a
compressed member cannot buckle out of the plane.

>>> from funicular.examples import build
>>> build("grid-25").n_particles
676
>>> build("catenary-7", masses=15).n_particles
17
"""

from __future__ import annotations

import inspect
import typing
from collections.abc import Callable
from typing import Any

from ..errors import ModelError, quote
from ..model import Model
from ._common import MAX_PARTICLES, MAX_SPRINGS, check_size
from .force_density import cable_net, compression_grid
from .paper import (
    GRIDSHELL_SUPPORTS,
    THREE_BAR_GROUPS,
    catenary,
    cathedral,
    chain,
    chains,
    cone_dome,
    grid,
    gridshell,
    three_bar,
)
from .rods import arch_with_bending, bent_strip, cantilever

__all__ = [
    "EXAMPLES",
    "MAX_PARTICLES",
    "MAX_SPRINGS",
    "check_size",
    "build",
    "parameters",
    "chain",
    "catenary",
    "chains",
    "three_bar",
    "THREE_BAR_GROUPS",
    "cone_dome",
    "grid",
    "cathedral",
    "gridshell",
    "GRIDSHELL_SUPPORTS",
    "cable_net",
    "compression_grid",
]


#: ``chain-40`` is drawn unstressed (rest length = drawn spacing) with soft springs, as in
#: the paper's real-time models: it sags by stretching about 30 % at the supports.
EXAMPLES: dict[str, tuple[Callable[..., Model], str, dict[str, Any]]] = {
    "chain-40": (
        chain,
        "40 equal masses on springs between two supports, released from a straight line (Fig. 2)",
        {"n": 41, "rest_length": 10.0 / 41, "stiffness": 3000.0, "planar": True},
    ),
    "catenary-7": (
        catenary,
        "7 masses on a chain of length L between level supports vs. the catenary (Fig. 6)",
        {},
    ),
    "chains": (
        chains,
        "combined hanging chains, three springs at every junction: a unique form (Fig. 3)",
        {},
    ),
    "three-bar": (
        three_bar,
        "a point load on three pinned bars; cd_extra_length > 0 adds self-stress (Fig. 4)",
        {},
    ),
    "cone-dome": (
        cone_dome,
        "one radial-and-ring net that hangs as a dome or (shape=cone) a cone (Fig. 5)",
        {},
    ),
    "grid-25": (
        grid,
        "25×25 squares hung at four nodes four squares in from the corners (Fig. 7)",
        {},
    ),
    "cathedral": (
        cathedral,
        "four bays of hanging transverse arches; optional ribs between bays and towers (Fig. 8)",
        {},
    ),
    "gridshell": (
        gridshell,
        "a grid hung from its corners and irregular edge / interior points (Fig. 9)",
        {},
    ),
    "cable-net": (
        cable_net,
        "jax_fdm's prestressed cable net: force densities, four corners, two raised",
        {},
    ),
    "compression-grid": (
        compression_grid,
        "a force-density grid held along its edge, standing up in compression",
        {},
    ),
    "cantilever": (cantilever, "a clamped rod under a dead tip load: the elastica", {}),
    "bent-strip": (bent_strip, "a strip whose clamped ends are pushed together", {}),
    "arch-with-bending": (
        arch_with_bending,
        "a catenary arch given bending stiffness, loaded off its funicular",
        {},
    ),
}


def parameters(name: str) -> dict[str, tuple[Any, Any]]:
    """The parameters of example ``name``: ``{parameter: (default, type)}``.

    Defaults are the example's (which may differ from the builder's own);
    types are the builder's annotations, resolved.

    >>> default, kind = parameters("catenary-7")["masses"]
    >>> default, kind
    (7, <class 'int'>)
    """
    builder, _, defaults = _entry(name)
    hints = typing.get_type_hints(builder)
    out = {}
    for p in inspect.signature(builder).parameters.values():
        default = defaults.get(p.name, p.default)
        out[p.name] = (default, hints.get(p.name, Any))
    return out


def _entry(name: str) -> tuple[Callable[..., Model], str, dict[str, Any]]:
    if name not in EXAMPLES:
        known = ", ".join(sorted(EXAMPLES))
        raise ModelError(f"unknown example {quote(name)}; the examples are: {known}")
    return EXAMPLES[name]


def build(name: str, **params: Any) -> Model:
    """Build the example called ``name`` with ``params`` overriding its defaults.

    Every parameter of the example's builder is accepted; an unknown one is an
    error that lists the known ones.

    >>> build("three-bar", cd_extra_length=0.01).name
    'three-bar'
    """
    builder, _, defaults = _entry(name)
    known = inspect.signature(builder).parameters
    unknown = [p for p in params if p not in known]
    if unknown:
        raise ModelError(
            f"example {quote(name)} has no parameter {quote(unknown[0])}; its parameters are: "
            + ", ".join(known)
        )
    return builder(**{**defaults, **params}).replace(validate=False, name=name)
