"""Drawing in the live viewer, without a browser: every edit reaches the session, is
undoable, and bad input is refused with a message and changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

from funicular.errors import ModelError
from funicular.examples.nets import empty_model, net
from funicular.live.drawing import Drawing, plane_point, springs_between
from funicular.session import Session


@pytest.fixture
def drawing():
    session = Session(empty_model(), drag=2.0)
    yield Drawing(session)
    session.stop()


def _now(d: Drawing):
    d.session.flush()
    return d.session.model


@pytest.mark.parametrize(
    ("kind", "params", "message"),
    [
        ("grid", {"nx": 1}, r"^grid: nx must be an integer >= 2, got 1$"),
        ("grid", {"spacing": -1.0}, r"^grid: spacing must be a finite number > 0, got -1.0$"),
        ("grid", {"supports": "ends"}, r"^grid: supports must be one of 'none', 'corners', "),
        ("radial", {"spokes": 2}, r"^radial net: spokes must be an integer >= 3, got 2$"),
        ("chain", {"n": 0}, r"^chain: n must be an integer >= 1, got 0$"),
        ("chain", {"mass": float("nan")}, r"^mass must be a finite number >= 0, got nan$"),
        ("dome", {}, r"^unknown net 'dome'; expected one of 'empty', 'grid', 'radial', 'chain'$"),
        ("grid", {"rows": 3}, r"^grid: grid_net\(\) got an unexpected keyword argument 'rows'$"),
    ],
)
def test_create_refuses_bad_parameters_and_keeps_the_model(drawing, kind, params, message):
    drawing.create("grid", nx=3, ny=3)
    before = _now(drawing).copy()
    version = drawing.session.model_version
    with pytest.raises(ModelError, match=message):
        drawing.create(kind, **params)
    assert _now(drawing).n_particles == before.n_particles
    assert drawing.session.model_version == version


def test_create_replaces_the_model_in_one_undo_step(drawing):
    drawing.create("grid", nx=10, ny=10)
    assert (_now(drawing).n_particles, _now(drawing).n_springs) == (100, 180)
    drawing.create("radial", rings=2, spokes=6)
    assert _now(drawing).n_particles == 13
    drawing.session.undo()
    assert _now(drawing).n_particles == 100
    drawing.session.undo()
    assert _now(drawing).n_particles == 0
    assert net("empty").n_particles == 0


def test_add_particle_on_the_plane_and_from_a_particle(drawing):
    p = plane_point([0.0, 0.0, 10.0], [0.5, 0.0, -1.0], height=2.0)
    np.testing.assert_allclose(p, [4.0, 0.0, 2.0])
    a = drawing.add_particle(p, fixed=True)
    b = drawing.add_particle([4.0, 3.0, 2.0], from_particle=a, stiffness=500.0)
    m = _now(drawing)
    assert (a, b, m.n_particles, m.n_springs) == (0, 1, 2, 1)
    assert m.springs_ends.tolist() == [[0, 1]]
    assert m.springs_rest_lengths[0] == pytest.approx(3.0)
    assert m.springs_stiffness[0] == 500.0
    with pytest.raises(
        ModelError, match=r"^particle 7 does not exist \(the model has 2 particles\)$"
    ):
        drawing.add_particle([0, 0, 0], from_particle=7)
    assert _now(drawing).n_particles == 2
    drawing.session.undo()  # the particle drawn from another and its spring: one undo step
    m = _now(drawing)
    assert (m.n_particles, m.n_springs) == (1, 0)


@pytest.mark.parametrize(
    ("origin", "direction", "message"),
    [
        ([0, 0, 1], [1, 0, 0], r"^the click ray runs parallel to the drawing plane z = 0$"),
        ([0, 0, 1], [0, 0, 1], r"^the click ray points away from the drawing plane z = 0$"),
    ],
)
def test_a_ray_that_misses_the_plane_is_refused(origin, direction, message):
    with pytest.raises(ModelError, match=message):
        plane_point(origin, direction)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_draw_chain_joins_two_particles_with_n_links_as_the_panel_says(drawing, n):
    drawing.create("grid", nx=3, ny=2, spacing=2.0)
    m0 = _now(drawing)
    new = drawing.draw_chain(0, 5, n, mass=0.5, stiffness=800.0, rest_scale=1.1)
    m = _now(drawing)
    assert len(new) == n - 1 and m.n_particles == m0.n_particles + n - 1
    assert m.n_springs == m0.n_springs + n
    links = (
        list(range(m0.n_springs, m.n_springs))
        if n == 1
        else [m0.n_springs - 0] + list(range(m0.n_springs + 1, m.n_springs))
    )
    span = float(np.linalg.norm(m0.positions[5] - m0.positions[0]))
    np.testing.assert_allclose(m.springs_stiffness[links], 800.0)
    np.testing.assert_allclose(m.springs_rest_lengths[links], 1.1 * span / n)
    np.testing.assert_allclose(m.masses[new], 0.5)
    # the chain runs from 0 to 5 through the new particles, in order
    path = {tuple(sorted(e)) for e in m.springs_ends[links].tolist()}
    nodes = [0, *new, 5]
    assert path == {tuple(sorted(p)) for p in zip(nodes[:-1], nodes[1:], strict=True)}
    drawing.session.undo()  # one undo takes the whole chain back
    back = _now(drawing)
    assert (back.n_particles, back.n_springs) == (m0.n_particles, m0.n_springs)
    np.testing.assert_array_equal(back.springs_ends, m0.springs_ends)


def test_connect_subdivide_and_delete_are_undoable(drawing):
    drawing.create("chain", n=2, span=2.0)
    s = drawing.connect(0, 2)
    assert _now(drawing).n_springs == 3 and s == 2
    new = drawing.subdivide(s, 4)
    assert len(new) == 3 and _now(drawing).n_springs == 6
    drawing.delete_springs([0])
    assert _now(drawing).n_springs == 5
    drawing.delete_particles([new[0], new[1]])
    m = _now(drawing)
    assert (m.n_particles, m.n_springs) == (4, 2)
    for _ in range(4):
        drawing.session.undo()
    assert (_now(drawing).n_particles, _now(drawing).n_springs) == (3, 3)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda d: d.connect(1, 1), r"^connect: pick two different particles \(both are 1\)$"),
        (
            lambda d: d.draw_chain(0, 9, 3),
            r"^particle 9 does not exist \(the model has 4 particles\)$",
        ),
        (lambda d: d.draw_chain(0, 1, 0), r"^draw chain: n must be an integer >= 1, got 0$"),
        (
            lambda d: d.subdivide(0, 1),
            r"^spring 0: subdivide into an integer n >= 2 pieces, got 1$",
        ),
        (lambda d: d.fix([]), r"^fix: no particles selected$"),
        (lambda d: d.fix([0], axes="w"), r"^fix: axes must be letters among 'xyz', got 'w'$"),
        (lambda d: d.set_mass([1, 2], -1.0), r"^particles 1, 2: mass must be a finite number >= 0"),
        (
            lambda d: d.set_load([1], [0, 0]),
            r"^load on particles 1: force must be 3 finite numbers, got \[0, 0\]$",
        ),
        (
            lambda d: d.set_stiffness([0, 5], 10.0),
            r"^spring 5 does not exist \(the model has 3 springs\)$",
        ),
        (
            lambda d: d.set_stiffness([0], 0.0),
            r"^set stiffness: k must be a finite number > 0, got 0.0$",
        ),
        (lambda d: d.set_rest_length([], 1.0), r"^set rest length: no springs selected$"),
        (
            lambda d: d.set_group([0], "a\x00b"),
            r"^group: a name must be printable text, got 'a\\x00b'$",
        ),
        (
            lambda d: d.delete_particles([8]),
            r"^particle 8 does not exist \(the model has 4 particles\)$",
        ),
    ],
)
def test_bad_drawing_input_is_refused_and_changes_nothing(drawing, call, message):
    drawing.create("chain", n=3, span=3.0)
    before = _now(drawing)
    version = drawing.session.model_version
    with pytest.raises(ModelError, match=message):
        call(drawing)
    after = _now(drawing)
    assert drawing.session.model_version == version
    np.testing.assert_array_equal(after.fixed, before.fixed)
    np.testing.assert_array_equal(after.masses, before.masses)
    np.testing.assert_array_equal(after.springs_stiffness, before.springs_stiffness)


def test_selection_edits_change_every_selected_item_in_one_undo_step(drawing):
    drawing.create("grid", nx=4, ny=4)
    corners = [0, 3, 12, 15]
    steps = drawing.session.undo_steps
    drawing.fix(corners)
    drawing.set_mass([5, 6], 2.5)
    drawing.set_load([5, 6], [0.0, 0.0, -3.0])
    inner = springs_between(_now(drawing), [5, 6, 9, 10])
    assert len(inner) == 4
    drawing.set_stiffness(inner, 77.0)
    drawing.set_rest_length(inner, 0.8)
    drawing.set_group(inner, "ring")
    m = _now(drawing)
    assert np.flatnonzero(m.fixed.all(axis=1)).tolist() == corners
    np.testing.assert_allclose(m.masses[[5, 6]], 2.5)
    np.testing.assert_allclose(m.loads[[5, 6]], [[0, 0, -3.0]] * 2)
    np.testing.assert_allclose(m.springs_stiffness[inner], 77.0)
    np.testing.assert_allclose(m.springs_rest_lengths[inner], 0.8)
    assert set(m.springs_groups[inner]) == {"ring"}
    assert drawing.session.undo_steps == steps + 6
    drawing.release([0, 3])
    assert np.flatnonzero(_now(drawing).fixed.all(axis=1)).tolist() == [12, 15]
