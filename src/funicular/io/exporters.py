"""One small exporter interface over every export format.

:func:`prepare` gathers what every format writes (positions, forces, states,
reactions, rest lengths, stiffness) into an :class:`ExportData`; each format
module provides one ``write(path, data)``; :data:`FORMATS` names them and
:func:`export` runs one. Every writer goes through a temporary file in the
target folder and a rename (:func:`atomic_paths`), so an error never leaves
half a file.

Forces are the model's own (:func:`funicular.analysis.springs_forces`), +
tension. ``standing=True`` exports the inverted form: positions mirrored about
the highest support's level (:func:`funicular.analysis.standing_positions`), every force
negated (tension becomes compression), cables become struts and struts cables.

Examples
--------
>>> import tempfile, pathlib
>>> from funicular import solve
>>> from funicular.examples import chain
>>> from funicular.io.exporters import export
>>> model = chain(4)
>>> result = solve(model)
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> [p.name for p in export("obj", folder / "chain.obj", model, result.positions)]
['chain.obj']
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..analysis import springs_forces, springs_states, standing_loads, standing_positions
from ..assembly import particles_spring_forces, springs_vectors
from ..elements import Polyline, element_sets, general_sets, polylines
from ..elements.rigid import constraint_sets, link_forces
from ..errors import ModelError
from ..model import BEHAVIORS, COMPRESSION_ONLY, TENSION_ONLY, Model, check_positions
from .atomic import atomic_paths

__all__ = [
    "ExportData",
    "Format",
    "FORMATS",
    "prepare",
    "export",
    "buckled",
    "atomic_paths",
    "require",
    "refuse_polylines",
    "polyline_layer",
    "provenance",
    "spring_law",
]


class ExportData(NamedTuple):
    """Everything an exporter writes, as flat arrays in the model's order.

    ``positions (n, 3)``, ``supports (n,) bool`` (restrained on any axis),
    ``fixed (n, 3) bool``, ``masses (n,)``, ``loads (n, 3)`` (weight plus point
    loads), ``reactions (n, 3)``, ``ends (m, 2)``, ``forces (m,)`` (+ tension),
    ``lengths (m,)``, ``rest_lengths (m,)`` (those that give ``forces`` at
    ``lengths``), ``stiffness (m,)`` (effective k), ``EA (m,)`` (NaN where k
    was given), ``behaviors (m,)`` names, ``states (m,)`` names, ``groups (m,)``,
    ``faces``, ``units``, ``name``, ``standing`` and ``utilisation (m,)``: the
    buckling utilisation N / N_Euler of the standing form's compression members
    (:mod:`funicular.statics.buckling`), NaN where not checked; members over 1 are
    flagged (a ``buckling`` layer in DXF and 3dm, a column in CSV, an attribute
    in COMPAS JSON, purple in glTF); ``force_density (m,)``: q of the
    force-density springs (NaN for the others; their ``rest_lengths`` are 0 and
    ``stiffness`` is q), written instead of rest length and stiffness where the
    format carries spring attributes (DXF, 3dm, COMPAS JSON); ``element_sets``: the
    exported form's element sets stored in the spring table (their laws as written, the
    standing form's included) and ``owner (m, 2)``: each spring's set and row in it,
    what :func:`spring_law` asks; ``polylines``: the elements outside the spring table
    (rods, hinges, kinds of one's own: :func:`funicular.elements.element_polylines`), each
    written as a polyline with its kind, force and attributes where the format draws
    (DXF, 3dm, glTF, OBJ, COMPAS JSON); the formats that cannot carry them (CSV, OpenSees)
    refuse such a model by name.
    """

    def is_force_density(self, s: int) -> bool:
        """Whether spring ``s`` is given by a force density."""
        return self.force_density is not None and not np.isnan(self.force_density[s])

    model: Model
    positions: np.ndarray
    supports: np.ndarray
    fixed: np.ndarray
    masses: np.ndarray
    loads: np.ndarray
    reactions: np.ndarray
    ends: np.ndarray
    forces: np.ndarray
    lengths: np.ndarray
    rest_lengths: np.ndarray
    stiffness: np.ndarray
    EA: np.ndarray
    behaviors: np.ndarray
    states: np.ndarray
    groups: np.ndarray
    faces: list[tuple[int, ...]]
    units: dict[str, str]
    name: str
    standing: bool
    utilisation: np.ndarray | None = None
    force_density: np.ndarray | None = None
    element_sets: tuple = ()
    owner: np.ndarray | None = None
    polylines: tuple[Polyline, ...] = ()

    @property
    def span(self) -> float:
        """The largest extent of the positions' bounding box (1 for a single point)."""
        if len(self.positions) == 0:
            return 1.0
        extent = float(np.max(np.ptp(self.positions, axis=0)))
        return extent if extent > 0 else 1.0


def prepare(
    model: Model,
    positions: np.ndarray | None = None,
    *,
    standing: bool = False,
    forces: np.ndarray | None = None,
    utilisation: np.ndarray | None = None,
    datum: float | None = None,
) -> ExportData:
    """Gather the export data of ``model`` at ``positions`` (default: its drawn positions).

    Parameters
    ----------
    model : Model
    positions : (n, 3) float, optional
        The form to export, usually a result's positions.
    standing : bool
        Export the inverted (standing) form with negated forces.
    forces : (m,) float, optional
        Forces of the hanging form at ``positions`` (default: computed from the model).
    utilisation : (m,) float, optional
        Buckling utilisation per spring (NaN where not checked), e.g.
        ``funicular.statics.buckling.buckling(...).utilisation``.
    datum : float, optional
        The standing form's ground height (default: the highest support's, which
        keeps the supports on it where they are).

    Returns
    -------
    ExportData
    """
    x = np.array(model.positions if positions is None else positions, dtype=float)
    if x.shape != (model.n_particles, 3):
        raise ModelError(
            f"positions must have shape ({model.n_particles}, 3) for this model, got {x.shape}"
        )
    if not np.isfinite(x).all():
        raise ModelError("positions to export must be finite numbers")
    x = check_positions(model, x, "positions to export")
    if forces is None:
        f = springs_forces(model, x)
    else:
        f = np.array(forces, dtype=float)
        if f.shape != (model.n_springs,):
            raise ModelError(f"forces must have shape ({model.n_springs},), got {f.shape}")
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where an element degenerates
        lines, beyond = _beyond_the_table(model, x)
    behaviors = np.array(model.springs_behavior, dtype=np.int8)
    k = np.asarray(model.springs_k, float)
    ea = np.array(model.springs_EA, dtype=float)
    if standing:
        x = standing_positions(model, x, datum=datum)
        f = -f
        swapped = behaviors.copy()
        swapped[behaviors == TENSION_ONLY] = COMPRESSION_ONLY
        swapped[behaviors == COMPRESSION_ONLY] = TENSION_ONLY
        behaviors = swapped
        # mirrored in z with every force negated: (gx, gy, gz) becomes (-gx, -gy, gz)
        beyond = beyond * np.array([-1.0, -1.0, 1.0])
        lines = [line._replace(force=-line.force) for line in lines]
    d, lengths = springs_vectors(x, model.springs_ends)
    rest = np.array(model.springs_rest_lengths, dtype=float)
    if standing:
        rest = 2.0 * lengths - rest  # k (l - L0') = -k (l - L0)
    internal = particles_spring_forces(model.n_particles, model.springs_ends, d, lengths, f)
    internal = internal + beyond
    loads = model.external_forces
    if standing:  # horizontal loads reverse with the inversion (analysis.standing_loads)
        gravity, point = standing_loads(model)
        loads = model.masses[:, None] * gravity[None, :] + point
    reactions = np.where(model.fixed, -(internal + loads), 0.0)
    names = np.array([BEHAVIORS[int(b)] for b in behaviors], dtype=object)
    # the standing form's force-density springs carry -q l: their q changes sign
    q = np.array(model.springs_force_density, dtype=float) * (-1 if standing else 1)
    stiffness = np.where(np.isnan(ea), k, np.nan)  # a spring writes its k or its EA
    columns = {"rest_length": rest, "stiffness": stiffness, "EA": ea, "force_density": q}
    sets, owner = _laws(model, columns)
    return ExportData(
        model=model,
        positions=x,
        supports=model.fixed.any(axis=1),
        fixed=model.fixed.copy(),
        masses=model.masses.copy(),
        loads=loads,
        reactions=reactions,
        ends=model.springs_ends.copy(),
        forces=f,
        lengths=lengths,
        rest_lengths=rest,
        stiffness=k,
        EA=ea,
        behaviors=names,
        states=springs_states(model, x, f),
        groups=np.array(model.springs_groups, dtype=object),
        faces=list(model.faces),
        units=dict(model.units),
        name=model.name,
        standing=bool(standing),
        utilisation=_utilisation(utilisation, model.n_springs),
        force_density=q,
        element_sets=sets,
        owner=owner,
        polylines=tuple(lines),
    )


def _beyond_the_table(model: Model, x: np.ndarray) -> tuple[list[Polyline], np.ndarray]:
    """The polylines of the sets outside the spring table at ``x`` and the forces (n, 3)
    they exert; a rigid link's force is the multiplier that balances the form
    (:func:`funicular.elements.rigid.link_forces`), pulling its ends together by N."""
    lines: list[Polyline] = []
    beyond = np.zeros((model.n_particles, 3))
    others = general_sets(element_sets(model))
    held = link_forces(model, x) if constraint_sets(others) else np.zeros(0)
    at = 0
    for s in others:
        drawn = polylines(s, x)
        if getattr(s, "constraint", False):
            n = held[at : at + len(s)]
            at += len(s)
            drawn = [line._replace(force=float(n[line.element])) for line in drawn]
            d, length = s.vectors(x)
            pull = (n / length)[:, None] * d
            np.add.at(beyond, s.particles[:, 0], pull)
            np.add.at(beyond, s.particles[:, 1], -pull)
        else:
            beyond += s.forces(x)
        lines += drawn
    return lines, beyond


def _laws(model: Model, columns: dict[str, np.ndarray]) -> tuple[tuple, np.ndarray]:
    """The model's element sets in its spring table, with their laws read from
    ``columns`` (the exported values), and each spring's (set, row) in them."""
    sets, owner = [], np.zeros((model.n_springs, 2), np.int64)
    for elements in element_sets(model):
        if elements.index is None:
            continue
        owner[elements.index, 0] = len(sets)
        owner[elements.index, 1] = np.arange(len(elements))
        law = {name: columns[name][elements.index] for name in elements.law}
        sets.append(type(elements)(elements.springs, elements.index, law))
    return tuple(sets), owner


def _utilisation(values: np.ndarray | None, m: int) -> np.ndarray:
    if values is None:
        return np.full(m, np.nan)
    u = np.array(values, dtype=float)
    if u.shape != (m,):
        raise ModelError(f"utilisation must have shape ({m},), got {u.shape}")
    return u


def buckled(data: ExportData) -> np.ndarray:
    """(m,) bool: springs whose buckling utilisation is over 1."""
    u = data.utilisation if data.utilisation is not None else np.full(len(data.ends), np.nan)
    return np.nan_to_num(u, nan=0.0) > 1.0


def spring_law(data: ExportData, s: int) -> list[tuple[str, float]]:
    """What defines spring ``s``, as (attribute, value) pairs a reader gives back: the
    attributes its element set declares (a spring: ``rest_length`` and one of
    ``stiffness`` and ``EA``; a force-density member: ``force_density``)."""
    elements, row = data.owner[s]
    return data.element_sets[elements].attributes(int(row))


def provenance(data: ExportData) -> str:
    """One line saying what the file holds and where it came from."""
    from .. import __version__

    form = "standing (inverted) form" if data.standing else "hanging form"
    label = f"model {data.name!r}" if data.name else "unnamed model"
    return (
        f"funicular {__version__}: {label}, {form}, {len(data.positions)} particles, "
        f"{len(data.ends)} springs; forces + tension"
    )


def unit(data: ExportData, quantity: str) -> str:
    """The unit the model records for ``quantity`` (``length``, ``force``, ``mass``), or ''."""
    return str(data.units.get(quantity, ""))


def refuse_polylines(data: ExportData, fmt: str, writes: tuple[str, ...] = ()) -> None:
    """Refuse, naming the kind, to write a model whose elements outside the spring table
    ``fmt`` cannot carry (a table of springs, a truss script); ``writes``: the kinds it
    does carry.

    Raises
    ------
    ModelError
        ``data`` holds such elements.
    """
    refused = [line for line in data.polylines if line.kind not in writes]
    if refused:
        kinds = sorted({line.kind for line in refused})
        carried = "springs" + "".join(f" and {k} elements" for k in writes)
        raise ModelError(
            f"{fmt} export writes {carried} only and cannot carry the model's "
            f"{len(refused)} {', '.join(repr(k) for k in kinds)} element(s): "
            "export DXF, 3dm, glTF, OBJ or COMPAS JSON instead"
        )


def polyline_layer(kind: str) -> str:
    """The layer (or group) a drawing puts the elements of ``kind`` on: the kind's name
    with anything but letters, digits, ``_`` and ``-`` replaced by ``_``."""
    return "".join(c if c.isascii() and (c.isalnum() or c in "_-") else "_" for c in kind)


def require(module: str, fmt: str, extra: str) -> Any:
    """Import the optional library ``module`` or raise a :class:`ModelError` naming the extra."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ModelError(
            f"the {fmt} format needs the '{module.split('.')[0]}' library "
            f"(pip install 'funicular[{extra}]'): {exc}"
        ) from None


class Format(NamedTuple):
    """An export format: its name, file suffix, what it holds and its writer.

    ``write(path, data)`` writes one file (or, for CSV, a pair) and returns the
    paths written. ``extra`` is the optional-dependency group it needs, or ''.
    """

    name: str
    suffix: str
    description: str
    write: Callable[[Path, ExportData], list[Path]]
    extra: str


def _lazy(module: str, function: str = "write") -> Callable[[Path, ExportData], list[Path]]:
    def write(path: Path, data: ExportData) -> list[Path]:
        import importlib

        return getattr(importlib.import_module(f"{__package__}.{module}"), function)(path, data)

    write.__name__ = f"{module}_{function}"
    return write


FORMATS: dict[str, Format] = {
    "dxf": Format(
        "dxf", ".dxf", "AutoCAD DXF: LINEs on tension/compression/slack layers", _lazy("dxf"), "cad"
    ),
    "3dm": Format(
        "3dm",
        ".3dm",
        "Rhino 3dm: lines with force user strings, support points",
        _lazy("rhino"),
        "cad",
    ),
    "obj": Format("obj", ".obj", "Wavefront OBJ: v, l (and f) records", _lazy("obj"), ""),
    "gltf": Format(
        "gltf",
        ".gltf",
        "glTF 2.0 (JSON, embedded buffer): force-coloured lines",
        _lazy("gltf", "write_gltf"),
        "gltf",
    ),
    "glb": Format(
        "glb", ".glb", "binary glTF 2.0: force-coloured lines", _lazy("gltf", "write_glb"), "gltf"
    ),
    "csv": Format(
        "csv",
        ".csv",
        "CSV tables: springs, and particles with reactions (a second file)",
        _lazy("tables"),
        "",
    ),
    "compas": Format(
        "compas", ".json", "COMPAS Graph (or Mesh for faced nets) JSON", _lazy("compas_json"), ""
    ),
    "opensees": Format(
        "opensees",
        ".py",
        "runnable openseespy script (corotational trusses)",
        _lazy("opensees"),
        "",
    ),
}


def format_for(name: str | None, path: str | os.PathLike | None = None) -> Format:
    """The :class:`Format` called ``name``, or the one whose suffix ``path`` has.

    Given both, they must agree: a path whose suffix is another format's (``x.glb``
    for ``gltf``, ``x.dxf`` for ``obj``) is an error naming both, so that no file's
    content contradicts its name. A suffix no format uses (or none) is the user's
    choice and kept.
    """
    by_suffix = None
    if path is not None:
        suffix = Path(path).suffix.lower()
        by_suffix = next((f for f in FORMATS.values() if f.suffix == suffix), None)
    if name:
        key = name.lower().lstrip(".")
        aliases = {"rhino": "3dm", "json": "compas", "py": "opensees", "openseespy": "opensees"}
        key = aliases.get(key, key)
        if key not in FORMATS:
            raise ModelError(
                f"unknown export format {name!r}; the formats are: " + ", ".join(FORMATS)
            )
        chosen = FORMATS[key]
        if by_suffix is not None and by_suffix.suffix != chosen.suffix:
            raise ModelError(
                f"the format {chosen.name!r} writes {chosen.suffix} files, but "
                f"{str(path)!r} has the suffix of the format {by_suffix.name!r}: "
                f"name the file {Path(path).stem}{chosen.suffix} or choose {by_suffix.name!r}"
            )
        return chosen
    if path is not None:
        if by_suffix is not None:
            return by_suffix
        raise ModelError(
            f"cannot tell the export format from {str(path)!r}; give fmt ("
            + ", ".join(FORMATS)
            + ")"
        )
    raise ModelError("give an export format")


def export(
    fmt: str,
    path: str | os.PathLike,
    model: Model,
    positions: np.ndarray | None = None,
    *,
    standing: bool = False,
    forces: np.ndarray | None = None,
    utilisation: np.ndarray | None = None,
    datum: float | None = None,
) -> list[Path]:
    """Export ``model`` at ``positions`` to ``path`` in format ``fmt``; return the paths written.

    Parameters
    ----------
    fmt : str
        A key of :data:`FORMATS` (``dxf``, ``3dm``, ``obj``, ``gltf``, ``glb``,
        ``csv``, ``compas``, ``opensees``).
    path : path-like
        The file to write (CSV also writes ``<stem>-particles.csv`` beside it).
    model : Model
    positions : (n, 3) float, optional
        The form to export (default: the model's drawn positions).
    standing : bool
        Export the inverted (standing) form.
    forces : (m,) float, optional
        The hanging form's forces at ``positions`` (default: computed).
    utilisation : (m,) float, optional
        Buckling utilisation per spring, flagged where over 1 (see :class:`ExportData`).
    datum : float, optional
        The standing form's ground height (default: the highest support's).
    """
    chosen = format_for(fmt, path)
    data = prepare(
        model, positions, standing=standing, forces=forces, utilisation=utilisation, datum=datum
    )
    return chosen.write(Path(path), data)


def export_beside(
    result_path: str | os.PathLike,
    formats: Sequence[str],
    model: Model,
    positions: np.ndarray,
    *,
    standing: bool = False,
) -> list[Path]:
    """Export to every format in ``formats`` next to ``result_path`` (same stem, format suffix)."""
    base = Path(result_path)
    chosen = [format_for(f) for f in formats]
    data = prepare(model, positions, standing=standing)
    written: list[Path] = []
    for fmt in chosen:
        stem = base.with_suffix("")
        target = stem.with_name(stem.name + ("-standing" if standing else "") + fmt.suffix)
        if fmt.name == "compas" and target == base:
            target = stem.with_name(stem.name + "-compas.json")
        written += fmt.write(target, data)
    return written
