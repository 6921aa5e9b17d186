"""The viewer's array work: force colours, picking by click ray, decimation, framing.

Oracles are geometric constructions (a ray through a known point must pick
it) and the sign convention of the analysis (+ tension).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.analysis import springs_forces, standing_positions
from funicular.examples import chain, grid
from funicular.io.result import result_document
from funicular.live import scene
from funicular.solvers.static import solve


def test_tension_compression_and_slack_get_distinct_colours():
    colors = scene.springs_colors(np.array([5.0, -5.0, 0.0, 0.5, -0.5]), scale=5.0)
    assert tuple(colors[0]) == scene.TENSION_COLOR
    assert tuple(colors[1]) == scene.COMPRESSION_COLOR
    assert tuple(colors[2]) == scene.SLACK_COLOR
    # Red dominates tension, blue compression, at every force level.
    assert colors[3, 0] > colors[3, 2] and colors[4, 2] > colors[4, 0]
    # A smaller force is paler (closer to white) than a larger one.
    assert colors[3].astype(int).sum() > colors[0].astype(int).sum()


def test_all_slack_is_all_grey():
    colors = scene.springs_colors(np.zeros(4))
    assert (colors == np.array(scene.SLACK_COLOR, np.uint8)).all()
    assert scene.springs_colors(np.zeros(0)).shape == (0, 3)


def test_hanging_chain_is_all_tension_and_standing_display_flips_it():
    model = chain(10, stiffness=1e5)
    r = solve(model)
    forces = springs_forces(model, r.positions)
    assert (forces > 0).all()
    hanging = scene.springs_colors(forces)
    assert (hanging == np.array(scene.TENSION_COLOR, np.uint8)).all(axis=1).any()  # the peak
    standing = scene.springs_colors(-forces)
    assert (hanging[:, 0] > hanging[:, 2]).all() and (standing[:, 2] > standing[:, 0]).all()
    shown = scene.display_positions(model, r.positions, standing=True)
    np.testing.assert_allclose(shown, standing_positions(model, r.positions))
    assert shown[:, 2].max() > 0 > r.positions[:, 2].min()


@settings(max_examples=40, deadline=None)
@given(
    target=st.integers(0, 24),
    eye=st.tuples(*[st.floats(-30, 30, allow_nan=False)] * 2, st.floats(5, 40)),
)
def test_a_ray_through_a_particle_picks_that_particle(target, eye):
    positions = grid(5, inset=1).positions
    origin = np.array(eye)
    direction = positions[target] - origin
    assert scene.pick_particle(origin, direction, positions) == target


def test_a_ray_that_misses_everything_picks_nothing():
    positions = grid(5, inset=1).positions
    assert scene.pick_particle((2, 2, 10), (0, 1, 0), positions) is None  # parallel, above
    assert scene.pick_particle((2, 2, 10), (0, 0, 1), positions) is None  # pointing away
    ends = grid(5, inset=1).springs_ends
    assert scene.pick_spring((2, 2, 10), (0, 0, 1), positions, ends) is None


def test_a_ray_through_the_middle_of_a_spring_picks_that_spring():
    model = grid(5, inset=1)
    p, ends = model.positions, model.springs_ends
    for s in (0, 7, 21, 39):
        mid = 0.5 * (p[ends[s, 0]] + p[ends[s, 1]])
        origin = mid + np.array([0.3, -0.2, 10.0])
        assert scene.pick_spring(origin, mid - origin, p, ends) == s
        # ... and no particle (the middle is half a spacing away from both ends).
        assert scene.pick_particle(origin, mid - origin, p) is None


def test_pick_rejects_a_zero_direction():
    with pytest.raises(ValueError, match="non-zero direction"):
        scene.pick_particle((0, 0, 1), (0, 0, 0), np.zeros((1, 3)))


@given(count=st.integers(0, 10_000), budget=st.integers(1, 5000))
@settings(max_examples=60, deadline=None)
def test_decimation_keeps_at_most_the_budget_evenly(count, budget):
    idx = scene.decimation(count, budget)
    assert len(idx) == count if count <= budget else len(idx) <= budget
    assert len(np.unique(idx)) == len(idx) and (idx < max(count, 1)).all()
    if count and count > budget:
        steps = np.diff(idx)
        assert len(set(steps.tolist())) <= 1  # even stride


def test_segments_are_the_spring_end_points():
    model = grid(4, inset=1)
    seg = scene.springs_segments(model.positions, model.springs_ends)
    assert seg.shape == (model.n_springs, 2, 3) and seg.dtype == np.float32
    np.testing.assert_array_equal(seg[5, 1], model.positions[model.springs_ends[5, 1]])


def test_camera_framing_looks_at_the_middle_from_far_enough():
    positions = grid(11, inset=2).positions
    eye, target = scene.camera_framing(positions)
    np.testing.assert_allclose(target, [5.0, 5.0, 0.0])
    radius = np.linalg.norm(np.ptp(positions, axis=0)) / 2
    assert np.linalg.norm(eye - target) > 1.5 * radius


def test_quads_become_two_triangles_each():
    model = grid(4, inset=1)
    tris = scene.surface_triangles(model.faces)
    assert tris.shape == (2 * len(model.faces), 3)
    assert set(np.unique(tris)) <= set(range(model.n_particles))


def test_live_result_is_a_valid_result_document_in_equilibrium():
    model = chain(8, stiffness=1e5)
    r = solve(model)
    live = scene.live_result(model, r.positions, settled=True, steps=12, time=0.4)
    doc = result_document(model, live)
    assert doc["converged"] is True and doc["iterations"] == 12
    assert doc["relative_residual"] < 1e-8
    assert "live session at t = 0.4 s after 12 steps (settled)" == doc["reason"]
    np.testing.assert_allclose([s["force"] for s in doc["springs"]], r.forces, rtol=1e-9)
    reactions = np.array([p["reaction"] for p in doc["particles"]])
    np.testing.assert_allclose(
        reactions.sum(axis=0) + model.external_forces.sum(axis=0), 0, atol=1e-8
    )
