"""``funicular run NAME|MODEL.json [-o DIR]``: solve, report, write results and figures.

Writes into DIR (default ``NAME-run``): ``result.json`` (the hanging form),
``standing.json`` (the inverted form: same loads, every force negated, its
model in equilibrium there), ``form.png`` / ``form.svg`` (both forms coloured
by axial force) and, where they apply, ``catenary``, ``three-bar``, ``shell``
(height contours of the standing form), ``snapshots`` (the fall from the
drawn position, when the time integrator is installed) and, with
``--plot-convergence``, ``convergence``. For a built-in example, builder
parameters follow the name: ``funicular run grid-25 --stiffness 100``.

Exit codes as ``funicular solve``: 0 converged, 1 not converged (everything
still written, marked ``"converged": false``), 2 bad input (nothing written).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import (
    load_scale,
    particles_reactions,
    particles_residuals,
    springs_forces,
    springs_lengths,
    standing_model,
)
from ..errors import ModelError
from ..examples import EXAMPLES, build
from ..io.outputs import Outputs
from ..io.result import write_result
from ..model import Model
from ..solvers.static import solve
from ._common import (
    add_datum_option,
    add_overwrite_option,
    add_solver_options,
    load_target,
    option_message,
    output_folder,
    solve_and_report,
)
from .example import example_help, parse_params, wants_help

NAME = "run"
HELP = "solve a model or example; print the report; write result, standing form and figures"
ORDER = 11


def _add_options(p: argparse.ArgumentParser) -> None:
    """The options of ``run`` itself (they may also follow an example's parameters)."""
    p.add_argument(
        "-o", "--output", type=output_folder, help="directory to write into (default: NAME-run)"
    )
    add_solver_options(p)
    p.add_argument(
        "--plot-convergence", action="store_true", help="also plot residual against iteration"
    )
    p.add_argument("--no-figures", action="store_true", help="write the result files only")
    add_datum_option(p)
    p.add_argument(
        "--export",
        help="comma-separated export formats written beside the results for both forms "
        "(dxf, 3dm, obj, gltf, glb, csv, compas, opensees)",
    )
    add_overwrite_option(p)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", help="model / result file (JSON) or the name of a built-in example")
    p.add_argument(
        "params",
        nargs=argparse.REMAINDER,
        metavar="--param value",
        help="builder parameters of an example (e.g. --stiffness 100), and the options below",
    )
    _add_options(p)


def _take_options(args: argparse.Namespace) -> list[str]:
    """Parse this command's options out of the trailing tokens into ``args``; the rest."""
    parser = argparse.ArgumentParser(
        prog="funicular run", add_help=False, allow_abbrev=False, exit_on_error=False
    )
    _add_options(parser)
    try:
        _, rest = parser.parse_known_args(list(args.params), namespace=args)
    except argparse.ArgumentError as exc:
        raise ModelError(option_message(exc)) from None
    return rest


def _load(args: argparse.Namespace, tokens: list[str]) -> tuple[Model, str]:
    target = args.target
    if target in EXAMPLES and not Path(target).is_file():
        return build(target, **parse_params(target, tokens)), target
    if tokens:
        raise ModelError(
            f"parameters {' '.join(tokens)!r} apply to built-in examples only, "
            f"not to the file {target!r}"
        )
    model, _ = load_target(target)
    return model, Path(target).stem


def standing_result(model: Model, result: Any, datum: float | None = None) -> tuple[Model, Any]:
    """The standing model and its result-like record (the hanging result, inverted about
    ``datum``: by default the highest support's level)."""
    up = standing_model(model, result.positions, datum=datum)
    x = up.positions
    residuals = particles_residuals(up, x)
    lengths = springs_lengths(up, x)
    forces = springs_forces(up, x)
    k = up.springs_k
    energy = 0.5 * float(np.sum(k * (lengths - up.springs_rest_lengths) ** 2))
    energy -= float(np.sum(np.where(up.fixed, 0.0, up.external_forces * x)))
    residual = float(np.abs(residuals).max(initial=0.0))
    from dataclasses import replace

    from ..results import FormState

    state = FormState(x, forces, lengths, particles_reactions(up, x), residuals)
    report = replace(
        result.report,
        residual=residual,
        relative_residual=residual / load_scale(up),
        stable=False,
        stability=(
            "not checked: the standing form is the hanging one inverted (forces negated); "
            "its compression members may buckle"
        ),
        energy=energy,
    )
    return up, replace(result, state=state, report=report)


def _companion_three_bar(model: Model) -> tuple[str, Model]:
    """The other variant of a three-bar model: with self-stress if it has none, else without."""
    groups = [str(g) for g in model.springs_groups]
    cd = groups.index("CD")
    ends = model.springs_ends[cd]
    geometric = float(np.linalg.norm(model.positions[ends[1]] - model.positions[ends[0]]))
    extra = float(model.springs_rest_lengths[cd]) - geometric
    rest = model.springs_rest_lengths.copy()
    if abs(extra) > 1e-12 * geometric:
        rest[cd] = geometric
        other = model.replace(springs_rest_lengths=rest)
        return "no self-stress (CD at its drawn length)", other
    # a misfit whose self-stress is of the order of the load
    load = float(np.linalg.norm(model.external_forces.sum(axis=0))) or 1.0
    k = float(model.springs_k[cd])
    delta = 3.0 * load / k
    rest[cd] = geometric + delta
    other = model.replace(springs_rest_lengths=rest)
    return f"CD {delta:.3g} {model.units.get('length', '')} too long (self-stress)", other


def _catenary_figures(model: Model, result: Any, out: Path) -> list[Path]:
    """The hanging chain against the catenary, and the difference printed mass by mass."""
    from ..plots import figures

    study = figures.catenary_study()
    written = figures.save(
        figures.catenary_figure(model, result.positions, study), out / "catenary"
    )
    c = figures.catenary_comparison(model, result.positions)
    print("difference from the inextensible catenary, % of sag (total = lumping + stretch):")
    for i, (t, d, e) in enumerate(
        zip(c["total"], c["discretisation"], c["extension"], strict=True)
    ):
        print(f"  mass {i + 1}: {t:+.5f} = {d:+.5f} {e:+.5f}")
    return written


def _three_bar_figures(model: Model, result: Any, out: Path, args) -> list[Path]:
    """The three bars as given and with / without self-stress, and their force polygons."""
    from ..plots import figures, statics

    label, other = _companion_three_bar(model)
    other_result = solve(other, tolerance=args.tolerance, max_iterations=args.max_iterations)
    variants = [("as given", model, result), (label, other, other_result)]
    written = figures.save(figures.three_bar_figure(variants), out / "three-bar")
    for name, m, r in variants:
        forces = figures.three_bar_forces(m, r.forces)
        print(f"bar forces, {name}: " + ", ".join(f"{k} {v:+.5g}" for k, v in forces.items()))
    fig = statics.force_polygon_figure(
        model,
        result.positions,
        overlays=[(other, other_result.positions)],
        title=f"{model.name}: force polygon, dashed / primed: {label}",
    )
    return written + figures.save(fig, out / "force-polygon")


def _figures(model: Model, result: Any, kind: str, out: Path, args) -> list[Path]:
    """Every figure that applies to this model, written into ``out``."""
    from ..plots import figures

    written = figures.save(figures.form_figure(model, result, title=model.name), out / "form")
    if args.plot_convergence:
        fig = figures.convergence_figure(result, tolerance=args.tolerance, title=model.name)
        written += figures.save(fig, out / "convergence")
    if kind == "catenary-7":
        written += _catenary_figures(model, result, out)
    if kind == "three-bar" and "CD" in [str(g) for g in model.springs_groups]:
        written += _three_bar_figures(model, result, out, args)
    if model.faces:
        fig = figures.height_contour_figure(model, result.positions, title=model.name)
        written += figures.save(fig, out / "shell")
    if kind == "chain-40":
        written += _snapshots(model, result, out)
    return written


def _snapshots(model: Model, result: Any, out: Path) -> list[Path]:
    from ..plots import figures

    try:
        from ..solvers.dynamics import StopRules, simulate
    except ImportError:
        return []
    times, drag = [0.5, 2.0, 3.0], 1.0
    sim = simulate(model, record_times=times, drag=drag, stop=StopRules(max_time=max(times)))
    if sim.frames is None or len(sim.frames.times) != len(times):
        return []
    fig = figures.snapshots_figure(
        model,
        list(sim.frames.times),
        list(sim.frames.positions),
        equilibrium=result.positions,
        title=f"{model.name}: released from a straight line (implicit Euler, drag {drag:g})",
    )
    return figures.save(fig, out / "snapshots")


def _export_formats(value: str | None) -> list[str]:
    """The formats of ``--export a,b`` (checked before anything is solved or written)."""
    if not value:
        return []
    from ..io.exporters import format_for

    return [format_for(name.strip()).name for name in value.split(",") if name.strip()]


def planned_files(model: Model, kind: str, args, exports: list[str]) -> dict[str, str]:
    """Every file :func:`_write` may write into the folder, and its kind (before solving)."""
    from ..io.exporters import FORMATS

    files = {"result.json": "result", "standing.json": "result"}
    for stem in ("result", "standing"):
        for name in exports:
            suffix = FORMATS[name].suffix
            files[f"{stem}-compas.json" if name == "compas" else f"{stem}{suffix}"] = name
            if name == "csv":
                files[f"{stem}-particles.csv"] = name
    if not args.no_figures:
        bases = ["form", "convergence", "shell"]
        bases += {"catenary-7": ["catenary"], "three-bar": ["three-bar", "force-polygon"]}.get(
            kind, []
        )
        bases += ["snapshots"] if kind == "chain-40" else []
        files.update((f"{base}.{ext}", "figure") for base in bases for ext in ("png", "svg"))
    return files


def _write(out: Path, model: Model, result: Any, kind: str, args, exports: list[str]) -> list:
    """Write the results, the standing form, the exports and the figures into ``out``."""
    write_result(out / "result.json", model, result)
    up, record = standing_result(model, result, getattr(args, "datum", None))
    write_result(out / "standing.json", up, record, hanging_converged=bool(result.converged))
    written = [out / "result.json", out / "standing.json"]
    if exports:
        from ..io.exporters import export_beside

        written += export_beside(out / "result.json", exports, model, result.positions)
        written += export_beside(out / "standing.json", exports, up, record.positions)
    if not args.no_figures:
        written += _figures(model, result, kind, out, args)
    return written


def run(args: argparse.Namespace) -> int:
    tokens = _take_options(args)
    if wants_help(tokens):
        if args.target in EXAMPLES:
            print(example_help(args.target))
        print("run's own options: funicular run --help")
        return 0
    exports = _export_formats(args.export)
    model, stem = _load(args, tokens)
    kind = model.name if model.name in EXAMPLES else ""
    outputs = Outputs(overwrite=args.overwrite)
    outputs.input(args.target)
    files = planned_files(model, kind, args, exports)
    out = outputs.folder(args.output or f"{stem}-run", "-o", files=files)
    model, result = solve_and_report(model, args)
    with outputs.writing() as staged:
        written = _write(staged(out), model, result, kind, args, exports)
    print(f"wrote {len(written)} files into {out}: " + ", ".join(p.name for p in written))
    return 0 if result.converged else 1
