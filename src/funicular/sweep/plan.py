"""The plan of a sweep: its parameters, its variants and the tasks they are solved in."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _validate
from ..errors import FunicularError, ModelError
from ..io.model_file import model_document, model_from_document
from ..model import Model
from .parameters import (
    MAX_VARIANTS,
    MODEL_PARAMETERS,
    SCALES,
    Parameter,
    builder_parameters,
    convert,
    is_model_level,
    model_parameter,
    parse_vary,
)

__all__ = [
    "MAX_PARTICLES",
    "MAX_SPRINGS",
    "SweepPlan",
    "estimate_size",
    "plan_sweep",
    "variant_model",
]

#: The default bounds of one variant (``plan_sweep``'s ``max_particles`` and
#: ``max_springs``): a sweep is refused before it starts when one would exceed them.
MAX_PARTICLES = 1_000_000
MAX_SPRINGS = 4_000_000


# --------------------------------------------------------------------- plan
@dataclass(frozen=True)
class SweepPlan:
    """Everything a worker needs to solve any variant of a sweep (picklable).

    Build it with :func:`plan_sweep`.

    Attributes
    ----------
    target : str
        The example name or model file the sweep started from.
    example : str or None
        The example name, when the base is a built-in example.
    fixed : dict
        Builder parameters held fixed (``fixed``).
    base : dict
        The base model's file document; empty for an example, which every
        process builds itself (so tasks stay small).
    model_sha1 : str
        Fingerprint of the base model's document (compared on resume).
    parameters : tuple of Parameter
    variants : tuple of tuple
        One tuple of values (in the order of ``parameters``) per variant.
    tasks : tuple of tuple of int
        Variant indices solved in one process, in order (warm-start chains).
    mode : str
        ``grid`` or ``random``.
    seed : int or None
    chain : int
    tolerance : float
    max_iterations : int
    """

    target: str
    example: str | None
    fixed: dict
    base: dict
    model_sha1: str
    parameters: tuple
    variants: tuple
    tasks: tuple
    mode: str
    seed: int | None
    chain: int
    tolerance: float
    max_iterations: int
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_cache"] = {}
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    @property
    def names(self) -> list[str]:
        """The parameter names, which are also the table's first columns after ``variant``."""
        return [p.name for p in self.parameters]

    def values(self, variant: int) -> dict[str, int | float]:
        """The parameter values of ``variant``."""
        return dict(zip(self.names, self.variants[variant], strict=True))

    def variant_dicts(self) -> list[dict[str, Any]]:
        """Every variant as ``{"variant": k, "values": {...}}``."""
        return [{"variant": k, "values": self.values(k)} for k in range(len(self.variants))]

    def spec(self) -> dict[str, Any]:
        """What defines the sweep's rows (written to ``sweep.json``, compared on resume)."""
        return {
            "format": "funicular-sweep",
            "version": 1,
            "target": self.target,
            "example": self.example,
            "fixed": dict(self.fixed),
            "model_sha1": self.model_sha1,
            "parameters": [
                {
                    "name": p.name,
                    "values": list(p.values),
                    "low": p.low,
                    "high": p.high,
                    "integer": p.integer,
                    "listed": p.listed,
                }
                for p in self.parameters
            ],
            "mode": self.mode,
            "seed": self.seed,
            "chain": self.chain,
            "variants": len(self.variants),
            "tolerance": self.tolerance,
            "max_iterations": self.max_iterations,
        }

    def base_model(self) -> Model:
        """The base model (cached per process)."""
        if "base" not in self._cache:
            if self.example is not None:
                from ..examples import build

                self._cache["base"] = build(self.example, **self.fixed)
            else:
                self._cache["base"] = model_from_document(self.base)
        return self._cache["base"]


def plan_sweep(
    target: str | Model,
    vary: Sequence[str],
    *,
    fixed: dict[str, float] | None = None,
    mode: str = "grid",
    samples: int | None = None,
    seed: int | None = 0,
    chain: int = 8,
    tolerance: float = 1e-9,
    max_iterations: int = 500,
    max_variants: int = MAX_VARIANTS,
    max_particles: int = MAX_PARTICLES,
    max_springs: int = MAX_SPRINGS,
) -> SweepPlan:
    """Check the swept parameters against the model and lay out variants and tasks.

    The plan is made in named steps, each refusing what it cannot use before
    the next one spends anything: the options, the base, the fixed builder
    parameters, the swept parameters, the size of the largest variant, the
    variants and the tasks.

    Parameters
    ----------
    target : str or Model
        A built-in example's name, a model or result file, or a model.
    vary : sequence of str
        ``NAME=START:STOP:COUNT`` or ``NAME=V1,V2,...``, one per parameter.
    fixed : dict, optional
        Builder parameters held fixed (example targets only).
    mode : {"grid", "random"}
        All combinations, or ``samples`` random draws.
    samples : int
        Number of random draws (``mode="random"``).
    seed : int
        Seed of the random draws.
    chain : int
        Longest run of neighbouring variants solved in one task with warm starts
        (grid mode; 1 turns warm starts off).
    tolerance, max_iterations
        Passed to :func:`funicular.solve` for every variant.
    max_variants : int
        The most variants the sweep may have (grid combinations or samples).
    max_particles, max_springs : int
        The most particles and springs one variant may have. When builder
        parameters grow the model, the largest variant's size is estimated from
        the builder at its defaults and at doubled values, before any variant
        is built.

    Raises
    ------
    ModelError
        Naming the offending parameter (by this function's parameter names:
        ``vary``, ``fixed``, ``max_variants``, ...).
    """
    limits = _limits(max_variants, max_particles, max_springs)
    _check_options(mode, vary, samples, seed, chain, tolerance, max_iterations, limits)
    label, example, model = _open_base(target)
    builder_params = builder_parameters(example) if example else {}
    fixed = _fixed_settings(fixed or {}, example, builder_params)
    parsed = _parse_swept(vary, limits["max_variants"])
    builder_swept = _builder_swept(parsed, fixed, example, builder_params)
    if example is not None:
        _check_size(example, {**fixed, **builder_swept}, limits)
        from ..examples import build

        model = build(example, **fixed)
    else:
        _check_base_size(model, limits)
    parameters = tuple(_parameter(item, model, example, builder_params) for item in parsed)
    if mode == "grid":
        variants, tasks, chain_used = _grid(parameters, int(chain), limits["max_variants"])
    else:
        variants, tasks, chain_used = _random(parameters, int(samples), int(seed))
    return SweepPlan(
        target=label,
        example=example,
        fixed=fixed,
        base={} if example is not None else model_document(model),
        model_sha1=_fingerprint(model),
        parameters=parameters,
        variants=variants,
        tasks=tasks,
        mode=mode,
        seed=int(seed) if mode == "random" else None,
        chain=chain_used,
        tolerance=float(tolerance),
        max_iterations=int(max_iterations),
    )


def _positive_count(value: Any, what: str) -> int:
    if not _validate.is_number(value) or value != int(value) or value < 1:
        raise ModelError(f"{what} must be a whole number >= 1, got {value!r}")
    return int(value)


def _limits(max_variants: Any, max_particles: Any, max_springs: Any) -> dict[str, int]:
    return {
        "max_variants": _positive_count(max_variants, "max_variants"),
        "max_particles": _positive_count(max_particles, "max_particles"),
        "max_springs": _positive_count(max_springs, "max_springs"),
    }


def _check_options(mode, vary, samples, seed, chain, tolerance, max_iterations, limits) -> None:
    """Refuse options that make no sweep, before the base is read."""
    if mode not in ("grid", "random"):
        raise ModelError(f"mode must be 'grid' or 'random', got {mode!r}")
    if not vary:
        raise ModelError("give at least one parameter in vary (NAME=START:STOP:COUNT)")
    _positive_count(chain, "chain")
    _positive_count(max_iterations, "max_iterations")
    if not (_validate.is_number(tolerance) and math.isfinite(tolerance) and tolerance > 0):
        raise ModelError(f"tolerance must be > 0, got {tolerance!r}")
    from ..options import MAX_TOLERANCE, tolerance_bound_message

    if tolerance > MAX_TOLERANCE:
        raise ModelError(f"tolerance {tolerance_bound_message(float(tolerance))}")
    whole = _validate.is_number(seed) and math.isfinite(seed) and seed == int(seed)
    if seed is not None and not (whole and seed >= 0):
        raise ModelError(f"seed must be a whole number >= 0, got {seed!r}")
    if mode == "grid":
        if samples is not None:
            raise ModelError("samples are for random sweeps; a grid sweep takes every combination")
        return
    if samples is None or not _validate.is_number(samples) or int(samples) < 1:
        raise ModelError(f"a random sweep needs samples >= 1, got {samples!r}")
    if int(samples) > limits["max_variants"]:
        raise ModelError(
            f"samples {int(samples)}: more than the {limits['max_variants']} variants a sweep "
            "may have (max_variants)"
        )
    if seed is None:
        raise ModelError("a random sweep needs a seed, so that it can be resumed and repeated")


def _open_base(target: str | Model) -> tuple[str, str | None, Model]:
    """The label, the example name (or None) and the base model as first read."""
    if isinstance(target, Model):
        return target.name or "model", None, target.copy()
    from ..io.result import load_target

    model, _, example = load_target(str(target))
    return str(target), example, model


def _fixed_settings(
    fixed: dict[str, float], example: str | None, builder_params: dict[str, type]
) -> dict[str, int | float]:
    """The fixed builder parameters, each checked against the builder and typed like it."""
    if fixed and example is None:
        raise ModelError("fixed holds an example's builder parameters; the target is a model file")
    out = {}
    for name, value in fixed.items():
        if name not in builder_params:
            known = ", ".join(sorted(builder_params)) or "none"
            raise ModelError(
                f"fixed {name}: {example} has no numeric parameter {name!r} (it has: {known})"
            )
        out[name] = convert(_validate.number(value, f"fixed {name}"), builder_params[name],
                             f"fixed {name}")  # fmt: skip
    return out


def _parse_swept(vary: Sequence[str], max_values: int) -> list[tuple[str, tuple, bool]]:
    parsed: list[tuple[str, tuple, bool]] = []
    for text in vary:
        name, values, listed = parse_vary(text, max_values)
        if name in [p[0] for p in parsed]:
            raise ModelError(f"vary {name}: the parameter is given twice")
        parsed.append((name, values, listed))
    return parsed


def _builder_swept(
    parsed: list[tuple[str, tuple, bool]],
    fixed: dict[str, int | float],
    example: str | None,
    builder_params: dict[str, type],
) -> dict[str, int | float]:
    """The largest value of every swept builder parameter (for the size estimate)."""
    largest: dict[str, int | float] = {}
    for name, values, _ in parsed:
        if is_model_level(name) or name not in builder_params:
            continue
        if name in fixed:
            raise ModelError(f"vary {name}: the parameter is also given in fixed")
        typed = [convert(v, builder_params[name], f"vary {name}") for v in values]
        largest[name] = max(typed)
    return largest


def _model_size(model: Model) -> tuple[int, int]:
    return model.n_particles, model.n_springs


def _size_laws(example: str, names: Sequence[str]) -> tuple[tuple[int, int], dict]:
    """The example's size at its defaults and how it grows with each integer parameter.

    Returns ``(particles, springs)`` at the defaults and, per parameter, the
    coefficients of the polynomial (of degree two at most, through the sizes
    built at the default, twice and three times the default) that gives the
    number of particles and of springs as the parameter alone changes: the
    builders' counts are such polynomials (``n + 1``, ``n * n``, ``2 n (n - 1)``).
    """
    from ..examples import build, parameters

    base = _model_size(build(example))
    laws = {}
    for name in names:
        default = parameters(example)[name][0]
        if not isinstance(default, int) or isinstance(default, bool) or default < 1:
            continue
        points = [(default, base)]
        for probe in (2 * default, 3 * default):
            try:
                points.append((probe, _model_size(build(example, **{name: probe}))))
            except FunicularError:
                break
        x = np.array([p for p, _ in points], float)
        laws[name] = [
            np.polyfit(x, [size[k] for _, size in points], len(points) - 1) for k in range(2)
        ]
    return base, laws


def estimate_size(example: str, builder_values: dict[str, int | float]) -> tuple[float, float]:
    """The particles and springs of ``example`` built with ``builder_values``, without building it.

    The estimate is the builder's size at its defaults times, for every
    integer parameter, the growth its polynomial law (:func:`_size_laws`)
    gives; it is exact for counts that are products of such polynomials, one
    per parameter (a grid's ``n * n``, a dome's rings times radials). Float
    parameters are taken not to change the counts.

    >>> [round(v) for v in estimate_size("grid-25", {"n": 100})]
    [10000, 19800]
    """
    integers = {
        k: v for k, v in builder_values.items() if isinstance(v, int) and not isinstance(v, bool)
    }
    base, laws = _size_laws(example, list(integers))
    estimate = [float(base[0]), float(base[1])]
    for name, value in integers.items():
        for k in range(2):
            if name in laws and base[k] > 0:
                estimate[k] *= max(0.0, float(np.polyval(laws[name][k], value))) / base[k]
    return estimate[0], estimate[1]


def _check_size(example: str, builder_values: dict[str, int | float], limits: dict) -> None:
    """Refuse a sweep whose largest variant would exceed ``max_particles`` or ``max_springs``.

    The counts grow with each parameter, so the largest value of each gives
    the largest variant; it is estimated (:func:`estimate_size`) so that a value
    such as ``n=100000000`` is refused before any model of that size is built.
    """
    if not any(isinstance(v, int) for v in builder_values.values()):
        return
    estimate = estimate_size(example, builder_values)
    integers = {k: v for k, v in builder_values.items() if isinstance(v, int)}
    given = ", ".join(f"{k}={v!r}" for k, v in integers.items())
    for k, (what, limit) in enumerate((("particles", "max_particles"), ("springs", "max_springs"))):
        if estimate[k] > limits[limit]:
            raise ModelError(
                f"the largest variant ({given}) would have about {estimate[k]:.3g} {what}, "
                f"more than the {limits[limit]} one variant may have ({limit})"
            )


def _check_base_size(model: Model, limits: dict) -> None:
    for what, count, limit in (
        ("particles", model.n_particles, "max_particles"),
        ("springs", model.n_springs, "max_springs"),
    ):
        if count > limits[limit]:
            raise ModelError(
                f"the model has {count} {what}, more than the {limits[limit]} one variant "
                f"may have ({limit})"
            )


def _parameter(
    item: tuple[str, tuple, bool],
    model: Model,
    example: str | None,
    builder_params: dict[str, type],
) -> Parameter:
    """One swept parameter resolved against the base model (or the example's builder)."""
    name, values, listed = item
    what = f"vary {name}"
    resolved = model_parameter(name, model, what)
    integer = False
    if not resolved:
        if name not in builder_params:
            known = ", ".join(MODEL_PARAMETERS)
            if example:
                known = ", ".join(sorted(builder_params)) + "; and for any model: " + known
            raise ModelError(f"{what}: unknown parameter {name!r}; the parameters are: {known}")
        resolved = {"kind": "builder"}
        integer = builder_params[name] is int
        values = tuple(convert(v, builder_params[name], what) for v in values)
    return Parameter(
        name=name,
        values=tuple(values),
        low=float(min(values)),
        high=float(max(values)),
        integer=integer,
        listed=listed,
        **resolved,
    )


def _grid(parameters: Sequence[Parameter], chain: int, max_variants: int):
    """Every combination (the last parameter fastest), cut into warm-start runs of ``chain``."""
    total = math.prod(len(p.values) for p in parameters)
    if total > max_variants:
        raise ModelError(
            f"the grid has {total} variants, more than the {max_variants} a sweep may have "
            "(max_variants)"
        )
    variants = tuple(itertools.product(*(p.values for p in parameters)))
    last = len(parameters[-1].values)
    tasks = []
    for start in range(0, total, last):
        for a in range(start, start + last, chain):
            tasks.append(tuple(range(a, min(a + chain, start + last))))
    return variants, tuple(tasks), chain


def _random(parameters: Sequence[Parameter], samples: int, seed: int):
    """``samples`` draws with ``seed``: among listed values, or uniform in the range."""
    for p in parameters:
        if not (p.listed or p.integer) and not math.isfinite(p.high - p.low):
            raise ModelError(
                f"vary {p.name}: the range from {p.low:g} to {p.high:g} is wider than a "
                "floating-point number holds: random draws need a finite width"
            )
    rng = np.random.default_rng(seed)
    columns = []
    for p in parameters:
        if p.listed:
            column = [p.values[int(i)] for i in rng.integers(0, len(p.values), samples)]
        elif p.integer:
            column = [int(v) for v in rng.integers(int(p.low), int(p.high) + 1, samples)]
        else:
            column = [float(v) for v in rng.uniform(p.low, p.high, samples)]
        columns.append(column)
    variants = tuple(zip(*columns, strict=True))
    return variants, tuple((k,) for k in range(len(variants))), 1


def _fingerprint(model: Model) -> str:
    text = json.dumps(model_document(model), sort_keys=True, allow_nan=True)
    return hashlib.sha1(text.encode()).hexdigest()


# ------------------------------------------------------------------ variants
def _direction(vector: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 0 else fallback


def _refuse_overflowing_form(plan: SweepPlan, values: tuple, model: Model) -> None:
    """Refuse a variant whose hanging form could overflow, naming its parameter values.

    The model's checks bound what it is drawn with (extent, stiffness, the force
    scale k·L); but the form it hangs in can be far larger: each spring
    reaches its rest length plus its stretch, at most about the total load over its
    stiffness. When the drawn extent plus all of that is beyond where the solver's
    squares overflow, the variant has no form the solver can compute.
    """
    from .._validate import LARGEST
    from ..analysis import load_scale

    elastic = np.isnan(model.springs_force_density)  # a force-density spring has no stiffness
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        rest = float(np.sum(model.springs_rest_lengths[elastic]))
        stretch = float(np.sum(load_scale(model) / np.abs(model.springs_k[elastic])))
        extent = float(np.ptp(model.positions, axis=0).max(initial=0.0))
        reach = extent + rest + stretch
    if reach <= LARGEST:
        return
    what = ", ".join(f"{p.name}={v!r}" for p, v in zip(plan.parameters, values, strict=True))
    raise ModelError(
        f"{what}: its hanging form could reach {reach:.3g} (rest lengths {rest:.3g} in all, "
        f"stretch under the load up to {stretch:.3g}): the solver squares it, and beyond "
        f"{LARGEST:.3g} that overflows"
    )


def variant_model(plan: SweepPlan, variant: int) -> Model:
    """The model of ``variant``: the base (rebuilt when builder parameters vary) edited.

    Raises
    ------
    ModelError
        When a value is out of range for the model (reported in the variant's row).
    """
    values = plan.variants[variant]
    builder_values = {
        p.name: v for p, v in zip(plan.parameters, values, strict=True) if p.kind == "builder"
    }
    if builder_values:
        from ..examples import build

        try:
            model = build(plan.example, **plan.fixed, **builder_values)
        except FunicularError as exc:
            given = ", ".join(f"{k}={v!r}" for k, v in builder_values.items())
            raise ModelError(f"{given}: {exc}") from None
    else:
        model = plan.base_model().copy()
    down = _direction(model.gravity, np.array([0.0, 0.0, -1.0]))
    for p, v in zip(plan.parameters, values, strict=True):
        what = f"{p.name}={v!r}"
        if p.kind in SCALES:
            if not v > 0:
                raise ModelError(f"{what}: a scale must be > 0")
            mask = slice(None) if p.group is None else (model.springs_groups == p.group)
            names = ["springs_rest_lengths"]
            if p.kind != "rest_length_scale":
                names = ["springs_stiffness", "springs_EA"]
            for name in names:  # the model's arrays are read-only: scale a copy
                scaled = getattr(model, name).copy()
                scaled[mask] *= v
                model = model.replace(validate=False, **{name: scaled})
        elif p.kind == "gravity":
            model = model.replace(validate=False, gravity=float(v) * down)
        elif p.kind == "support":
            resolved = model_parameter(p.name, model, what)
            positions = model.positions.copy()
            positions[resolved["index"], resolved["axis"]] = float(v)
            model = model.replace(validate=False, positions=positions)
        elif p.kind == "load":
            index = model_parameter(p.name, model, what)["index"]
            loads = model.loads.copy()
            loads[index] = float(v) * _direction(model.loads[index], down)
            model = model.replace(validate=False, loads=loads)
    model.validate()
    _refuse_overflowing_form(plan, values, model)
    described = ", ".join(f"{k}={v!r}" for k, v in zip(plan.names, values, strict=True))
    return model.replace(validate=False, name=f"{model.name or plan.target} [{described}]")
