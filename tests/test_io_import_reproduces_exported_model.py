"""Import(export(x)) reproduces the model (OBJ, DXF, COMPAS JSON); the import options hold."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from funicular import Model, solve
from funicular.cli import main
from funicular.examples import build, chain
from funicular.io.exporters import export
from funicular.io.importers import Drawing, import_model, model_from_drawing
from funicular.io.model_file import read_model

pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")


def _match(original: Model, imported: Model) -> np.ndarray:
    """Index of each original particle in the imported model (by position); asserts a bijection."""
    dist, where = cKDTree(imported.positions).query(original.positions)
    assert dist.max() <= 1e-9
    assert len(set(where.tolist())) == original.n_particles == imported.n_particles
    return where


def _assert_same_model(original: Model, imported: Model, *, masses=True, springs_values=True):
    where = _match(original, imported)
    np.testing.assert_array_equal(imported.fixed[where], original.fixed)
    if masses:
        np.testing.assert_allclose(imported.masses[where], original.masses, rtol=1e-12)
    mapped = where[original.springs_ends]
    key = {tuple(sorted(e)): s for s, e in enumerate(imported.springs_ends.tolist())}
    order = np.array([key[tuple(sorted(e))] for e in mapped.tolist()])
    assert imported.n_springs == original.n_springs
    if springs_values:
        np.testing.assert_allclose(
            imported.springs_rest_lengths[order], original.springs_rest_lengths, rtol=1e-12
        )
        np.testing.assert_allclose(imported.springs_k[order], original.springs_k, rtol=1e-12)
        np.testing.assert_array_equal(imported.springs_behavior[order], original.springs_behavior)
    got_faces = {frozenset(where[list(f)].tolist()) for f in original.faces}
    assert got_faces == {frozenset(f) for f in imported.faces}


ROUND_TRIPS = [
    (fmt, suffix, name)
    for fmt, suffix in [("dxf", "dxf"), ("compas", "json"), ("obj", "obj")]
    for name in ["grid-25", "cathedral", "three-bar", "gridshell"]
    # three-bar has a per-axis support, which an OBJ file cannot say
    if not (fmt == "obj" and name == "three-bar")
]


@pytest.mark.parametrize("fmt, suffix, name", ROUND_TRIPS)
def test_drawn_model_round_trips(fmt, suffix, name, tmp_path):
    original = build(name)
    path = tmp_path / f"model.{suffix}"
    export(fmt, path, original)
    if fmt == "obj":  # geometry only: masses and stiffness come from the options
        uniform_k = np.unique(original.springs_k)
        uniform_m = np.unique(original.masses[~original.fixed.any(axis=1)])
        assert len(uniform_k) == 1 and len(uniform_m) == 1
        imported = import_model(path, mass=float(uniform_m[0]), stiffness=float(uniform_k[0]))
        drawn = np.linalg.norm(np.diff(original.positions[original.springs_ends], axis=1), axis=2)
        _assert_same_model(
            original,
            imported,
            masses=(original.masses == uniform_m[0]).all(),
            # rest lengths other than the drawn ones are not in an OBJ file
            springs_values=np.allclose(drawn.ravel(), original.springs_rest_lengths, rtol=1e-12),
        )
    else:
        imported = import_model(path)
        _assert_same_model(original, imported, masses=(fmt == "compas"))


@pytest.mark.parametrize("fmt, suffix", [("dxf", "dxf"), ("compas", "json")])
def test_found_form_round_trips_with_its_rest_lengths(fmt, suffix, tmp_path):
    original = build("gridshell")
    x = solve(original).positions
    export(fmt, tmp_path / f"form.{suffix}", original, x)
    imported = import_model(tmp_path / f"form.{suffix}")
    found = original.replace(positions=x)
    _assert_same_model(found, imported, masses=(fmt == "compas"))
    # the imported model is already in equilibrium at its positions
    again = solve(imported)
    assert again.converged and again.iterations <= 2


def test_obj_keeps_the_particle_order_and_exact_coordinates(tmp_path):
    model = chain(7, rest_length=1.3)
    x = solve(model).positions
    export("obj", tmp_path / "c.obj", model, x)
    imported = import_model(tmp_path / "c.obj", supports="layer", stiffness=1e4)
    np.testing.assert_array_equal(imported.positions, x)
    np.testing.assert_array_equal(imported.springs_ends, model.springs_ends)


def test_supports_lowest_and_boundary(tmp_path):
    model = build("grid-25")
    export("obj", tmp_path / "g.obj", model)  # flat: every particle is lowest
    lowest = import_model(tmp_path / "g.obj", supports="lowest")
    assert lowest.fixed.all()
    boundary = import_model(tmp_path / "g.obj", supports="boundary")
    on_edge = (model.positions[:, :2] == 0).any(axis=1) | (model.positions[:, :2] == 25).any(axis=1)
    np.testing.assert_array_equal(boundary.fixed.all(axis=1), on_edge)
    c = chain(5)
    heights = np.array([0, -1, -2, -1.5, -1, 0.5])
    c = c.replace(fixed=None, positions=np.column_stack([c.positions[:, :2], heights]))
    export("obj", tmp_path / "c.obj", c)
    ends = import_model(tmp_path / "c.obj", supports="boundary")
    assert np.flatnonzero(ends.fixed.all(axis=1)).tolist() == [0, 5]
    low = import_model(tmp_path / "c.obj", supports="lowest")
    assert np.flatnonzero(low.fixed.all(axis=1)).tolist() == [2]


def test_masses_from_line_weight_and_surface_weight():
    # a unit square of two triangles plus one tail line of length 2
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [3, 0, 0.0]])
    d = Drawing(vertices=v, lines=[(0, 1), (1, 2), (2, 3), (3, 0), (1, 4)], faces=[(0, 1, 2, 3)])
    m = model_from_drawing(d, supports="none", line_weight=0.5, surface_weight=4.0, EA=10.0)
    # line: half of 0.5 × length to each end; surface: 4 × 1 / 4 corners
    np.testing.assert_allclose(m.masses, [0.5 + 1, 0.5 + 0.5 + 1, 0.5 + 1, 0.5 + 1, 0.5])
    np.testing.assert_allclose(m.springs_k, 10.0 / np.array([1, 1, 1, 1, 2.0]))
    assert m.faces == [(0, 1, 2, 3)]


def test_faces_only_drawing_makes_springs_of_face_edges():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0.0]])
    m = model_from_drawing(
        Drawing(vertices=v, faces=[(0, 1, 2, 3), (1, 4, 5, 2)]), supports="boundary"
    )
    assert m.n_springs == 7  # the shared edge once
    assert m.fixed.all()


@settings(max_examples=25, deadline=None)
@given(
    jitter=st.floats(0, 0.4),
    tolerance=st.floats(1e-6, 1e-3),
    n=st.integers(2, 6),
)
def test_merge_tolerance_joins_ends_closer_than_it(jitter, tolerance, n):
    # a polyline drawn as separate segments whose ends miss each other by jitter × tolerance
    rng = np.random.default_rng(n)
    pts = np.cumsum(rng.uniform(0.5, 1.5, size=(n + 1, 3)), axis=0)
    verts, lines = [], []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        off = jitter * tolerance * np.array([1.0, 0, 0])
        verts += [a + off, b]
        lines.append((len(verts) - 2, len(verts) - 1))
    m = model_from_drawing(Drawing(vertices=np.array(verts), lines=lines), tolerance=tolerance)
    assert m.n_particles == n + 1 and m.n_springs == n


def test_import_command_writes_a_model_that_solves(tmp_path, capsys):
    export("dxf", tmp_path / "g.dxf", build("gridshell"))
    out = tmp_path / "imported.json"
    assert main(["import", str(tmp_path / "g.dxf"), "-o", str(out), "--EA", "5e3"]) == 0
    assert "256 particles, 480 springs, 225 faces, 9 supports" in capsys.readouterr().out
    model = read_model(out)
    assert np.isfinite(model.springs_EA).all()
    assert solve(model).converged


def test_dxf_polylines_points_and_faces_drawn_by_hand(tmp_path):
    import ezdxf

    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4  # millimetres
    msp = doc.modelspace()
    # a closed square at elevation 2 (LWPOLYLINE), a 3D polyline hanging from two corners
    msp.add_lwpolyline(
        [(0, 0), (1000, 0), (1000, 1000), (0, 1000)], close=True, dxfattribs={"elevation": 2.0}
    )
    msp.add_polyline3d([(0, 0, 2), (500, 0, -300), (1000, 1000, 2)])
    msp.add_3dface([(0, 0, 2), (1000, 0, 2), (1000, 1000, 2), (1000, 1000, 2)])
    msp.add_point((0, 0, 2), dxfattribs={"layer": "supports"})
    msp.add_point((1000, 1000, 2), dxfattribs={"layer": "supports"})
    msp.add_point((1000, 0, 2), dxfattribs={"layer": "notes"})  # not a support: other layer
    doc.saveas(tmp_path / "hand.dxf")
    m = import_model(tmp_path / "hand.dxf", line_weight=1e-3)
    assert m.units["length"] == "mm"
    assert (m.n_particles, m.n_springs, len(m.faces)) == (5, 6, 1)
    assert sorted(map(tuple, m.positions[m.fixed.all(axis=1)].tolist())) == [
        (0.0, 0.0, 2.0),
        (1000.0, 1000.0, 2.0),
    ]
    assert len(m.faces[0]) == 3  # a 3DFACE whose last corners coincide is a triangle
    total = np.linalg.norm(np.diff(m.positions[m.springs_ends], axis=1), axis=2).sum()
    assert m.masses.sum() == pytest.approx(1e-3 * total, rel=1e-12)
