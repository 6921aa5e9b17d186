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

from .metrics import METRICS, variant_metrics
from .parameters import MAX_VARIANTS, MODEL_PARAMETERS, Parameter, parse_setting, parse_vary
from .plan import MAX_PARTICLES, MAX_SPRINGS, SweepPlan, plan_sweep, variant_model
from .run import SweepReport, run_sweep
from .runners import solve_task
from .table import best_variant, read_journal, read_spec, read_table, table_format, write_table

__all__ = [
    "MAX_PARTICLES",
    "MAX_SPRINGS",
    "MAX_VARIANTS",
    "METRICS",
    "MODEL_PARAMETERS",
    "Parameter",
    "SweepPlan",
    "SweepReport",
    "best_variant",
    "parse_setting",
    "parse_vary",
    "plan_sweep",
    "read_journal",
    "read_spec",
    "read_table",
    "run_sweep",
    "solve_task",
    "table_format",
    "variant_metrics",
    "variant_model",
    "write_table",
]
