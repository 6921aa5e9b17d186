"""The Draw and Goals folders without a browser: each widget's callback reaches the
session or the optimiser, a refused input changes nothing and says why in the page,
an optimisation survives the tab that started it, and every tab sees one goal list."""

from __future__ import annotations

import json
import re
import threading
from types import SimpleNamespace

import numpy as np
import pytest

viser = pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")

from funicular.design import design_from_dict  # noqa: E402 - after the importorskip
from funicular.examples import grid  # noqa: E402
from funicular.io.model_file import model_document  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from live_page import Tab, app_fixture, connected, window_payload  # noqa: E402
from live_page import wait as _wait  # noqa: E402

CORNERS = [0, 9, 90, 99]
CENTRE = 44

app = app_fixture(lambda: grid(5, inset=1))


def _press(button):
    button.value = True  # what a click in the page does


def _grid(app, nx=10, ny=10, supports="none"):
    d = app.panels.draw
    d.net_dd.value = "grid"
    d.nx_number.value, d.ny_number.value = nx, ny
    d.supports_dd.value = supports
    _press(d.create_button)
    app.session.flush()


def _select(app, text):
    app.panels.draw.pick_text.value = text
    _press(app.panels.draw.pick_button)


def _hung(app):
    _grid(app)
    _select(app, ", ".join(map(str, CORNERS)))
    _press(app.panels.draw.fix_button)
    _press(app.panels.run.solve_button)
    app.session.flush()


def _refused(app, message):
    return app.messages[-1] == f"error: {message}" and app.message_md.content.startswith(
        "**Not applied:**"
    )


# ---------------------------------------------------------------------------- Draw
@pytest.mark.parametrize(
    ("net", "counts"),
    [("grid", (100, 180)), ("radial", (61, 120)), ("chain", (11, 10)), ("empty", (0, 0))],
)
def test_create_makes_the_net_the_panel_describes_in_one_undo_step(app, net, counts):
    before = app.session.model.n_particles
    app.panels.draw.net_dd.value = net
    _press(app.panels.draw.create_button)
    app.session.flush()
    m = app.session.model
    assert (m.n_particles, m.n_springs) == counts
    assert app.messages[-1] == f"new {net} net"
    _press(app.panels.run.undo_button)
    app.session.flush()
    assert app.session.model.n_particles == before


def test_a_bad_net_parameter_is_refused_and_the_model_stays(app):
    before = model_document(app.session.model)
    app.panels.draw.net_dd.value = "grid"
    app.panels.draw.spacing_number.value = -1.0
    _press(app.panels.draw.create_button)
    assert _refused(app, "new grid net: grid: spacing must be a finite number > 0, got -1.0")
    app.session.flush()
    assert model_document(app.session.model) == before


def test_the_four_corners_fixed_from_the_panel_hold_the_hanging_net(app):
    _hung(app)
    m, x = app.session.model, app.current_positions()
    assert (m.n_particles, m.n_springs, int(m.fixed.all(axis=1).sum())) == (100, 180, 4)
    assert np.flatnonzero(m.fixed.all(axis=1)).tolist() == CORNERS
    assert x[CENTRE, 2] < -1.0 and np.allclose(x[CORNERS, 2], 0.0)
    assert app.status()["balance"] < 1e-6


def test_clicks_on_the_plane_draw_a_polyline_from_the_selected_particle(app):
    app.panels.draw.net_dd.value = "empty"
    _press(app.panels.draw.create_button)
    d = app.panels.draw
    d.click_box.value = True
    d.plane_number.value = 2.0
    assert d.ground.visible
    for x in (0.0, 1.0, 2.0):
        app.selection.click([x, 0.0, 10.0], [0.0, 0.0, -1.0])
    app.session.flush()
    m = app.session.model
    np.testing.assert_allclose(m.positions, [[0, 0, 2], [1, 0, 2], [2, 0, 2]])
    assert m.springs_ends.tolist() == [[0, 1], [1, 2]]
    assert app.selection.particles == [2]
    app.selection.click([0.0, 0.0, 10.0], [1.0, 0.0, 0.0])  # parallel to the plane
    assert _refused(app, "the click ray runs parallel to the drawing plane z = 2")
    d.click_box.value = False
    app.selection.click([5.0, 5.0, 10.0], [0.0, 0.0, -1.0])
    assert app.session.model.n_particles == 3 and app.selection.particles == []


def test_draw_chain_subdivide_and_delete_reach_the_session(app):
    _hung(app)
    d = app.panels.draw
    _select(app, "0, 99")
    d.chain_number.value = 5
    _press(d.chain_button)
    app.session.flush()
    m = app.session.model
    assert (m.n_particles, m.n_springs) == (104, 185)
    assert app.messages[-1] == "chain of 5 between 0 and 99"
    app.selection.select(None, spring=0)
    d.subdivide_number.value = 3
    _press(d.subdivide_button)
    app.session.flush()
    assert (app.session.model.n_particles, app.session.model.n_springs) == (106, 187)
    app.selection.select(None, spring=1)
    _press(d.delete_button)
    app.session.flush()
    assert app.session.model.n_springs == 186
    _select(app, "104, 105")
    _press(d.delete_button)
    app.session.flush()
    assert (app.session.model.n_particles, app.session.model.n_springs) == (104, 183)


@pytest.mark.parametrize(
    ("act", "message"),
    [
        ("chain", "draw chain: pick two particles (click one, shift-click one)"),
        ("subdivide", "subdivide: select a spring first"),
        ("typed", "select: particles must be indices like '0, 9, 20-22', got 'a, b'"),
        ("range", "select: particle 100 does not exist (the model has 100 particles)"),
        ("fix", "0 particle(s) fixed: fix: no particles selected"),
        ("load", "the load must be three numbers like '0, 0, -5', got 'down'"),
        ("mass", "mass of 1 particle(s): particles 3: mass must be a finite number >= 0, got -2.0"),
        ("stiffness", "stiffness of 0 spring(s): set stiffness: no springs selected"),
    ],
)
def test_bad_drawing_input_is_refused_in_the_page_and_changes_nothing(app, act, message):
    _grid(app)
    d = app.panels.draw
    before, version = model_document(app.session.model), app.session.model_version
    if act == "chain":
        app.selection.select(3)
        _press(d.chain_button)
    elif act == "subdivide":
        _press(d.subdivide_button)
    elif act in ("typed", "range"):
        _select(app, "a, b" if act == "typed" else "5, 100")
    elif act == "fix":
        app.selection.select(None)
        _press(d.fix_button)
    elif act == "load":
        app.selection.select(3)
        d.load_text.value = "down"
        _press(d.load_button)
    elif act == "mass":
        app.selection.select(3)
        d.mass_number.value = -2.0
        _press(d.mass_button)
    else:
        app.selection.select(3)
        _press(d.k_button)
    assert _refused(app, message)
    app.session.flush()
    assert model_document(app.session.model) == before and app.session.model_version == version


def test_edits_of_several_selected_items_change_them_all_in_one_undo_step(app):
    _grid(app, 4, 4)
    d = app.panels.draw
    _select(app, "5, 6, 9, 10")
    assert d.count_md.content == "**4** particle(s), **4** spring(s) selected"
    steps = app.session.undo_steps
    d.mass_number.value = 3.0
    _press(d.mass_button)
    d.load_text.value = "0, 0, -2"
    _press(d.load_button)
    d.k_number.value = 55.0
    _press(d.k_button)
    d.rest_number.value = 0.9
    _press(d.rest_button)
    d.group_text.value = "ring"
    _press(d.group_button)
    _press(d.fix_button)
    app.session.flush()
    m = app.session.model
    inner = [s for s, (a, b) in enumerate(m.springs_ends) if {a, b} <= {5, 6, 9, 10}]
    np.testing.assert_allclose(m.masses[[5, 6, 9, 10]], 3.0)
    np.testing.assert_allclose(m.loads[[5, 6, 9, 10], 2], -2.0)
    np.testing.assert_allclose(m.springs_stiffness[inner], 55.0)
    np.testing.assert_allclose(m.springs_rest_lengths[inner], 0.9)
    assert set(m.springs_groups[inner]) == {"ring"} and m.fixed[[5, 6, 9, 10]].all()
    assert app.session.undo_steps == steps + 6
    _press(d.release_button)
    app.session.flush()
    assert not app.session.model.fixed.any()


def test_shift_click_and_a_box_add_to_the_selection(app):
    _grid(app, 4, 4)
    app.selection.select(0)
    app.selection.select(15, add=True)
    app.selection.select(3, add=True)
    assert app.selection.particles == [0, 15, 3]
    # a camera 10 above the grid's centre, looking down (+z of the camera is world -z)
    camera = SimpleNamespace(position=(1.5, 1.5, 10.0), wxyz=(0.0, 1.0, 0.0, 0.0), fov=1.0,
                             aspect=1.0)  # fmt: skip
    event = SimpleNamespace(client=SimpleNamespace(camera=camera), screen_min=(0.45, 0.45),
                            screen_max=(0.55, 0.55))  # fmt: skip
    app.publisher.last_shown = app.current_positions()
    app.selection.on_rect(event)
    assert sorted(app.selection.particles) == [0, 3, 5, 6, 9, 10, 15]


# ---------------------------------------------------------------------------- Goals
def test_every_goal_button_adds_its_goal_and_the_file_runs_as_funicular_optimize(app):
    _hung(app)
    g = app.panels.goals
    _select(app, str(CENTRE))
    g.height_number.value = -2.0
    _press(g.height_button)
    _press(g.here_button)
    _press(g.pin_button)
    app.selection.select(None, spring=5)
    g.force_number.value = 10.0
    _press(g.force_button)
    _press(g.length_button)
    _select(app, "0, 1, 2")
    _press(g.equal_force_button)
    _press(g.equal_length_button)
    _select(app, "0")
    g.reaction_number.value = 100.0
    _press(g.reaction_button)
    _press(g.load_path_button)
    g.tension_box.value = True
    g.low_text.value = "0.1"
    _press(g.allow_button)
    kinds = [row.entry["kind"] for row in g.board.goals]
    assert kinds == ["position", "position", "position", "force", "length", "equal_force",
                     "equal_length", "reaction", "load_path"]  # fmt: skip
    assert g.list_md.content.count("\n") == len(kinds)  # nine goals and the constraint
    doc = json.loads(g.download())
    design = design_from_dict(doc, app.session.model)
    assert len(design.goals) == 9 and len(design.constraints) == 1
    assert doc["parameters"] == [{"kind": "rest_length", "springs": "all", "min": 0.1}]
    g.goal_number.value, g.weight_number.value = 1, 5.0
    _press(g.weight_button)
    assert g.board.document()["goals"][0]["weight"] == 5.0
    _press(g.remove_button)
    assert len(g.board.goals) == 8


@pytest.mark.parametrize(
    ("act", "message"),
    [
        ("height", "target height: target height: select one or more particles first"),
        ("force", "target force: target force: springs: select one or more springs first"),
        (
            "reaction",
            "reaction: goal 1 (reaction): particle 44 is not restrained along z, "
            "so it has no reaction there",
        ),  # fmt: skip
        ("bound", "allow rest_length: min must be a number or blank, got 'low'"),
        ("remove", "remove goal: goal 3 is not in the list (it has 0 goals)"),
        ("optimise", "optimise: add a goal first"),
        (
            "upload",
            "opening goals g.json: not a JSON file (Expecting value: line 1 column 1 (char 0))",
        ),  # fmt: skip
        ("stop", "stop: the optimiser is not running"),
    ],
)
def test_bad_goal_input_is_refused_in_the_page_and_changes_nothing(app, act, message):
    _hung(app)
    g = app.panels.goals
    app.selection.select(None)
    before, version = g.board.document(), g.board.version
    if act == "height":
        _press(g.height_button)
    elif act == "force":
        _press(g.force_button)
    elif act == "reaction":
        _select(app, str(CENTRE))
        _press(g.reaction_button)
    elif act == "bound":
        g.low_text.value = "low"
        _press(g.allow_button)
    elif act == "remove":
        g.goal_number.value = 3
        _press(g.remove_button)
    elif act == "optimise":
        _press(g.optimise_button)
    elif act == "upload":
        g.open_upload(SimpleNamespace(name="g.json", content=b"not json"))
    else:
        _press(g.stop_button)
    assert _refused(app, message)
    assert g.board.document() == before and g.board.version == version
    assert not g.optimiser.running


def test_a_goals_file_opened_in_the_page_replaces_the_goal_list(app):
    _hung(app)
    g = app.panels.goals
    doc = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "rest_length", "springs": "all", "min": 0.1}],
        "goals": [{"kind": "position", "particles": [CENTRE], "axes": "z", "target": -1.0}],
    }
    g.open_upload(SimpleNamespace(name="g.json", content=json.dumps(doc).encode()))
    assert g.board.document()["goals"] == doc["goals"]
    assert app.messages[-1] == "goals from g.json"


def _height_goal(app, rise):
    g = app.panels.goals
    _select(app, str(CENTRE))
    target = float(app.current_positions()[CENTRE, 2]) + rise
    g.height_number.value = target
    _press(g.height_button)
    g.low_text.value, g.high_text.value = "0.05", "5"
    _press(g.allow_button)
    return target


def test_optimise_reaches_the_target_height_and_undo_brings_the_form_back(app):
    _hung(app)
    before = app.current_positions()
    target = _height_goal(app, 1.0)
    g = app.panels.goals
    _press(g.optimise_button)
    assert g.optimiser.wait(120) and g.optimiser.error is None
    app.session.flush()
    assert abs(app.current_positions()[CENTRE, 2] - target) <= g.board.tolerance
    assert g.list_md.content.startswith("1. height of particle 44")
    length = app.session.model.units["length"]
    met = re.search(
        rf"· met: ([0-9.e+-]+) {length} \(([0-9.e+-]+) % of the span\), "
        rf"within {g.board.tolerance:g} {length}",
        g.list_md.content,
    )
    assert met, g.list_md.content  # the error in its unit, its relative size, the tolerance
    span = float(
        np.ptp(app.session.model.positions[app.session.model.fixed.any(axis=1)], axis=0).max()
    )
    assert float(met.group(2)) == pytest.approx(
        100 * float(met.group(1)) / span, rel=0.06, abs=1e-9
    )
    g.met_number.value = 0.0  # a stricter tolerance: the same error is no longer "met"
    assert "· worst error " in g.list_md.content and "· met" not in g.list_md.content
    g.met_number.value = 0.5
    assert f"within 0.5 {length}" in g.list_md.content and g.board.tolerance == 0.5
    ghost = g.ghosts_handle
    g.draw_goals()
    assert ghost.visible and np.asarray(g.targets_handle.points)[0, 2] == pytest.approx(target)
    _press(app.panels.run.undo_button)
    app.session.flush()
    np.testing.assert_allclose(app.current_positions(), before, atol=1e-12)


def test_the_method_chosen_in_the_page_is_the_one_the_optimiser_runs(app):
    _hung(app)
    _height_goal(app, 0.5)
    g = app.panels.goals
    assert g.method_dd.value == "auto" and "method" not in g.board.document()["optimizer"]
    g.method_dd.value = "SLSQP"
    assert g.board.document()["optimizer"]["method"] == "SLSQP"
    assert app.messages[-1] == "the optimiser uses SLSQP"
    _press(g.optimise_button)
    assert g.optimiser.wait(120) and g.optimiser.error is None
    assert g.optimiser.result.method == "SLSQP"
    assert json.loads(g.download())["optimizer"]["method"] == "SLSQP"
    g.method_dd.value = "auto"
    assert "method" not in g.board.document()["optimizer"]
    assert app.messages[-1] == "the optimiser chooses its method"
    _press(g.optimise_button)
    assert g.optimiser.wait(120) and g.optimiser.result.method == "L-BFGS-B"
    # a goals file that names a method shows it in the page
    doc = json.loads(g.download())
    doc["optimizer"]["method"] = "trust-constr"
    g.open_upload(SimpleNamespace(name="g.json", content=json.dumps(doc).encode()))
    assert g.method_dd.value == "trust-constr"


def _slow_design(app):
    g = app.panels.goals
    _height_goal(app, 3.0)
    app.selection.select(None)
    _select(app, "0-99")
    g.force_number.value = 1.0
    _press(g.force_button)  # 180 force goals that cannot all hold: many iterations
    g.iterations_number.value = 60


def _tab(port, seen):
    """A websocket tab that keeps what it would draw (each window's msgpack) in ``seen``."""
    return Tab(port, lambda m: seen.append(window_payload(m) if isinstance(m, bytes) else b""))


def test_an_optimisation_goes_on_when_the_tab_that_started_it_closes():
    with LiveApp(grid(5, inset=1), port=0, start=True) as live:
        _hung(live)
        _slow_design(live)
        g = live.panels.goals
        gate, inside = threading.Event(), threading.Event()

        def hold(progress):  # keeps the run mid-way until the tab has gone
            if progress.running and not gate.is_set():
                inside.set()
                gate.wait(60)

        g.optimiser.subscribe(hold)
        seen: list = []
        tab = _tab(live.port, seen)
        tab.start()
        assert _wait(lambda: len(seen) > 3)
        _press(g.optimise_button)
        assert _wait(inside.is_set, 60)
        at = g.optimiser.progress.iteration
        assert connected(live) == 1
        tab.close()  # the tab goes away mid-run
        assert _wait(lambda: connected(live) == 0)
        assert g.optimiser.running and live.session.paused
        gate.set()
        assert _wait(lambda: not g.optimiser.running, 120)
        result = g.optimiser.result
        assert not result.stopped and result.iterations > at and g.optimiser.error is None
        assert result.loss < result.loss_initial
        assert _wait(lambda: not live.session.paused and live.session.running)


def test_two_tabs_see_the_same_goal_list():
    with LiveApp(grid(5, inset=1), port=0, start=False) as live:
        seen: list[list] = [[], []]
        tabs = [_tab(live.port, seen[k]) for k in range(2)]
        for t in tabs:
            t.start()
        assert _wait(lambda: seen[0] and seen[1])
        _select(live, "6")
        live.panels.goals.height_number.value = -0.25
        _press(live.panels.goals.height_button)
        shown = b"height of particle 6"
        assert _wait(lambda: all(any(shown in m for m in seen[k]) for k in range(2)))
        for t in tabs:
            t.close()
