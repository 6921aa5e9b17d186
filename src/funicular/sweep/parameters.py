"""The parameters a sweep varies: their names, their values and what they edit."""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from decimal import Decimal
from typing import Any

import numpy as np

from .. import _validate
from ..errors import ModelError
from ..examples import EXAMPLES
from ..model import Model

__all__ = ["MAX_VARIANTS", "MODEL_PARAMETERS", "Parameter", "parse_setting", "parse_vary"]

#: Model-level parameters (any model), as written on the command line.
MODEL_PARAMETERS = (
    "rest_length_scale[:GROUP]",
    "stiffness_scale[:GROUP]",
    "gravity",
    "support.INDEX.x|y|z",
    "load.INDEX",
)

#: The default bound of the number of variants of one sweep (``plan_sweep``'s
#: ``max_variants``), also checked while a ``vary`` range is parsed.
MAX_VARIANTS = 100_000
SCALES = ("rest_length_scale", "stiffness_scale")


# --------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Parameter:
    """One swept parameter.

    Attributes
    ----------
    name : str
        As written: ``n``, ``rest_length_scale:ribs``, ``support.3.z``, ``load.7``.
    kind : str
        ``builder``, ``rest_length_scale``, ``stiffness_scale``, ``gravity``,
        ``support`` or ``load``.
    values : tuple
        The grid values (``START:STOP:COUNT`` spaced evenly, or the listed ones).
    low, high : float
        The range random draws come from.
    integer : bool
        Values are integers (a builder parameter whose default is an int).
    listed : bool
        The values were listed (``a,b,c``): random draws pick among them.
    group, index, axis
        The spring group, particle index and axis the parameter refers to.
    """

    name: str
    kind: str
    values: tuple
    low: float
    high: float
    integer: bool = False
    listed: bool = False
    group: str | None = None
    index: int | None = None
    axis: int | None = None


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ModelError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ModelError(f"{what}: {text!r} is not a finite number")
    return _validate.number(value, what)


def parse_vary(text: str, max_values: int = MAX_VARIANTS) -> tuple[str, tuple[float, ...], bool]:
    """Split ``NAME=START:STOP:COUNT`` (or ``NAME=V1,V2,...``) into its parts.

    Returns the name, the values and whether they were listed. More than
    ``max_values`` values are refused before any is made, so that a mistyped
    COUNT cannot exhaust the memory.

    >>> parse_vary("rest_length_scale=0.9:1.1:3")
    ('rest_length_scale', (0.9, 1.0, 1.1), False)
    >>> parse_vary("n=5,9")
    ('n', (5.0, 9.0), True)
    """
    name, sep, spec = text.partition("=")
    name = name.strip()
    what = f"vary {text!r}"
    if not sep or not name or not spec.strip():
        raise ModelError(f"{what}: write NAME=START:STOP:COUNT or NAME=V1,V2,...")
    spec = spec.strip()
    if ":" not in spec:
        items = spec.split(",")
        _check_count(len(items), max_values, what)
        return name, tuple(_number(p, what) for p in items), True
    parts = spec.split(":")
    if len(parts) != 3:
        raise ModelError(f"{what}: a range is START:STOP:COUNT (three parts)")
    start, stop = _number(parts[0], what), _number(parts[1], what)
    try:
        count = int(parts[2])
    except ValueError:
        raise ModelError(f"{what}: COUNT {parts[2]!r} is not a whole number") from None
    if count < 1:
        raise ModelError(f"{what}: COUNT must be >= 1, got {count}")
    if count == 1 and start != stop:
        raise ModelError(f"{what}: COUNT 1 needs START == STOP (or list one value)")
    _check_count(count, max_values, what)
    # the evenly spaced decimal values, each rounded once to the nearest float, so
    # that 0.9:1.1:3 gives 1.0 and the ends are exactly START and STOP
    first, last = Decimal(parts[0].strip()), Decimal(parts[1].strip())
    step = (last - first) / (count - 1) if count > 1 else Decimal(0)
    values = tuple(float(first + step * i) for i in range(count - 1)) + (stop,)
    return name, values, False


def _check_count(count: int, max_values: int, what: str) -> None:
    if count > max_values:
        raise ModelError(
            f"{what}: {count} values, more than the {max_values} variants a sweep may have "
            "(max_variants)"
        )


def parse_setting(text: str) -> tuple[str, float]:
    """Split ``NAME=VALUE`` (a fixed builder parameter).

    >>> parse_setting("n=9")
    ('n', 9.0)
    """
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise ModelError(f"fixed {text!r}: write NAME=VALUE")
    return name.strip(), _number(value.strip(), f"fixed {text!r}")


def builder_parameters(example: str) -> dict[str, type]:
    """The numeric keyword parameters of an example's builder: name -> int or float."""
    builder, _, defaults = EXAMPLES[example]
    found: dict[str, type] = {}
    for p in inspect.signature(builder).parameters.values():
        if p.kind not in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            continue
        default = defaults.get(p.name, p.default)
        if isinstance(default, bool):
            continue
        if isinstance(default, int):
            found[p.name] = int
        elif isinstance(default, float):
            found[p.name] = float
    return found


def convert(value: float, kind: type, what: str) -> int | float:
    if kind is int:
        if value != round(value):
            raise ModelError(f"{what}: must be a whole number, got {value!r}")
        return int(round(value))
    return float(value)


def model_parameter(name: str, model: Model, what: str) -> dict[str, Any]:
    """Resolve a model-level parameter name against ``model``; {} if it is not one."""
    head, _, group = name.partition(":")
    if head in SCALES:
        if group:
            groups = sorted({str(g) for g in model.springs_groups} - {""})
            if group not in groups:
                listed = ", ".join(groups) if groups else "none"
                raise ModelError(
                    f"{what}: the model has no spring group {group!r} (groups: {listed})"
                )
        return {"kind": head, "group": group or None}
    if group:
        return {}
    if name == "gravity":
        return {"kind": "gravity"}
    parts = name.split(".")
    if parts[0] == "support" and len(parts) == 3:
        index = _particle(parts[1], model, what)
        if parts[2] not in _validate.AXES:
            raise ModelError(f"{what}: the axis must be x, y or z, got {parts[2]!r}")
        axis = _validate.AXES[parts[2]]
        if not model.fixed[index, axis]:
            supports = np.flatnonzero(model.fixed[:, axis])
            listed = ", ".join(str(i) for i in supports[:12]) + (
                " ..." if len(supports) > 12 else ""
            )
            raise ModelError(
                f"{what}: particle {index} is not supported along {parts[2]} "
                f"(supported along {parts[2]}: {listed or 'none'})"
            )
        return {"kind": "support", "index": index, "axis": axis}
    if parts[0] == "load" and len(parts) == 2:
        return {"kind": "load", "index": _particle(parts[1], model, what)}
    if parts[0] in ("support", "load"):
        form = "support.INDEX.x|y|z" if parts[0] == "support" else "load.INDEX"
        raise ModelError(f"{what}: write {form}")
    return {}


def _particle(text: str, model: Model, what: str) -> int:
    try:
        index = int(text)
    except ValueError:
        raise ModelError(f"{what}: particle index {text!r} is not a whole number") from None
    if not 0 <= index < model.n_particles:
        raise ModelError(
            f"{what}: particle {index} does not exist (the model has {model.n_particles})"
        )
    return index


def is_model_level(name: str) -> bool:
    """Whether ``name`` reads as a model-level parameter (which wins over a builder's)."""
    head = name.partition(":")[0]
    return head in SCALES or name == "gravity" or name.split(".")[0] in ("support", "load")
