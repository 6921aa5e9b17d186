"""Every drawing export writes the elements outside the spring table; the tables refuse.

The kind is the test-only angle spring (``angle_springs.py``), added with
:func:`funicular.elements.with_elements` to a chain bent by a sideways load: it exerts
forces, so the exported reactions balance the loads only if they count them. Each
drawing format is read back with its own library (ezdxf, rhino3dm, pygltflib, the OBJ
text, the COMPAS JSON) and must hold one polyline per angle spring through its three
particles, with its force and the attributes that define it; CSV and OpenSees, which
write springs only, refuse the model by name and leave no file.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from angle_springs import AngleSprings
from funicular import ModelBuilder, solve
from funicular.elements import with_elements
from funicular.errors import ModelError
from funicular.io.exporters import export, prepare


def bent_chain():
    """A five-particle chain on two supports, loaded sideways at its middle, with an angle
    spring at each inner particle (rest cosine as drawn); its solved positions."""
    b = ModelBuilder()
    for i in range(5):
        b.add_particle([float(i), 0.0, 0.2 * np.sin(i)], mass=1.0, fixed=i in (0, 4))
    for i in range(4):
        b.add_spring(i, i + 1, stiffness=80.0, rest_length=0.9)
    b.set_load(2, [0.0, 3.0, 0.0])
    model = b.build()
    angles = AngleSprings.at_rest([[0, 1, 2], [1, 2, 3], [2, 3, 4]], [40.0] * 3, model.positions)
    model = with_elements(model, angles)
    result = solve(model)
    assert result.converged
    return model, angles, result.positions


@pytest.mark.parametrize("standing", [False, True])
def test_reactions_count_the_elements_beyond_the_springs(standing):
    model, angles, x = bent_chain()
    data = prepare(model, x, standing=standing)
    # equal to the free particles' residual: within the solve's tolerance of the loads
    assert np.abs(data.reactions.sum(axis=0) + data.loads.sum(axis=0)).max() < 1e-8 * 49.05
    assert [p.kind for p in data.polylines] == ["angle_spring"] * 3
    forces = angles.member_forces(x) * (-1 if standing else 1)
    np.testing.assert_allclose([p.force for p in data.polylines], forces, rtol=0, atol=0)
    assert np.abs(angles.member_forces(x)).max() > 1e-3  # the kind carries force here


def test_dxf_draws_each_element_as_a_3d_polyline(tmp_path):
    import ezdxf

    from funicular.io.dxf import APPID, xdata_dict

    model, angles, x = bent_chain()
    export("dxf", tmp_path / "net.dxf", model, x)
    lines = list(ezdxf.readfile(tmp_path / "net.dxf").modelspace().query("POLYLINE"))
    assert [e.dxf.layer for e in lines] == ["angle_spring"] * 3
    for j, e in enumerate(lines):
        points = np.array([v.dxf.location for v in e.vertices])
        np.testing.assert_allclose(points, x[angles.particles[j]], atol=1e-12)
        attrs = xdata_dict(e)
        assert attrs["kind"] == "angle_spring" and attrs["index"] == j
        assert attrs["force"] == pytest.approx(angles.member_forces(x)[j], abs=1e-12)
        assert attrs["rest_cosine"] == pytest.approx(angles.c0[j], abs=1e-15)
    assert APPID


def test_3dm_draws_each_element_as_a_polyline_curve(tmp_path):
    import rhino3dm

    model, angles, x = bent_chain()
    export("3dm", tmp_path / "net.3dm", model, x)
    f = rhino3dm.File3dm.Read(str(tmp_path / "net.3dm"))
    drawn = [o for o in f.Objects if o.Attributes.GetUserString("kind") == "angle_spring"]
    assert len(drawn) == 3
    for o in drawn:
        j = int(o.Attributes.GetUserString("index"))
        assert o.Attributes.GetUserString("particles") == " ".join(
            str(i) for i in angles.particles[j]
        )
        assert float(o.Attributes.GetUserString("force")) == angles.member_forces(x)[j]
        curve = o.Geometry
        ends = [curve.PointAtStart, curve.PointAtEnd]
        np.testing.assert_allclose(
            [[p.X, p.Y, p.Z] for p in ends], x[angles.particles[j][[0, 2]]], atol=1e-12
        )


def test_gltf_obj_and_compas_carry_the_elements(tmp_path):
    import pygltflib

    model, angles, x = bent_chain()
    export("gltf", tmp_path / "net.gltf", model, x)
    extras = pygltflib.GLTF2().load(str(tmp_path / "net.gltf")).nodes[0].extras["funicular"]
    assert [e["particles"] for e in extras["elements"]] == angles.particles.tolist()
    assert [e["force"] for e in extras["elements"]] == angles.member_forces(x).tolist()

    export("obj", tmp_path / "net.obj", model, x)
    text = (tmp_path / "net.obj").read_text().splitlines()
    group = text.index("g angle_spring")
    assert text[group + 1 : group + 4] == ["l 1 2 3", "l 2 3 4", "l 3 4 5"]

    export("compas", tmp_path / "net.json", model, x)
    elements = json.loads((tmp_path / "net.json").read_text())["data"]["attributes"]["elements"]
    assert [(e["kind"], e["stiffness"]) for e in elements] == [("angle_spring", 40.0)] * 3


@pytest.mark.parametrize(
    ("fmt", "name", "shown"),
    [
        ("csv", "net.csv", "CSV export writes springs"),
        ("opensees", "net.py", "OpenSees export writes springs and rigid_link elements"),
    ],
)
def test_springs_only_formats_refuse_by_name(tmp_path, fmt, name, shown):
    model, _, x = bent_chain()
    with pytest.raises(ModelError) as caught:
        export(fmt, tmp_path / name, model, x)
    assert str(caught.value) == (
        f"{shown} only and cannot carry the model's 3 'angle_spring' "
        "element(s): export DXF, 3dm, glTF, OBJ or COMPAS JSON instead"
    )
    assert list(tmp_path.iterdir()) == []


def linked_chain():
    """Six rigid links of length 1 hung between (0, 0, 0) and (5, 0, 0), solved."""
    from funicular.elements.rigid import RigidLinks
    from funicular.model import Model

    n = 6
    x = np.zeros((n + 1, 3))
    x[:, 0] = np.linspace(0.0, 5.0, n + 1)
    fixed = np.zeros((n + 1, 3), bool)
    fixed[[0, -1]] = True
    model = Model(
        positions=x, masses=np.full(n + 1, 0.5), fixed=fixed, springs_ends=np.zeros((0, 2), int)
    )
    ends = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    model = with_elements(model, RigidLinks(ends, np.ones(n)))
    result = solve(model)
    assert result.converged
    return model, result


def test_rigid_links_export_with_their_multipliers_and_balance(tmp_path):
    import ezdxf

    from funicular.io.dxf import xdata_dict

    model, result = linked_chain()
    data = prepare(model, result.positions)
    np.testing.assert_allclose(
        [p.force for p in data.polylines], result.report.link_forces, rtol=1e-12
    )
    assert min(p.force for p in data.polylines) > 0  # a hanging chain pulls
    total = data.reactions.sum(axis=0) + data.loads.sum(axis=0)
    np.testing.assert_allclose(total, 0.0, atol=1e-9 * np.abs(data.loads).sum())
    np.testing.assert_allclose(data.reactions, result.state.reactions, atol=1e-9)
    export("dxf", tmp_path / "chain.dxf", model, result.positions)
    drawn = list(ezdxf.readfile(tmp_path / "chain.dxf").modelspace().query("POLYLINE"))
    assert [xdata_dict(e)["length"] for e in drawn] == [1.0] * 6
    with pytest.raises(ModelError, match=r"^CSV export writes springs only and cannot carry "):
        export("csv", tmp_path / "chain.csv", model, result.positions)


def test_solvers_that_cannot_hold_links_refuse_them_by_name():
    from funicular import simulate

    model, _ = linked_chain()
    with pytest.raises(ModelError) as caught:
        simulate(model)
    assert str(caught.value) == (
        "the time integrators cannot hold the model's 6 'rigid_link' constraints: rigid links "
        "are held by the static solver only (solve the model, or replace the links by stiff "
        "springs)"
    )


def test_a_rod_is_drawn_once_along_its_centreline_with_its_moments(tmp_path):
    import ezdxf

    from funicular import ModelBuilder
    from funicular.elements.rods import add_rod
    from funicular.io.dxf import xdata_dict

    b = ModelBuilder()
    rod = add_rod(b, [[0.1 * i, 0, 0] for i in range(11)], EI=1.0, GJ=1.0, EA=1e4, start="clamped")
    b.add_load(rod.nodes[-1], [0, 0, -0.1])
    model = with_elements(b.build(), rod)
    x = solve(model).positions
    export("dxf", tmp_path / "rod.dxf", model, x)
    drawn = list(ezdxf.readfile(tmp_path / "rod.dxf").modelspace().query("POLYLINE"))
    assert {e.dxf.layer for e in drawn} == {"rod"}
    edges = [
        tuple(sorted((tuple(a.dxf.location), tuple(b.dxf.location))))
        for e in drawn
        for a, b in zip(list(e.vertices)[:-1], list(e.vertices)[1:], strict=True)
    ]
    # every centreline edge once (the clamp's phantom particle behind the start included)
    assert len(edges) == len(set(edges)) == len(rod) + 1
    # the clamp's moment is the tip load times the lever arm (statics of the whole beam)
    root = xdata_dict(drawn[0])
    lever = x[rod.nodes[-1], 0] - x[rod.nodes[1], 0]
    assert abs(root["M1"]) + abs(root["M2"]) == pytest.approx(0.1 * lever, rel=0.05)


def test_the_determinacy_line_says_it_counts_springs_only():
    from funicular.statics.determinacy import determinacy_summary

    model, _, x = bent_chain()
    line, warning = determinacy_summary(model, x)
    assert line.endswith("; springs only: the model's 3 'angle_spring' elements also hold it")
    assert warning == ""  # no mechanism warning from a count that leaves them out


def test_the_summary_has_a_line_per_kind_beyond_the_springs():
    from funicular.commands._common import format_summary

    model, angles, x = bent_chain()
    lines = format_summary(model, solve(model)).splitlines()
    largest = float(np.abs(angles.member_forces(x)).max())
    assert f"angle_spring elements: 3; largest force {largest:.6g} kN" in lines
