"""Reciprocal force diagrams: polygons close, segments are the member forces, Bow's labels agree."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import Model, ModelError, solve
from funicular.analysis import particles_reactions
from funicular.examples import build, three_bar
from funicular.plots.statics import plot_statics
from funicular.statics.graphic import force_diagram, space_name


def _check_diagram(model, positions, fd, rel=1e-9):
    """Every segment is its force vector; every particle's polygon is its incident forces."""
    x = positions
    axes = list(fd.axes)
    scale = float(np.abs(fd.forces).max()) or 1.0
    ends = model.springs_ends
    # member segments: parallel to the member, as long as its force
    for s, (i, j) in enumerate(ends):
        left, right = fd.member_spaces[s]
        seg = fd.points[right] - fd.points[left]
        u = (x[j] - x[i])[axes]
        u = u / np.linalg.norm(u)
        assert np.linalg.norm(seg - fd.forces[s] * u) <= rel * scale
    np.testing.assert_allclose(fd.segment_lengths, np.abs(fd.forces), atol=rel * scale)
    # each particle: its spaces read clockwise, consecutive pairs are its members / force
    external = (model.external_forces + particles_reactions(model, x))[:, axes]
    for i, ring in enumerate(fd.polygons):
        incident = {tuple(sorted(fd.member_spaces[s])) for s in np.flatnonzero((ends == i).any(1))}
        incident |= {tuple(sorted(e["spaces"])) for e in fd.externals if e["particle"] == i}
        pairs = {tuple(sorted((ring[k], ring[(k + 1) % len(ring)]))) for k in range(len(ring))}
        assert pairs == incident
        # the polygon of particle i closes: the forces it stands for sum to zero
        forces = np.zeros(2)
        for s in np.flatnonzero((ends == i).any(1)):
            j = ends[s, 1] if ends[s, 0] == i else ends[s, 0]
            u = (x[j] - x[i])[axes]
            forces += fd.forces[s] * u / np.linalg.norm(u)
        forces += external[i]
        assert np.linalg.norm(forces) <= rel * max(scale, 1.0)
    assert fd.closure <= rel * scale


def test_three_bar_segments_equal_bar_forces_with_the_papers_labels():
    model = three_bar()
    r = solve(model, tolerance=1e-12)
    fd = force_diagram(model, r.positions)
    _check_diagram(model, r.positions, fd)
    assert fd.member_labels == ["BC", "CD", "AD"] == [str(g) for g in model.springs_groups]
    load = next(e for e in fd.externals if e["particle"] == 0)
    assert load["label"] == "AB"
    a, b = fd.spaces.index("A"), fd.spaces.index("B")
    np.testing.assert_allclose(fd.points[b] - fd.points[a], [0.0, -10.0], atol=1e-12)
    # the paper: the elastic solution has the largest force in CD, the smallest in AD, all tension
    f = dict(zip(fd.member_labels, fd.forces, strict=True))
    assert f["CD"] > f["BC"] > f["AD"] > 0


def test_self_stressed_three_bar_moves_only_c_and_d():
    plain = three_bar()
    stressed = three_bar(cd_extra_length=0.002)
    fd0 = force_diagram(plain, solve(plain, tolerance=1e-12).positions)
    r1 = solve(stressed, tolerance=1e-12)
    fd1 = force_diagram(stressed, r1.positions)
    _check_diagram(stressed, r1.positions, fd1)
    assert fd1.spaces == fd0.spaces == ["A", "B", "C", "D"]
    for name in "AB":
        k = fd0.spaces.index(name)
        np.testing.assert_allclose(fd1.points[k], fd0.points[k], atol=1e-12)
    for name in "CD":
        k = fd0.spaces.index(name)
        assert np.linalg.norm(fd1.points[k] - fd0.points[k]) > 1.0
    f0 = dict(zip(fd0.member_labels, fd0.forces, strict=True))
    f1 = dict(zip(fd1.member_labels, fd1.forces, strict=True))
    assert f1["CD"] < 0 and f1["BC"] > f0["BC"] and f1["AD"] > f0["AD"]


def test_combined_chains_force_diagram_closes_at_every_node():
    model = build("chains")
    r = solve(model, tolerance=1e-12)
    fd = force_diagram(model, r.positions)
    _check_diagram(model, r.positions, fd)
    # external spaces lettered clockwise: consecutive external forces share a letter
    labels = len(fd.externals)
    assert len(set(map(tuple, (sorted(e["spaces"]) for e in fd.externals)))) == labels
    assert len(fd.spaces) == len(set(fd.spaces))


def test_bow_letters_continue_past_z():
    assert [space_name(k) for k in (0, 25, 26, 27, 51, 52)] == ["A", "Z", "AA", "AB", "AZ", "BA"]


@settings(max_examples=25, deadline=None)
@given(
    xs=st.lists(st.floats(-3, 3), min_size=2, max_size=5, unique=True),
    ea=st.floats(1e3, 1e6),
    load=st.floats(0.5, 50.0),
    angle=st.floats(-0.6, 0.6),
)
def test_fans_of_bars_have_closing_force_polygons(xs, ea, load, angle):
    xs = sorted(xs)
    if min(np.diff(xs)) < 0.2:
        return
    n = len(xs)
    positions = [[0.0, 0.0, 0.0]] + [[x, 0.0, 2.0] for x in xs]
    fixed = [[False, True, False]] + [[True, True, True]] * n
    loads = [[load * np.sin(angle), 0.0, -load * np.cos(angle)]] + [[0.0, 0.0, 0.0]] * n
    model = Model(
        positions=positions,
        masses=[0.0] * (n + 1),
        fixed=fixed,
        loads=loads,
        springs_ends=[[k + 1, 0] for k in range(n)],
        springs_EA=[ea] * n,
        gravity=(0, 0, 0),
    )
    r = solve(model, tolerance=1e-11)
    assert r.converged or r.roundoff_limited, r.reason
    fd = force_diagram(model, r.positions)
    _check_diagram(model, r.positions, fd, rel=1e-8)


def test_crossing_members_and_spatial_networks_have_no_diagram():
    crossing = Model(
        positions=[[0, 0, 0], [2, 0, 2], [0, 0, 2], [2, 0, 0]],
        fixed=[[1, 1, 1], [1, 1, 1], [1, 1, 1], [1, 1, 1]],
        springs_ends=[[0, 1], [2, 3]],
        springs_stiffness=[1.0, 1.0],
    )
    with pytest.raises(ModelError, match="members 0 and 1 cross"):
        force_diagram(crossing)
    grid = build("grid-25", n=4, inset=0)
    with pytest.raises(ModelError, match="needs a planar network"):
        force_diagram(grid, grid.positions + np.random.default_rng(1).normal(0, 0.1, (16, 3)))


def test_figure_shows_both_polygons(tmp_path):
    plain, stressed = three_bar(), three_bar(cd_extra_length=0.002)
    fd0 = force_diagram(plain, solve(plain).positions)
    fd1 = force_diagram(stressed, solve(stressed).positions)
    fig = plot_statics(fd0, tmp_path / "fig4.png", overlays=[fd1], title="three bars")
    texts = [t.get_text().strip() for ax in fig.axes for t in ax.texts]
    assert {"a", "b", "c", "d", "c'", "d'"} <= set(texts)
    assert "a'" not in texts and "b'" not in texts
    assert (tmp_path / "fig4.png").stat().st_size > 1000
