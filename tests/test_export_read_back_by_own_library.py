"""Every export, read back by its own library, carries the same counts, coordinates and forces.

Coordinates to 1e-9, forces to 1e-9 relative (glTF's float32 vertex buffers to
float32 rounding; its exact values in the node extras to 1e-9).
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from funicular import solve
from funicular.analysis import springs_forces, standing_positions
from funicular.examples import build, chain
from funicular.io.exporters import FORMATS, export, prepare

ezdxf = pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")
rhino3dm = pytest.importorskip("rhino3dm", reason="the cad extra (rhino3dm) is not installed")
pygltflib = pytest.importorskip("pygltflib", reason="the gltf extra is not installed")
trimesh = pytest.importorskip("trimesh", reason="the gltf extra is not installed")
compas = pytest.importorskip("compas", reason="the compas extra is not installed")

COORD, FORCE = 1e-9, 1e-9


@pytest.fixture(scope="module")
def net():
    """grid-25 hung in equilibrium: a faced net in tension."""
    model = build("grid-25")
    return model, solve(model).positions


@pytest.fixture(scope="module")
def slack_chain():
    """A chain with cables that go slack and a strut: all three states and behaviours."""
    model = chain(6, rest_length=1.0, span=10.0)
    behavior, rest = model.springs_behavior.copy(), model.springs_rest_lengths.copy()
    behavior[[1, 4]] = 1  # tension only, shorter than its rest length: slack
    behavior[2] = 2  # compression only, shorter than its rest length: a strut
    rest[[1, 2, 4]] = 3.0
    model = model.replace(springs_behavior=behavior, springs_rest_lengths=rest)
    positions = model.positions.copy()
    positions[1:-1, 2] = -np.array([1.0, 1.5, 1.7, 1.5, 1.0])
    return model, positions


def _close_forces(got, want):
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = max(float(np.max(np.abs(want), initial=0.0)), 1e-300)
    np.testing.assert_allclose(got, want, rtol=FORCE, atol=FORCE * scale)


def test_the_states_of_the_slack_chain_are_all_present(slack_chain):
    model, x = slack_chain
    data = prepare(model, x)
    assert set(data.states) == {"tension", "compression", "slack"}


@pytest.mark.parametrize("case", ["net", "slack_chain"])
def test_dxf_lines_points_faces_and_forces_read_back_by_ezdxf(case, request, tmp_path):
    model, x = request.getfixturevalue(case)
    path = tmp_path / "form.dxf"
    export("dxf", path, model, x)
    doc = ezdxf.readfile(str(path))
    assert doc.header["$INSUNITS"] == 6  # metres
    msp = doc.modelspace()
    lines = msp.query("LINE")
    assert len(lines) == model.n_springs
    data = prepare(model, x)
    for line in lines:
        xd = dict(zip(*[iter([t.value for t in line.get_xdata("FUNICULAR")])] * 2, strict=True))
        s = xd["index"]
        i, j = model.springs_ends[s]
        np.testing.assert_allclose(line.dxf.start, x[i], rtol=0, atol=COORD)
        np.testing.assert_allclose(line.dxf.end, x[j], rtol=0, atol=COORD)
        assert line.dxf.layer == data.states[s]
        assert xd["behavior"] == data.behaviors[s]
        _close_forces([xd["force"]], [data.forces[s]])
        assert xd["rest_length"] == pytest.approx(model.springs_rest_lengths[s], rel=1e-12)
    points = msp.query("POINT")
    supports = np.flatnonzero(model.fixed.any(axis=1))
    assert sorted(p.dxf.layer for p in points) == ["supports"] * len(supports)
    got = np.array(sorted(tuple(p.dxf.location) for p in points))
    np.testing.assert_allclose(got, np.array(sorted(map(tuple, x[supports]))), atol=COORD)
    assert len(msp.query("3DFACE")) == len(model.faces)


def test_dxf_states_follow_the_forces_on_three_layers(slack_chain, tmp_path):
    model, x = slack_chain
    export("dxf", tmp_path / "c.dxf", model, x)
    msp = ezdxf.readfile(str(tmp_path / "c.dxf")).modelspace()
    forces = springs_forces(model, x)
    by_layer = {
        layer: len(msp.query(f'LINE[layer=="{layer}"]'))
        for layer in ("tension", "compression", "slack")
    }
    assert by_layer == {
        "tension": int((forces > 0).sum()),
        "compression": int((forces < 0).sum()),
        "slack": int((forces == 0).sum()),
    }


def test_3dm_lines_user_strings_points_and_mesh_read_back_by_rhino3dm(net, tmp_path):
    model, x = net
    path = tmp_path / "form.3dm"
    export("3dm", path, model, x)
    f = rhino3dm.File3dm.Read(str(path))
    assert f.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Meters
    layers = {index: layer.Name for index, layer in enumerate(f.Layers)}
    forces = springs_forces(model, x)
    curves = [o for o in f.Objects if isinstance(o.Geometry, rhino3dm.LineCurve)]
    assert len(curves) == model.n_springs
    got_forces = np.zeros(model.n_springs)
    for o in curves:
        s = int(o.Attributes.GetUserString("index"))
        i, j = model.springs_ends[s]
        a, b = o.Geometry.PointAtStart, o.Geometry.PointAtEnd
        np.testing.assert_allclose([a.X, a.Y, a.Z], x[i], atol=COORD)
        np.testing.assert_allclose([b.X, b.Y, b.Z], x[j], atol=COORD)
        got_forces[s] = float(o.Attributes.GetUserString("force"))
        assert layers[o.Attributes.LayerIndex] == ("tension" if forces[s] > 0 else "compression")
        assert float(o.Attributes.GetUserString("rest_length")) == model.springs_rest_lengths[s]
    _close_forces(got_forces, forces)
    points = [o for o in f.Objects if isinstance(o.Geometry, rhino3dm.Point)]
    assert len(points) == int(model.fixed.any(axis=1).sum())
    assert {layers[o.Attributes.LayerIndex] for o in points} == {"supports"}
    meshes = [o.Geometry for o in f.Objects if isinstance(o.Geometry, rhino3dm.Mesh)]
    assert len(meshes) == 1 and len(meshes[0].Faces) == len(model.faces)
    v = meshes[0].Vertices
    got = np.array([[v.Point3dAt(i).X, v.Point3dAt(i).Y, v.Point3dAt(i).Z] for i in range(len(v))])
    np.testing.assert_allclose(got, x, atol=COORD)


@pytest.mark.parametrize("fmt", ["glb", "gltf"])
def test_gltf_lines_forces_and_net_read_back_by_pygltflib_and_trimesh(fmt, net, tmp_path):
    model, x = net
    path = tmp_path / f"form.{fmt}"
    export(fmt, path, model, x)
    doc = pygltflib.GLTF2().load(str(path))
    lines = doc.meshes[0].primitives[0]
    assert lines.mode == pygltflib.LINES

    def array(accessor_index, dtype, width):
        acc = doc.accessors[accessor_index]
        view = doc.bufferViews[acc.bufferView]
        blob = (
            doc.binary_blob() if fmt == "glb" else doc.get_data_from_buffer_uri(doc.buffers[0].uri)
        )
        raw = blob[view.byteOffset : view.byteOffset + view.byteLength]
        return np.frombuffer(raw, dtype=dtype).reshape(acc.count, width)

    pts = array(lines.attributes.POSITION, np.float32, 3)
    assert len(pts) == 2 * model.n_springs
    span = float(np.ptp(x, axis=0).max())
    want = x[model.springs_ends.ravel()]
    np.testing.assert_allclose(pts, want, rtol=0, atol=2e-7 * (span + np.abs(x).max()))
    forces = springs_forces(model, x)
    got = array(lines.attributes._FORCE, np.float32, 1).ravel()
    np.testing.assert_allclose(
        got, np.repeat(forces, 2), rtol=1e-6, atol=1e-6 * np.abs(forces).max()
    )
    extras = doc.nodes[0].extras["funicular"]
    np.testing.assert_allclose(extras["positions"], x, rtol=0, atol=COORD)
    _close_forces(extras["forces"], forces)
    assert extras["ends"] == model.springs_ends.tolist()
    scene = trimesh.load(str(path))
    kinds = sorted(type(g).__name__ for g in scene.geometry.values())
    assert kinds == ["Path3D", "PointCloud", "Trimesh"]
    mesh = next(g for g in scene.geometry.values() if isinstance(g, trimesh.Trimesh))
    assert len(mesh.faces) == 2 * len(model.faces)  # quads as two triangles


def test_csv_tables_carry_units_forces_and_reactions(net, tmp_path):
    model, x = net
    written = export("csv", tmp_path / "form.csv", model, x)
    assert [p.name for p in written] == ["form.csv", "form-particles.csv"]
    with open(written[0], newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == [
        "index", "i", "j", "length [m]", "rest_length [m]", "force [kN]", "state",
        "stiffness [kN/m]", "behavior", "buckling_utilisation",
    ]  # fmt: skip
    body = rows[1:]
    assert len(body) == model.n_springs
    assert [[int(r[1]), int(r[2])] for r in body] == model.springs_ends.tolist()
    _close_forces([float(r[5]) for r in body], springs_forces(model, x))
    with open(written[1], newline="", encoding="utf-8") as fh:
        particles = list(csv.DictReader(fh))
    assert len(particles) == model.n_particles
    got = np.array([[float(p[f"{c} [m]"]) for c in "xyz"] for p in particles])
    np.testing.assert_allclose(got, x, rtol=0, atol=COORD)
    reactions = np.array([[float(p[f"reaction_{c} [kN]"]) for c in "xyz"] for p in particles])
    weight = model.external_forces.sum(axis=0)
    np.testing.assert_allclose(reactions.sum(axis=0), -weight, atol=1e-8 * np.abs(weight).max())


@pytest.mark.parametrize("case", ["net", "slack_chain"])
def test_compas_json_loads_as_mesh_or_graph_with_forces(case, request, tmp_path):
    model, x = request.getfixturevalue(case)
    path = tmp_path / "form.json"
    export("compas", path, model, x)
    obj = compas.json_load(str(path))
    forces = springs_forces(model, x)
    if model.faces:
        assert type(obj).__name__ == "Mesh"
        assert obj.number_of_faces() == len(model.faces)
        got_x = np.array([obj.vertex_coordinates(v) for v in obj.vertices()])
        edge_force = obj.edge_attribute
        assert obj.number_of_edges() == model.n_springs
    else:
        assert type(obj).__name__ == "Graph"
        got_x = np.array([obj.node_coordinates(v) for v in obj.nodes()])
        edge_force = obj.edge_attribute
        assert obj.number_of_edges() == model.n_springs
        supports = [v for v in obj.nodes() if obj.node_attribute(v, "is_support")]
        assert supports == np.flatnonzero(model.fixed.any(axis=1)).tolist()
    np.testing.assert_allclose(got_x, x, rtol=0, atol=COORD)
    got_f = [edge_force((int(i), int(j)), "force") for i, j in model.springs_ends]
    _close_forces(got_f, forces)


def test_obj_vertices_lines_and_faces_read_back(net, tmp_path):
    model, x = net
    path = tmp_path / "form.obj"
    export("obj", path, model, x)
    text = path.read_text()
    assert "# units: length=m force=kN mass=t" in text
    assert sum(1 for line in text.splitlines() if line.startswith("l ")) == model.n_springs
    mesh = trimesh.load(str(path), process=False, force="mesh")
    np.testing.assert_allclose(mesh.vertices, x, rtol=0, atol=COORD)
    assert len(mesh.faces) == 2 * len(model.faces)


def test_standing_export_mirrors_the_form_and_negates_the_forces(net, tmp_path):
    model, x = net
    export("compas", tmp_path / "s.json", model, x, standing=True)
    obj = compas.json_load(str(tmp_path / "s.json"))
    got = np.array([obj.vertex_coordinates(v) for v in obj.vertices()])
    np.testing.assert_allclose(got, standing_positions(model, x), atol=COORD)
    forces = [obj.edge_attribute((int(i), int(j)), "force") for i, j in model.springs_ends]
    _close_forces(forces, -springs_forces(model, x))
    assert all(f < 0 for f in forces)


def test_the_registry_names_every_format():
    assert set(FORMATS) == {"dxf", "3dm", "obj", "gltf", "glb", "csv", "compas", "opensees"}
    assert json.dumps(sorted(f.suffix for f in FORMATS.values()))


def test_3dm_user_strings_carry_what_each_members_kind_declares(tmp_path):
    # a spring given by EA, one by a stiffness and a force-density member: each line
    # carries its kind's attributes (EA, stiffness and rest length; force_density)
    from funicular import ModelBuilder

    b = ModelBuilder()
    b.add_particle([0, 0, 0], mass=0.0, fixed=True)
    b.add_particle([1, 0, -0.2], mass=1.0)
    b.add_particle([2, 0, -0.2], mass=1.0)
    b.add_particle([3, 0, 0], mass=0.0, fixed=True)
    b.add_spring(0, 1, EA=300.0, rest_length=0.9)
    b.add_spring(1, 2, stiffness=80.0, rest_length=0.8)
    b.add_spring(2, 3, force_density=7.5)
    model = b.build()
    path = tmp_path / "kinds.3dm"
    export("3dm", path, model, solve(model).positions)
    strings = {}
    for o in rhino3dm.File3dm.Read(str(path)).Objects:
        if isinstance(o.Geometry, rhino3dm.LineCurve):
            found = dict(o.Attributes.GetUserStrings())  # (key, value) pairs
            strings[int(found["index"])] = found
    assert float(strings[0]["EA"]) == 300.0 and float(strings[0]["rest_length"]) == 0.9
    assert "force_density" not in strings[0] and "EA" not in strings[1]
    assert float(strings[1]["stiffness"]) == 80.0
    assert float(strings[2]["force_density"]) == 7.5 and "EA" not in strings[2]
