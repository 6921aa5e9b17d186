"""The plan of a sweep: its parameters, its variants and the tasks they are solved in."""

from __future__ import annotations

import hashlib
import inspect
import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Any

import numpy as np

from ..errors import FunicularError, ModelError
from ..examples import EXAMPLES
from ..model import Model

__all__ = [
    "MAX_VARIANTS",
    "MODEL_PARAMETERS",
    "Parameter",
    "SweepPlan",
    "parse_setting",
    "parse_vary",
    "plan_sweep",
    "variant_model",
]

#: Model-level parameters (any model), as written on the command line.
MODEL_PARAMETERS = (
    "rest_length_scale[:GROUP]",
    "stiffness_scale[:GROUP]",
    "gravity",
    "support.INDEX.x|y|z",
    "load.INDEX",
)

MAX_VARIANTS = 100_000
_AXES = {"x": 0, "y": 1, "z": 2}
_SCALES = ("rest_length_scale", "stiffness_scale")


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
    return value


def parse_vary(text: str) -> tuple[str, tuple[float, ...], bool]:
    """Split ``NAME=START:STOP:COUNT`` (or ``NAME=V1,V2,...``) into its parts.

    Returns the name, the values and whether they were listed.

    >>> parse_vary("rest_length_scale=0.9:1.1:3")
    ('rest_length_scale', (0.9, 1.0, 1.1), False)
    >>> parse_vary("n=5,9")
    ('n', (5.0, 9.0), True)
    """
    name, sep, spec = text.partition("=")
    name = name.strip()
    what = f"--vary {text!r}"
    if not sep or not name or not spec.strip():
        raise ModelError(f"{what}: write NAME=START:STOP:COUNT or NAME=V1,V2,...")
    spec = spec.strip()
    if ":" in spec:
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
        # the evenly spaced decimal values, each rounded once to the nearest float, so
        # that 0.9:1.1:3 gives 1.0 and the ends are exactly START and STOP
        first, last = Decimal(parts[0].strip()), Decimal(parts[1].strip())
        step = (last - first) / (count - 1) if count > 1 else Decimal(0)
        values = tuple(float(first + step * i) for i in range(count - 1)) + (stop,)
        return name, values, False
    values = tuple(_number(p, what) for p in spec.split(","))
    return name, values, True


def parse_setting(text: str) -> tuple[str, float]:
    """Split ``NAME=VALUE`` (a fixed builder parameter).

    >>> parse_setting("n=9")
    ('n', 9.0)
    """
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise ModelError(f"--set {text!r}: write NAME=VALUE")
    return name.strip(), _number(value.strip(), f"--set {text!r}")


def _builder_parameters(example: str) -> dict[str, type]:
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


def _convert(value: float, kind: type, what: str) -> int | float:
    if kind is int:
        if value != round(value):
            raise ModelError(f"{what}: must be a whole number, got {value!r}")
        return int(round(value))
    return float(value)


def _model_parameter(name: str, model: Model, what: str) -> dict[str, Any]:
    """Resolve a model-level parameter name against ``model``; {} if it is not one."""
    head, _, group = name.partition(":")
    if head in _SCALES:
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
        if parts[2] not in _AXES:
            raise ModelError(f"{what}: the axis must be x, y or z, got {parts[2]!r}")
        axis = _AXES[parts[2]]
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
        Builder parameters held fixed (``--set``).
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
                self._cache["base"] = Model.from_dict(self.base)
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
) -> SweepPlan:
    """Check the swept parameters against the model and lay out variants and tasks.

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

    Raises
    ------
    ModelError
        Naming the offending parameter or setting.
    """
    if mode not in ("grid", "random"):
        raise ModelError(f"mode must be 'grid' or 'random', got {mode!r}")
    if not vary:
        raise ModelError("give at least one parameter to vary (NAME=START:STOP:COUNT)")
    if int(chain) < 1:
        raise ModelError(f"chain must be >= 1, got {chain!r}")
    if not (tolerance > 0 and math.isfinite(tolerance)):
        raise ModelError(f"tolerance must be > 0, got {tolerance!r}")
    if int(max_iterations) < 1:
        raise ModelError(f"max_iterations must be >= 1, got {max_iterations!r}")
    fixed = dict(fixed or {})
    example = None
    if isinstance(target, Model):
        label, model = target.name or "model", target.copy()
    else:
        from ..io.result import load_target

        label = str(target)
        model, _, example = load_target(label)
    builder_params = _builder_parameters(example) if example else {}
    if fixed and example is None:
        raise ModelError("--set changes an example's builder parameter; the target is a model file")
    for name, value in list(fixed.items()):
        if name not in builder_params:
            known = ", ".join(sorted(builder_params)) or "none"
            raise ModelError(
                f"--set {name}: {example} has no numeric parameter {name!r} (it has: {known})"
            )
        fixed[name] = _convert(value, builder_params[name], f"--set {name}")
    if example is not None:
        from ..examples import build

        model = build(example, **fixed)

    parameters = []
    for text in vary:
        name, values, listed = parse_vary(text)
        what = f"--vary {name}"
        if name in [p.name for p in parameters]:
            raise ModelError(f"{what}: the parameter is given twice")
        resolved = _model_parameter(name, model, what)
        integer = False
        if not resolved:
            if name in builder_params:
                if name in fixed:
                    raise ModelError(f"{what}: the parameter is also fixed with --set")
                resolved = {"kind": "builder"}
                integer = builder_params[name] is int
                values = tuple(_convert(v, builder_params[name], what) for v in values)
            else:
                known = ", ".join(MODEL_PARAMETERS)
                if example:
                    known = ", ".join(sorted(builder_params)) + "; and for any model: " + known
                raise ModelError(f"{what}: unknown parameter {name!r}; the parameters are: {known}")
        parameters.append(
            Parameter(
                name=name,
                values=tuple(values),
                low=float(min(values)),
                high=float(max(values)),
                integer=integer,
                listed=listed,
                **resolved,
            )
        )

    if mode == "grid":
        if samples is not None:
            raise ModelError("samples are for random sweeps; a grid sweep takes every combination")
        total = math.prod(len(p.values) for p in parameters)
        if total > MAX_VARIANTS:
            raise ModelError(f"the grid has {total} variants; at most {MAX_VARIANTS} per sweep")
        variants = tuple(itertools.product(*(p.values for p in parameters)))
        last = len(parameters[-1].values)
        tasks = []
        for start in range(0, total, last):
            for a in range(start, start + last, int(chain)):
                tasks.append(tuple(range(a, min(a + int(chain), start + last))))
        chain_used = int(chain)
    else:
        if samples is None or int(samples) < 1:
            raise ModelError(f"a random sweep needs samples >= 1, got {samples!r}")
        if int(samples) > MAX_VARIANTS:
            raise ModelError(f"{samples} samples; at most {MAX_VARIANTS} per sweep")
        if seed is None:
            raise ModelError("a random sweep needs a seed, so that it can be resumed and repeated")
        rng = np.random.default_rng(int(seed))
        columns = []
        for p in parameters:
            if p.listed:
                column = [p.values[int(i)] for i in rng.integers(0, len(p.values), int(samples))]
            elif p.integer:
                column = [int(v) for v in rng.integers(int(p.low), int(p.high) + 1, int(samples))]
            else:
                column = [float(v) for v in rng.uniform(p.low, p.high, int(samples))]
            columns.append(column)
        variants = tuple(zip(*columns, strict=True))
        tasks = [(k,) for k in range(len(variants))]
        chain_used = 1
    return SweepPlan(
        target=label,
        example=example,
        fixed=fixed,
        base={} if example is not None else model.to_dict(),
        model_sha1=_fingerprint(model),
        parameters=tuple(parameters),
        variants=variants,
        tasks=tuple(tasks),
        mode=mode,
        seed=int(seed) if (mode == "random" and seed is not None) else None,
        chain=chain_used,
        tolerance=float(tolerance),
        max_iterations=int(max_iterations),
    )


def _fingerprint(model: Model) -> str:
    text = json.dumps(model.to_dict(), sort_keys=True, allow_nan=True)
    return hashlib.sha1(text.encode()).hexdigest()


# ------------------------------------------------------------------ variants
def _direction(vector: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 0 else fallback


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
        if p.kind in _SCALES:
            if not v > 0:
                raise ModelError(f"{what}: a scale must be > 0")
            mask = slice(None) if p.group is None else (model.springs_groups == p.group)
            if p.kind == "rest_length_scale":
                model.springs_rest_lengths[mask] *= v
            else:
                model.springs_stiffness[mask] *= v
                model.springs_EA[mask] *= v
        elif p.kind == "gravity":
            model.gravity = float(v) * down
        elif p.kind == "support":
            resolved = _model_parameter(p.name, model, what)
            model.positions[resolved["index"], resolved["axis"]] = float(v)
        elif p.kind == "load":
            index = _model_parameter(p.name, model, what)["index"]
            model.loads[index] = float(v) * _direction(model.loads[index], down)
    model.validate()
    described = ", ".join(f"{k}={v!r}" for k, v in zip(plan.names, values, strict=True))
    model.name = f"{model.name or plan.target} [{described}]"
    return model
