"""A force-density spring {"ends": [i, j], "force_density": q} carries the axial force q·l.

It is a spring of zero rest length and stiffness q (tension for q > 0, compression
for q < 0), exclusive with stiffness, EA and rest length. The oracle for the
equilibrium is the force density method written out by hand here: with every
force density known, the free coordinates solve one linear system per axis,
(Σ q over the springs at i) x_i - Σ q x_j = f_i.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import Model, ModelBuilder, solve
from funicular.analysis import particles_residuals, springs_forces, springs_lengths
from funicular.errors import ModelError
from funicular.io.model_file import model_document, model_from_document, read_model, write_model


def _chain(qs: list[float], masses: list[float]) -> Model:
    builder = ModelBuilder(name="force-density chain")
    n = len(qs) + 1
    for i in range(n):
        end = i in (0, n - 1)
        builder.add_particle([float(i), 0.0, 0.0], mass=0.0 if end else masses[i - 1], fixed=end)
    for s, q in enumerate(qs):
        builder.add_spring(s, s + 1, force_density=q)
    return builder.build()


def _force_density_equilibrium(model: Model) -> np.ndarray:
    """The force density method by hand: one Laplacian solve per axis (the oracle)."""
    n = model.n_particles
    free = ~model.fixed.any(axis=1)
    laplacian = np.zeros((n, n))
    for (i, j), q in zip(model.springs_ends, model.springs_force_density, strict=True):
        laplacian[i, i] += q
        laplacian[j, j] += q
        laplacian[i, j] -= q
        laplacian[j, i] -= q
    x = model.positions.copy()
    rhs = model.external_forces[free] - laplacian[np.ix_(free, ~free)] @ x[~free]
    x[free] = np.linalg.solve(laplacian[np.ix_(free, free)], rhs)
    return x


def test_a_force_density_spring_has_zero_rest_length_and_stiffness_q():
    model = _chain([10.0, -4.0, 2.5], [1.0, 1.0])
    assert model.springs_k.tolist() == [10.0, -4.0, 2.5]
    assert model.springs_rest_lengths.tolist() == [0.0, 0.0, 0.0]
    assert model.springs_is_force_density.tolist() == [True, True, True]
    assert model.is_force_density
    assert np.isnan(model.springs_stiffness).all() and np.isnan(model.springs_EA).all()


def test_is_force_density_needs_every_spring_and_at_least_one():
    assert not Model().is_force_density
    builder = ModelBuilder.from_model(_chain([10.0, 10.0], [1.0]))
    builder.add_particle([0.0, 1.0, 0.0])
    builder.add_spring(1, 3, stiffness=5.0)
    model = builder.build()
    assert model.springs_is_force_density.tolist() == [True, True, False]
    assert not model.is_force_density
    assert np.isnan(model.springs_force_density[2])


def test_forces_are_q_times_length_at_the_force_density_equilibrium():
    model = _chain([10.0, 6.0, 10.0], [1.0, 2.0])
    x = _force_density_equilibrium(model)
    lengths = springs_lengths(model, x)
    np.testing.assert_allclose(springs_forces(model, x), [10.0, 6.0, 10.0] * lengths, rtol=1e-14)
    residual = particles_residuals(model, x)[~model.fixed.any(axis=1)]
    np.testing.assert_allclose(residual, 0.0, atol=1e-12)
    # the horizontal component of q·l is the same in every member of a chain (no x loads)
    horizontal = np.array([10.0, 6.0, 10.0]) * np.abs(np.diff(x[:, 0]))
    np.testing.assert_allclose(horizontal, horizontal[0], rtol=1e-12)


def test_a_negative_force_density_is_a_strut_that_pushes():
    model = _chain([-3.0], [])
    model = model.replace(positions=[model.positions[0], [2.0, 0.0, 0.0]])
    assert springs_forces(model, model.positions).tolist() == [-6.0]


def test_newton_solves_a_mixed_chain_with_the_force_density_spring_at_q_times_length():
    builder = ModelBuilder(name="mixed")
    for i in range(4):
        builder.add_particle(
            [float(i), 0.0, 0.0], mass=0.0 if i in (0, 3) else 1.0, fixed=i in (0, 3)
        )
    builder.add_spring(0, 1, stiffness=1e3)
    builder.add_spring(1, 2, force_density=10.0)
    builder.add_spring(2, 3, stiffness=1e3)
    model = builder.build()
    result = solve(model)
    assert result.converged
    x = result.positions
    forces = springs_forces(model, x)
    assert forces[1] == pytest.approx(10.0 * springs_lengths(model, x)[1], rel=1e-12)
    # the elastic springs keep k (l - L0) and the supports carry the weight 2 * 9.81
    assert forces[0] == pytest.approx(1e3 * (springs_lengths(model, x)[0] - 1.0), rel=1e-12)
    assert result.reactions[[0, 3], 2].sum() == pytest.approx(2 * 9.81, rel=1e-9)
    np.testing.assert_allclose(particles_residuals(model, x)[1:3], 0.0, atol=1e-8)


def test_the_file_round_trip_keeps_force_densities(tmp_path):
    model = _chain([10.0, -4.0, 2.5], [1.0, 3.0])
    model = model.replace(springs_damping=[0.0, 0.5, 0.0])
    doc = model_document(model)
    assert doc["springs"][1] == {
        "ends": [1, 2],
        "force_density": -4.0,
        "damping": 0.5,
        "behavior": "elastic",
    }
    path = tmp_path / "fd.json"
    write_model(path, model)
    back = read_model(path)
    assert model_document(back) == doc
    np.testing.assert_array_equal(back.springs_force_density, model.springs_force_density)
    assert back.springs_rest_lengths.tolist() == [0.0, 0.0, 0.0]
    assert json.loads(path.read_text())["springs"][0]["force_density"] == 10.0


def test_copy_carries_force_densities_and_is_independent():
    model = _chain([10.0, 10.0], [1.0])
    with pytest.raises(ValueError, match="read-only"):
        model.copy().springs_force_density[0] = 99.0
    twin = model.replace(springs_force_density=[99.0, 10.0])
    assert model.springs_force_density.tolist() == [10.0, 10.0]
    assert twin.springs_k.tolist() == [99.0, 10.0]


def test_the_vectorised_constructor_takes_force_densities():
    model = Model(
        positions=[[0, 0, 0], [1, 0, 0], [2, 0, 0]],
        fixed=[[1, 1, 1], [0, 0, 0], [1, 1, 1]],
        springs_ends=[[0, 1], [1, 2]],
        springs_force_density=[5.0, -2.0],
    )
    assert model.springs_k.tolist() == [5.0, -2.0]
    assert model.springs_rest_lengths.tolist() == [0.0, 0.0]
    mixed = Model(
        positions=[[0, 0, 0], [1, 0, 0], [2, 0, 0]],
        springs_ends=[[0, 1], [1, 2]],
        springs_stiffness=[np.nan, 7.0],
        springs_force_density=[5.0, np.nan],
    )
    assert mixed.springs_k.tolist() == [5.0, 7.0]
    assert mixed.springs_rest_lengths.tolist() == [0.0, 1.0]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            {"stiffness": 1.0},
            "spring 0: 'force_density' is exclusive with 'stiffness' (a force-density spring "
            "has force q·l and no rest length), got stiffness=1.0",
        ),
        (
            {"EA": 2.0},
            "spring 0: 'force_density' is exclusive with 'EA' (a force-density spring "
            "has force q·l and no rest length), got EA=2.0",
        ),
        (
            {"rest_length": 1.5},
            "spring 0: 'force_density' is exclusive with 'rest_length' (a force-density "
            "spring has force q·l and no rest length), got rest_length=1.5",
        ),
    ],
)
def test_force_density_is_exclusive_with_stiffness_ea_and_rest_length(tmp_path, extra, message):
    model = _chain([10.0, 10.0], [1.0])
    doc = model_document(model)
    doc["springs"][0].update(extra)
    with pytest.raises(ModelError) as info:
        model_from_document(doc)
    assert str(info.value) == message
    builder = ModelBuilder()
    builder.add_particle([0, 0, 0])
    builder.add_particle([1, 0, 0])
    with pytest.raises(ModelError) as info:
        builder.add_spring(0, 1, force_density=10.0, **extra)
    assert str(info.value) == message
    assert builder.n_springs == 0
    arrays = {"stiffness": "springs_stiffness", "EA": "springs_EA"}
    key = next(iter(extra))
    name = arrays.get(key, "springs_rest_lengths")
    with pytest.raises(ModelError) as info:
        Model(
            positions=[[0, 0, 0], [1, 0, 0]],
            springs_ends=[[0, 1]],
            springs_force_density=[10.0],
            **{name: [extra[key]]},
        )
    assert str(info.value) == message


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (0.0, "spring 0: force density must be finite and nonzero, got 0.0"),
        (0, "spring 0: force density must be finite and nonzero, got 0.0"),
        ("5", "spring 0: force density must be a number, got '5'"),
        (True, "spring 0: force density must be a number, got True"),
        (1e400, "spring 0: force density must be a finite number, got inf"),
    ],
)
def test_a_force_density_must_be_a_finite_nonzero_number(value, message):
    doc = model_document(_chain([10.0, 10.0], [1.0]))
    doc["springs"][0]["force_density"] = value
    with pytest.raises(ModelError) as info:
        model_from_document(doc)
    assert str(info.value) == message


def test_a_nan_force_density_in_the_file_is_refused(tmp_path):
    path = tmp_path / "nan.json"
    text = json.dumps(model_document(_chain([10.0, 10.0], [1.0]))).replace("10.0", "NaN", 1)
    path.write_text(text)
    with pytest.raises(ModelError, match="is not valid JSON: NaN is not a number"):
        read_model(path)


def test_a_force_density_spring_takes_no_cable_or_strut_behaviour():
    doc = model_document(_chain([10.0, 10.0], [1.0]))
    doc["springs"][1]["behavior"] = "tension_only"
    with pytest.raises(ModelError) as info:
        model_from_document(doc)
    assert str(info.value) == (
        "spring 1: a force-density spring is elastic (the sign of q makes it a tie or a "
        "strut), got behavior 'tension_only'"
    )


def test_negative_stiffness_stays_an_error_for_ordinary_springs():
    doc = model_document(_chain([10.0, 10.0], [1.0]))
    doc["springs"][0] = {"ends": [0, 1], "stiffness": -10.0}
    with pytest.raises(
        ModelError, match=r"^spring 0: stiffness must be finite and > 0, got -10.0$"
    ):
        model_from_document(doc)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.floats(-1e6, 1e6, allow_nan=False).filter(lambda q: abs(q) > 1e-9),
        min_size=1,
        max_size=6,
    )
)
def test_any_nonzero_force_densities_survive_the_round_trip(qs):
    model = _chain(qs, [1.0] * (len(qs) - 1))
    back = model_from_document(json.loads(json.dumps(model_document(model))))
    assert back.springs_force_density.tolist() == [float(q) for q in qs]
    assert back.springs_k.tolist() == [float(q) for q in qs]
    assert back.is_force_density


@pytest.mark.parametrize("fmt", ["dxf", "compas"])
@pytest.mark.parametrize("q", [10.0, -4.0])
def test_cad_exports_carry_force_densities_back_into_the_model(tmp_path, fmt, q):
    pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")
    from funicular.io.exporters import FORMATS, export
    from funicular.io.importers import import_model

    model = _chain([q, q, q, q], [1.0, 2.0, 1.0])
    x = _force_density_equilibrium(model)
    (path,) = export(fmt, tmp_path / f"fd{FORMATS[fmt].suffix}", model, x)
    back = import_model(path, supports="layer")
    np.testing.assert_array_equal(back.positions, x)
    assert back.springs_force_density.tolist() == [q] * 4
    assert back.is_force_density and back.springs_rest_lengths.tolist() == [0.0] * 4
    np.testing.assert_array_equal(back.fixed, model.fixed)
    np.testing.assert_allclose(springs_forces(back, x), springs_forces(model, x), rtol=1e-15)


@pytest.mark.parametrize("q", [10.0, -4.0])
def test_the_opensees_script_reproduces_force_density_forces(tmp_path, q):
    pytest.importorskip("openseespy", reason="openseespy is not installed")
    import subprocess
    import sys

    from funicular.io.exporters import export

    model = _chain([q, q, q, q], [1.0, 2.0, 1.0])
    x = _force_density_equilibrium(model)
    (path,) = export("opensees", tmp_path / "fd.py", model, x)
    run = subprocess.run(
        [sys.executable, path.name, "--json", "out.json"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    out = json.loads((tmp_path / "out.json").read_text())
    np.testing.assert_allclose(out["forces"], springs_forces(model, x), rtol=1e-9)
    np.testing.assert_allclose(out["positions"], x, atol=1e-12)


def test_the_standing_export_of_a_force_density_net_has_q_negated(tmp_path):
    pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")
    from funicular.analysis import standing_positions
    from funicular.io.exporters import export
    from funicular.io.importers import import_model

    model = _chain([10.0, 10.0, 10.0], [1.0, 1.0])
    x = _force_density_equilibrium(model)
    (path,) = export("dxf", tmp_path / "up.dxf", model, x, standing=True)
    up = import_model(path, supports="layer")
    assert up.springs_force_density.tolist() == [-10.0] * 3
    np.testing.assert_allclose(up.positions, standing_positions(model, x), atol=1e-15)
    np.testing.assert_allclose(
        springs_forces(up, up.positions), -springs_forces(model, x), rtol=1e-12
    )


def test_topology_operations_carry_force_densities():
    model = _chain([10.0, -4.0, 2.5], [1.0, 1.0])
    kept = model.select_springs([2, 0])
    assert kept.springs_force_density.tolist() == [2.5, 10.0]
    halves = model.subdivided(1, 4)
    assert halves.springs_force_density[[1, 3, 4, 5]].tolist() == [-16.0] * 4
    # each piece of a quarter of the length carries the force of the whole: 4 q · l / 4
    forces = springs_forces(halves, halves.positions)
    assert forces[[1, 3, 4, 5]] == pytest.approx([-4.0] * 4, rel=1e-15)
    assert halves.springs_rest_lengths[[1, 3, 4, 5]].tolist() == [0.0] * 4
    grown = model.with_spring(0, 2, force_density=3.0)
    assert grown.springs_force_density[-1] == 3.0 and grown.is_force_density
    assert model.without_particle(3).springs_force_density.tolist() == [10.0, -4.0]
