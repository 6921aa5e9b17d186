"""Parameter sweeps: the family of funicular forms, side by side.

A sweep varies parameters of a model, solves every variant to equilibrium and
writes one table row per variant with the parameters and a few metrics a
designer picks forms by (load path, sag, member forces, reactions).

Parameters are of two kinds:

- an example builder's own parameters (``n``, ``spacing``, ``mass``, ...), when
  the sweep starts from a built-in example; read from the builder's signature;
- model-level ones, for any model: ``rest_length_scale`` (every spring, or
  ``rest_length_scale:GROUP`` for one group of ``springs_groups``),
  ``stiffness_scale`` (also ``:GROUP``), ``gravity`` (its magnitude, along the
  model's gravity direction), ``support.INDEX.x|y|z`` (a support's coordinate)
  and ``load.INDEX`` (a point load's magnitude, along its direction, or along
  gravity where the particle carries none). A model-level name wins over a
  builder parameter of the same name.

Variants come from the grid of all combinations (the last parameter varying
fastest) or from ``samples`` random draws with a seed.

Warm start. Neighbouring variants have neighbouring forms, so a solve started
from the neighbour's form needs a few Newton steps where one from the drawn
form needs many. To keep the table identical to the last bit whichever runner
solves it, the neighbours are fixed by the sweep itself: the grid is cut into
*tasks*, runs of at most ``chain`` variants along the last parameter, and
each task is solved in order inside one process, every variant starting from
the previous one's form (or from the drawn form when that did not converge,
the topology differs, or the warm solve fails, which is then redone cold).
Random sweeps solve each variant from its drawn form. ``chain=1`` turns warm
starts off. Every task runs BLAS and OpenMP on one thread (through
threadpoolctl, as Dask's workers do anyway), so no rounding depends on the
runner either.

Runners: this process; a local process pool (``workers``; a pool whose worker
dies is restarted and the unfinished tasks rerun); a Dask cluster
(``scheduler``: ``"local"`` starts a ``LocalCluster`` on the loopback
interface, ``tcp://HOST:PORT`` connects to a running scheduler; Dask reruns the
task of a worker that dies). Rows reach the journal as tasks finish, in any
order; the table is sorted by variant.

Output folder::

    sweep.json       what was swept (checked by resume)
    rows.jsonl       the journal: one line per finished variant, appended a
                     task at a time in one write, so an interruption keeps
                     every finished row; resume skips the tasks it holds
    table.parquet    the table (table.csv when pyarrow is missing), rewritten
                     atomically from the journal
    forms/           variant-NNNNN.npz: positions, forces and spring ends of
                     each variant (for the gallery)
    results/         variant-NNNNN.json result files, when asked

Examples
--------
>>> from funicular.sweep import plan_sweep, solve_task
>>> plan = plan_sweep("chain-40", ["rest_length_scale=1.0:1.2:3"], fixed={"n": 8})
>>> [v["values"] for v in plan.variant_dicts()]
[{'rest_length_scale': 1.0}, {'rest_length_scale': 1.1}, {'rest_length_scale': 1.2}]
>>> rows = [out["row"] for out in solve_task(plan, plan.tasks[0])]
>>> [bool(r["converged"]) for r in rows], rows[1]["warm_start"]
([True, True, True], True)
"""

from __future__ import annotations

import hashlib
import inspect
import itertools
import json
import math
import os
import pickle
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any

import numpy as np

from .analysis import load_path, reference_height
from .errors import FunicularError, ModelError, SolverError
from .examples import EXAMPLES
from .model import Model, write_json_atomic, write_text_atomic

__all__ = [
    "METRICS",
    "MODEL_PARAMETERS",
    "Parameter",
    "SweepPlan",
    "SweepReport",
    "parse_vary",
    "parse_setting",
    "plan_sweep",
    "variant_model",
    "variant_metrics",
    "solve_task",
    "run_sweep",
    "read_journal",
    "read_table",
    "write_table",
    "best_variant",
]

#: Model-level parameters (any model), as written on the command line.
MODEL_PARAMETERS = (
    "rest_length_scale[:GROUP]",
    "stiffness_scale[:GROUP]",
    "gravity",
    "support.INDEX.x|y|z",
    "load.INDEX",
)

#: Metric columns of the table, in order, with their types and meaning.
METRICS: dict[str, tuple[str, str]] = {
    "converged": ("bool", "equilibrium reached to the tolerance"),
    "stable": ("bool", "the exact Hessian is positive definite there (a strict minimum)"),
    "warm_start": ("bool", "solved from the previous variant's form"),
    "iterations": ("int", "Newton iterations"),
    "residual": ("float", "largest out-of-balance force"),
    "relative_residual": ("float", "residual / total applied load"),
    "max_tension": ("float", "largest tension force"),
    "max_compression": ("float", "largest compression force (positive number)"),
    "sag": ("float", "depth of the lowest particle below the mean support level"),
    "rise": ("float", "height of the highest particle above the mean support level"),
    "total_length": ("float", "sum of the spring lengths"),
    "load_path": ("float", "sum of |force| x length over the springs"),
    "n_tension": ("int", "springs in tension"),
    "n_compression": ("int", "springs in compression"),
    "n_slack": ("int", "springs carrying no force"),
    "reaction_x": ("float", "sum of the support reactions along x"),
    "reaction_y": ("float", "sum of the support reactions along y"),
    "reaction_z": ("float", "sum of the support reactions along z"),
    "max_reaction": ("float", "largest reaction at one particle (magnitude)"),
    "max_thrust": ("float", "largest reaction component across gravity at one particle"),
    "energy": ("float", "total potential energy"),
    "reason": ("str", "why the solver stopped"),
    "error": ("str", "why the variant could not be solved (empty when it was)"),
}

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
                from .examples import build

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
        from .io.result import load_target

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
        from .examples import build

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
        from .examples import build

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


def variant_metrics(model: Model, result: Any) -> dict[str, Any]:
    """The table's metrics of one solved variant (see :data:`METRICS`)."""
    x = np.asarray(result.positions, float)
    forces = np.asarray(result.forces, float)
    lengths = np.asarray(result.lengths, float)
    reactions = np.asarray(result.reactions, float)
    g = model.gravity
    axis = int(np.argmax(np.abs(g))) if np.any(g) else 2
    up = -1.0 if (np.any(g) and g[axis] > 0) else 1.0
    heights = up * x[:, axis]
    ref = up * reference_height(model, x, axis)
    across = np.delete(reactions, axis, axis=1)
    total = reactions.sum(axis=0)
    return {
        "converged": bool(result.converged),
        "stable": bool(result.stable),
        "iterations": int(result.iterations),
        "residual": float(result.residual),
        "relative_residual": float(result.relative_residual),
        "max_tension": float(forces.max(initial=0.0)),
        "max_compression": float(-forces.min(initial=0.0)),
        "sag": float(ref - heights.min(initial=ref)),
        "rise": float(heights.max(initial=ref) - ref),
        "total_length": float(lengths.sum()),
        "load_path": load_path(model, x),
        "n_tension": int(np.sum(forces > 0)),
        "n_compression": int(np.sum(forces < 0)),
        "n_slack": int(np.sum(forces == 0)),
        "reaction_x": float(total[0]),
        "reaction_y": float(total[1]),
        "reaction_z": float(total[2]),
        "max_reaction": float(np.linalg.norm(reactions, axis=1).max(initial=0.0)),
        "max_thrust": float(np.linalg.norm(across, axis=1).max(initial=0.0)),
        "energy": float(result.energy),
        "reason": str(result.reason),
        "error": "",
    }


def _empty_row(plan: SweepPlan, variant: int, error: str) -> dict[str, Any]:
    row: dict[str, Any] = {"variant": variant, **plan.values(variant)}
    for name, (kind, _) in METRICS.items():
        row[name] = {"bool": False, "int": None, "float": math.nan, "str": ""}[kind]
    row["reason"] = "not solved"
    row["error"] = error
    return row


def solve_task(
    plan: SweepPlan, task: Sequence[int], *, forms: bool = True, results: bool = False
) -> list[dict[str, Any]]:
    """Solve the variants of one task in order, each warm-started from the last.

    Returns one dict per variant: ``row`` (the table row), ``form`` (positions,
    forces, ends; when ``forms``) and ``result`` (the result file document; when
    ``results``). A variant that fails is recorded in its row (``error``), and
    the next one starts from its drawn form.
    """
    with _one_thread():
        return _solve_task(plan, task, forms, results)


def _one_thread():
    """BLAS and OpenMP on one thread, as on Dask's workers: the same rounding on every runner.

    A sweep runs in parallel across variants, not inside one; without threadpoolctl
    the libraries keep their own settings.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


def _solve_task(plan: SweepPlan, task: Sequence[int], forms: bool, results: bool) -> list:
    from .io.result import result_document
    from .solvers.static import solve
    from .structure import build_structure

    outputs = []
    previous = None  # (model, result) of the last converged variant
    structure = None
    for variant in task:
        out: dict[str, Any] = {"variant": int(variant)}
        try:
            model = variant_model(plan, variant)
        except Exception as exc:  # a bad value is this variant's failure, not the sweep's
            out["row"] = _empty_row(plan, variant, f"bad parameter: {_words(exc)}")
            outputs.append(out)
            previous = None
            continue
        try:
            start = None
            if previous is not None:
                pm, pr = previous
                if np.array_equal(pm.springs_ends, model.springs_ends) and np.array_equal(
                    pm.fixed, model.fixed
                ):
                    start = np.where(model.fixed, model.positions, pr.positions)
            if structure is None or not structure.matches(model.springs_ends, model.fixed):
                structure = build_structure(model.springs_ends, model.fixed)
            # one thread for the factorisation as well: solve() would otherwise give the
            # sparse back end every core (and PARDISO's rounding depends on its thread count)
            kwargs = {
                "tolerance": plan.tolerance,
                "max_iterations": plan.max_iterations,
                "factor_threads": 1,
            }
            result = solve(model, positions=start, structure=structure, **kwargs)
            warm = start is not None
            if warm and not result.converged:
                result = solve(model, structure=structure, **kwargs)
                warm = False
        except Exception as exc:  # the solver's failure is recorded, the sweep goes on
            out["row"] = _empty_row(plan, variant, f"solver error: {_words(exc)}")
            outputs.append(out)
            previous = None
            continue
        row = {"variant": int(variant), **plan.values(variant), **variant_metrics(model, result)}
        row["warm_start"] = warm
        out["row"] = row
        if forms:
            out["form"] = {
                "positions": np.asarray(result.positions, float),
                "forces": np.asarray(result.forces, float),
                "ends": np.asarray(model.springs_ends, np.int64),
            }
        if results:
            out["result"] = result_document(model, result, sweep_variant=int(variant))
        outputs.append(out)
        previous = (model, result) if result.converged else None
    return outputs


def _words(exc: BaseException) -> str:
    text = str(exc).strip()
    return text if isinstance(exc, FunicularError) and text else f"{type(exc).__name__}: {text}"


# -------------------------------------------------------------------- table
def _columns(plan_spec: dict[str, Any]) -> list[tuple[str, str]]:
    cols = [("variant", "int")]
    for p in plan_spec["parameters"]:
        cols.append((p["name"], "int" if p["integer"] else "float"))
    cols.extend((name, kind) for name, (kind, _) in METRICS.items())
    return cols


def write_table(
    path: str | os.PathLike, rows: Iterable[dict[str, Any]], spec: dict[str, Any]
) -> Path:
    """Write ``rows`` (sorted by variant) as Parquet, or CSV when the path ends in .csv.

    The file is replaced atomically. Returns the path written.
    """
    path = Path(path)
    ordered = sorted(rows, key=lambda r: r["variant"])
    cols = _columns(spec)
    if path.suffix == ".csv":
        import csv
        import io

        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow([name for name, _ in cols])
        for row in ordered:
            writer.writerow(["" if row.get(name) is None else _cell(row[name]) for name, _ in cols])
        write_text_atomic(path, buffer.getvalue())
        return path
    import pyarrow as pa
    import pyarrow.parquet as pq

    types = {"int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(), "str": pa.string()}
    arrays = [pa.array([row.get(name) for row in ordered], type=types[kind]) for name, kind in cols]
    table = pa.table(arrays, names=[name for name, _ in cols])
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    write_text_atomic(path, sink.getvalue().to_pybytes())
    return path


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def read_table(path: str | os.PathLike) -> list[dict[str, Any]]:
    """Read a sweep table (Parquet or CSV) back as a list of rows.

    CSV cells are typed back by the column names of :data:`METRICS`; parameter
    columns are read as int when every cell is a whole number written without
    a point, else as float.
    """
    path = Path(path)
    if path.suffix != ".csv":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    import csv

    with open(path, newline="", encoding="utf-8") as fh:
        raw = list(csv.DictReader(fh))
    rows = []
    for r in raw:
        row: dict[str, Any] = {}
        for name, text in r.items():
            kind = METRICS.get(name, ("int" if name == "variant" else "number",))[0]
            if text == "" and kind != "str":
                row[name] = None
            elif kind == "bool":
                row[name] = text == "true"
            elif kind == "int":
                row[name] = int(text)
            elif kind == "float":
                row[name] = float(text)
            elif kind == "str":
                row[name] = text
            else:
                row[name] = int(text) if text.lstrip("-").isdigit() else float(text)
        rows.append(row)
    return rows


def read_journal(path: str | os.PathLike) -> dict[int, dict[str, Any]]:
    """The rows of a journal, by variant; a torn last line (an interrupted write) is dropped."""
    rows: dict[int, dict[str, Any]] = {}
    path = Path(path)
    if not path.exists():
        return rows
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.endswith("\n"):
                break
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and isinstance(row.get("variant"), int):
                rows[row["variant"]] = row
    return rows


def best_variant(
    rows: Iterable[dict[str, Any]], metric: str = "load_path"
) -> dict[str, Any] | None:
    """The converged row with the smallest ``metric`` (ties: the lowest variant), or None."""
    candidates = [
        r
        for r in rows
        if r.get("converged") and r.get(metric) is not None and math.isfinite(float(r[metric]))
    ]
    if not candidates:
        return None
    return min(candidates, key=lambda r: (float(r[metric]), r["variant"]))


# ------------------------------------------------------------------ runners
def _run_sequential(plan, tasks, forms, results) -> Iterator[list[dict[str, Any]]]:
    for task in tasks:
        yield solve_task(plan, task, forms=forms, results=results)


_WORKER_PLAN: SweepPlan | None = None


def _pool_init(plan: SweepPlan) -> None:
    global _WORKER_PLAN
    _WORKER_PLAN = plan


def _pool_task(task: tuple, forms: bool, results: bool) -> list[dict[str, Any]]:
    assert _WORKER_PLAN is not None
    return solve_task(_WORKER_PLAN, task, forms=forms, results=results)


def _run_pool(
    plan, tasks, forms, results, workers: int, restarts: int = 2
) -> Iterator[list[dict[str, Any]]]:
    """Tasks on a local process pool; a pool whose worker died is restarted (``restarts`` times)
    and the tasks it had not finished are submitted again."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    # workers fork from a server that has the solver imported (spawn where fork is missing)
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["funicular.sweep", "funicular.solvers.static"])
    else:
        context = multiprocessing.get_context("spawn")
    remaining = list(tasks)
    for _ in range(restarts + 1):
        pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=context, initializer=_pool_init, initargs=(plan,)
        )
        broken = False
        try:
            futures = {pool.submit(_pool_task, task, forms, results): task for task in remaining}
            for future in as_completed(futures):
                try:
                    outputs = future.result()
                except BrokenProcessPool:
                    broken = True
                    break
                remaining.remove(futures[future])
                yield outputs
            if broken:  # keep what finished before the pool broke
                for future, task in futures.items():
                    if task in remaining and future.done() and future.exception() is None:
                        remaining.remove(task)
                        yield future.result()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        if not broken:
            return
    raise SolverError(
        f"worker processes died {restarts + 1} times; the rows finished so far are kept: "
        "run the sweep again with --resume"
    )


def _run_dask(plan, tasks, forms, results, scheduler: str, workers: int | None):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        )
        client = Client(cluster)
    elif isinstance(scheduler, str):
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise SolverError(f"could not reach the Dask scheduler at {scheduler}: {exc}") from None
    else:
        client = scheduler  # an existing distributed.Client
    try:
        token = hashlib.sha1(json.dumps(plan.spec(), sort_keys=True).encode()).hexdigest()[:10]
        shipped: Any = plan
        if len(pickle.dumps(plan)) > 1_000_000:
            # a big model goes to every worker once, not inside every task
            shipped = client.scatter(plan, broadcast=True, hash=False)
        futures = [
            client.submit(
                solve_task,
                shipped,
                task,
                forms=forms,
                results=results,
                key=f"funicular-sweep-{token}-{task[0]}-{time.monotonic_ns()}",
                pure=False,
                retries=2,
            )
            for task in tasks
        ]
        try:
            for future in as_completed(futures):
                try:
                    outputs = future.result()
                except Exception as exc:
                    raise SolverError(
                        f"a task failed on the Dask cluster ({_words(exc)}); the rows finished "
                        "so far are kept: run the sweep again with --resume"
                    ) from None
                yield outputs
        finally:
            for future in futures:
                future.cancel()
    finally:
        if client is not scheduler:
            client.close()
        if cluster is not None:
            cluster.close()


def _check_scheduler(scheduler: Any) -> None:
    """Refuse a scheduler that cannot work before anything is written."""
    if isinstance(scheduler, str) and scheduler != "local" and "://" not in scheduler:
        raise ModelError(f"--scheduler {scheduler!r}: give tcp://HOST:PORT or 'local'")
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ModelError(
            "--scheduler needs dask.distributed: pip install 'funicular[sweep]'"
        ) from None


# --------------------------------------------------------------------- sweep
@dataclass
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    directory : Path
    table : Path
        The table file written.
    rows : list of dict
        Every row of the table, sorted by variant.
    solved : int
        Variants solved in this run.
    skipped : int
        Variants kept from an earlier run (``resume``).
    seconds : float
    runner : str
    """

    directory: Path
    table: Path
    rows: list
    solved: int
    skipped: int
    seconds: float
    runner: str

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Rows whose variant could not be solved (``error`` set) or did not converge."""
        return [r for r in self.rows if r["error"] or not r["converged"]]


def _write_form(path: Path, form: dict[str, np.ndarray]) -> None:
    import io

    buffer = io.BytesIO()
    np.savez(buffer, **form)
    write_text_atomic(path, buffer.getvalue())


def _check_spec(old: dict[str, Any], new: dict[str, Any], directory: Path) -> None:
    for key in new:
        if old.get(key) != new[key]:
            raise ModelError(
                f"{directory} holds a different sweep ({key} was {old.get(key)!r}, "
                f"now {new[key]!r}); resume it with the same arguments or choose another folder"
            )


def table_format() -> str:
    """``parquet`` when pyarrow is installed, else ``csv``."""
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return "csv"
    return "parquet"


def run_sweep(
    plan: SweepPlan,
    directory: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    resume: bool = False,
    results: bool = False,
    forms: bool = True,
    fmt: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_task: Callable[[list[dict[str, Any]]], None] | None = None,
    table_interval: float = 2.0,
) -> SweepReport:
    """Solve every variant of ``plan`` and write the output folder (see the module doc).

    Parameters
    ----------
    plan : SweepPlan
    directory : path
        The output folder (created).
    workers : int, optional
        Local processes (a process pool); with ``scheduler="local"`` the number
        of LocalCluster workers. None or 1: solve in this process.
    scheduler : str or distributed.Client, optional
        ``"local"`` (start a LocalCluster), ``tcp://HOST:PORT`` (an existing
        Dask scheduler) or a connected client.
    resume : bool
        Continue the sweep in ``directory``, skipping the tasks whose rows are
        all in its journal. Without it, a folder holding a sweep is refused.
    results : bool
        Also write every variant's result file to ``results/``.
    forms : bool
        Keep every variant's form in ``forms/`` (for the gallery; default True).
    fmt : {"parquet", "csv"}, optional
        Table format (default: Parquet when pyarrow is installed).
    progress : callable(done, total), optional
        Called after every task with the variants done so far.
    on_task : callable(outputs), optional
        Called after every task's rows are in the journal.
    table_interval : float
        Rewrite the table at most this often (seconds) during the sweep; it is
        always written at the end, also when interrupted.

    Returns
    -------
    SweepReport
    """
    started = time.perf_counter()
    directory = Path(directory)
    fmt = fmt or table_format()
    if fmt not in ("parquet", "csv"):
        raise ModelError(f"table format must be 'parquet' or 'csv', got {fmt!r}")
    if fmt == "parquet" and table_format() != "parquet":
        raise ModelError(
            "a Parquet table needs pyarrow: pip install 'funicular[sweep]', or use csv"
        )
    if workers is not None and int(workers) < 1:
        raise ModelError(f"workers must be >= 1, got {workers!r}")
    if scheduler is not None:
        _check_scheduler(scheduler)
    spec = plan.spec()
    spec_path, journal_path = directory / "sweep.json", directory / "rows.jsonl"
    if spec_path.exists():
        if not resume:
            raise ModelError(
                f"{directory} already holds a sweep; pass --resume to continue it, "
                "or choose another output folder"
            )
        try:
            old = json.loads(spec_path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise ModelError(f"{spec_path}: cannot read it ({exc})") from None
        _check_spec(old, spec, directory)
    elif directory.exists() and any(directory.iterdir()):
        raise ModelError(f"{directory} exists and is not a sweep folder; choose another one")
    directory.mkdir(parents=True, exist_ok=True)
    write_json_atomic(spec_path, spec)
    done = read_journal(journal_path) if resume else {}
    done = {k: v for k, v in done.items() if 0 <= k < len(plan.variants)}
    # rewrite the journal without a torn line, so appends start on a clean line
    write_text_atomic(journal_path, "".join(_json_line(done[k]) for k in sorted(done)))
    pending = [t for t in plan.tasks if not all(v in done for v in t)]
    skipped = len(done)
    if forms:
        (directory / "forms").mkdir(exist_ok=True)
    if results:
        (directory / "results").mkdir(exist_ok=True)
    table_path = directory / f"table.{fmt}"

    if scheduler is not None:
        runner_name = "dask " + (scheduler if isinstance(scheduler, str) else "client")
        outputs_iter = _run_dask(plan, pending, forms, results, scheduler, workers)
    elif workers and int(workers) > 1 and len(pending) > 1:
        runner_name = f"{int(workers)} local processes"
        outputs_iter = _run_pool(plan, pending, forms, results, int(workers))
    else:
        runner_name = "this process"
        outputs_iter = _run_sequential(plan, pending, forms, results)

    solved = 0
    last_table = time.monotonic()
    fd = os.open(journal_path, os.O_WRONLY | os.O_APPEND)
    try:
        if progress:
            progress(len(done), len(plan.variants))
        for outputs in outputs_iter:
            for out in outputs:
                name = f"variant-{out['variant']:05d}"
                if "form" in out:
                    _write_form(directory / "forms" / f"{name}.npz", out["form"])
                if "result" in out:
                    write_json_atomic(directory / "results" / f"{name}.json", out["result"])
            os.write(fd, "".join(_json_line(out["row"]) for out in outputs).encode("utf-8"))
            os.fsync(fd)
            for out in outputs:
                done[out["variant"]] = out["row"]
            solved += len(outputs)
            if progress:
                progress(len(done), len(plan.variants))
            if on_task:
                on_task(outputs)
            if time.monotonic() - last_table >= table_interval:
                write_table(table_path, done.values(), spec)
                last_table = time.monotonic()
    finally:
        os.close(fd)
        close = getattr(outputs_iter, "close", None)
        if close:
            close()
        # the journal is the record: the table holds exactly its rows, even when interrupted
        done = read_journal(journal_path)
        write_table(table_path, done.values(), spec)
    rows = [done[k] for k in sorted(done)]
    return SweepReport(
        directory=directory,
        table=table_path,
        rows=rows,
        solved=solved,
        skipped=skipped,
        seconds=time.perf_counter() - started,
        runner=runner_name,
    )


def _json_line(row: dict[str, Any]) -> str:
    return json.dumps(row, allow_nan=True, separators=(",", ":")) + "\n"
