"""The viewer without a browser: GUI callbacks become session edits.

Each test drives the same handles a browser drives (assigning a GUI value or
pressing a button runs the callbacks the page's messages run) and checks the
session's model and form; websocket clients stand in for browser tabs.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

viser = pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")

from funicular.examples import chain, grid  # noqa: E402 - after the importorskip
from funicular.io.model_file import model_document, read_model, write_model  # noqa: E402
from funicular.io.result import _from_result_document  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from live_page import Tab, app_fixture, connected  # noqa: E402
from live_page import wait as _wait  # noqa: E402

app = app_fixture(lambda: grid(6, inset=1))


def _press(button):
    button.value = True  # what a click in the page does


def test_gravity_slider_sets_the_session_gravity(app):
    app.panels.loads.gravity_slider.value = 20.0
    np.testing.assert_allclose(app.session.model.gravity, [0.0, 0.0, -20.0])
    assert app.messages[-1] == "gravity 20"


def test_length_scale_scales_every_rest_length_from_the_start(app):
    start = app.session.model.springs_rest_lengths.copy()
    app.panels.loads.length_slider.value = 1.5
    app.panels.loads.length_slider.value = 1.2  # relative to the start, not to the last value
    np.testing.assert_allclose(app.session.model.springs_rest_lengths, 1.2 * start)


def test_stiffness_scale_and_damping_and_drag_reach_the_session(app):
    k0 = app.session.model.springs_k.copy()
    app.panels.loads.stiffness_number.value = 3.0
    np.testing.assert_allclose(app.session.model.springs_k, 3.0 * k0)
    app.panels.loads.drag_number.value = 0.5
    app.panels.loads.damping_number.value = 2.0
    assert app.messages[-2:] == ["drag 0.5", "damping 2"]


def test_click_selects_then_fix_release_load_and_mass_apply_to_that_particle(app):
    model = app.session.model
    target = 14
    origin = model.positions[target] + np.array([0.0, 0.0, 20.0])
    app.selection.click(origin, model.positions[target] - origin)
    assert app.selection.particles == [target]
    assert (
        not app.panels.selection.fix_boxes[0].disabled
        and "particle **14**" in app.panels.selection.selection_md.content
    )
    app.panels.selection.fix_boxes[2].value = True
    assert app.session.model.fixed[target].tolist() == [False, False, True]
    app.panels.selection.fix_boxes[2].value = False
    assert not app.session.model.fixed[target].any()
    app.panels.selection.load_text.value = "1, 2, -3"
    _press(app.panels.selection.load_button)
    np.testing.assert_allclose(app.session.model.loads[target], [1, 2, -3])
    app.panels.selection.mass_number.value = 4.5
    _press(app.panels.selection.mass_button)
    assert app.session.model.masses[target] == 4.5


def test_a_spring_is_selected_edited_and_deleted(app):
    model = app.session.model
    s = 3
    a, b = model.positions[model.springs_ends[s]]
    mid = 0.5 * (a + b)
    origin = mid + np.array([0.0, 0.0, 15.0])
    app.selection.click(origin, mid - origin)
    assert app.selection.spring == s and app.selection.particles == []
    app.panels.selection.rest_number.value = 0.8
    _press(app.panels.selection.rest_button)
    assert app.session.model.springs_rest_lengths[s] == pytest.approx(0.8)
    app.panels.selection.k_number.value = 123.0
    _press(app.panels.selection.k_button)
    assert app.session.model.springs_k[s] == pytest.approx(123.0)
    m = app.session.model.n_springs
    _press(app.panels.selection.delete_button)
    assert app.session.model.n_springs == m - 1 and app.selection.spring is None


def test_two_picked_particles_are_connected_by_a_new_spring(app):
    m = app.session.model.n_springs
    app.selection.select(0)
    app.selection.select(35, add=True)
    assert not app.panels.selection.connect_button.disabled
    _press(app.panels.selection.connect_button)
    model = app.session.model
    assert model.n_springs == m + 1
    assert sorted(model.springs_ends[-1].tolist()) == [0, 35]
    np.testing.assert_allclose(
        model.springs_rest_lengths[-1], np.linalg.norm(model.positions[35] - model.positions[0])
    )


@pytest.mark.parametrize(
    "action, message",
    [
        ("load", "the load on particle 7 must be three numbers"),
        ("stiffness", "stiffness of spring 2"),
        ("self_spring", "spring added between 7 and 7"),
        ("mass", "mass of particle 7"),
    ],
)
def test_bad_input_is_reported_and_changes_nothing(app, action, message):
    before = model_document(app.session.model)
    version = app.session.model.n_springs
    if action == "load":
        app.selection.select(7)
        app.panels.selection.load_text.value = "one, two, three"
        _press(app.panels.selection.load_button)
    elif action == "stiffness":
        app.selection.select(None, spring=2)
        app.panels.selection.k_number.value = -5.0
        _press(app.panels.selection.k_button)
    elif action == "self_spring":
        app.selection.select(7)
        app.selection.select(7, add=True)
        _press(app.panels.selection.connect_button)
    else:
        app.selection.select(7)
        app.panels.selection.mass_number.value = -1.0
        _press(app.panels.selection.mass_button)
    assert app.messages[-1].startswith("error: ") and message in app.messages[-1]
    assert app.message_md.content.startswith("**Not applied:**")
    app.session.flush()
    assert model_document(app.session.model) == before and app.session.model.n_springs == version


def test_pause_stops_time_and_play_resumes_it(app):
    _press(app.panels.run.play_button)  # the app was opened paused: Play
    assert _wait(lambda: app.session.time > 0.1)
    _press(app.panels.run.play_button)  # Pause: returns once the step in progress ended
    assert app.panels.run.play_button.label == "Play" and app.session.paused
    t, steps = app.session.time, app.session.steps
    app.panels.loads.gravity_slider.value = 12.0  # an edit wakes the paused thread ...
    app.session.flush()  # ... which applies it, and takes no step
    np.testing.assert_allclose(app.session.model.gravity, [0.0, 0.0, -12.0])
    assert app.session.time == t and app.session.steps == steps
    _press(app.panels.run.play_button)
    assert _wait(lambda: app.session.time > t)


def test_reset_restores_the_start_and_the_controls(app):
    start = app.session.model.positions.copy()
    app.panels.loads.gravity_slider.value = 25.0
    for _ in range(3):
        _press(app.panels.run.step_button)
    assert not np.allclose(app.current_positions(), start)
    _press(app.panels.run.reset_button)
    app.session.flush()
    np.testing.assert_allclose(app.current_positions(), start)
    np.testing.assert_allclose(app.session.model.gravity, [0.0, 0.0, -9.81])
    assert app.panels.loads.gravity_slider.value == pytest.approx(9.81)


def test_solve_now_reaches_static_equilibrium(app):
    _press(app.panels.run.solve_button)
    app.session.flush()
    assert app.status()["balance"] < 1e-6


def test_downloads_are_a_result_file_and_a_model_file(app):
    _press(app.panels.run.step_button)
    model, positions, doc = _from_result_document(json.loads(app.files.download_result()))
    assert model.n_particles == app.session.model.n_particles
    np.testing.assert_allclose(positions, app.current_positions())
    assert "live session" in doc["reason"]
    saved = json.loads(app.files.download_model())
    assert saved == model_document(app.session.model)


def test_save_writes_the_edited_model_to_its_file(tmp_path):
    path = tmp_path / "net.json"
    write_model(path, chain(6))

    with LiveApp(read_model(path), port=0, start=False, source=path) as live:
        live.selection.select(3)
        live.panels.selection.mass_number.value = 9.0
        _press(live.panels.selection.mass_button)
        _press(live.panels.model.save_button)
    assert read_model(path).masses[3] == 9.0


def test_the_example_dropdown_opens_another_model(app):
    app.panels.model.model_dd.value = "chain-40"
    assert (app.session.model.n_particles, app.session.model.n_springs) == (42, 41)
    assert app.messages[-1] == "opened example chain-40"


def test_an_uploaded_model_file_opens_and_a_broken_one_is_reported(app):
    from viser import UploadedFile

    doc = json.dumps(model_document(chain(5))).encode()
    app.files.open_upload(UploadedFile("five.json", doc))
    assert app.session.model.n_springs == 5
    app.files.open_upload(UploadedFile("broken.json", b"{not json"))
    assert "opening broken.json: not a JSON file" in app.messages[-1]
    assert app.session.model.n_springs == 5


def test_standing_toggle_draws_the_inverted_form(app):
    app.session.solve_static()
    app.session.flush()
    app.panels.view.standing_box.value = True
    assert app.standing
    shown = app.publisher.last_shown
    assert shown[:, 2].max() > 0.1 and app.current_positions()[:, 2].max() < 1e-9
    # the status reads the form drawn: the vault's crown, not the hanging form's low point
    app.panels.status.update(force=True)
    assert (
        f"highest point {shown[:, 2].max():.4g} (standing)" in app.panels.status.status_md.content
    )
    app.panels.view.standing_box.value = False
    app.panels.status.update(force=True)
    low = app.current_positions()[:, 2].min()
    assert f"lowest point {low:.4g} · " in app.panels.status.status_md.content


def test_two_clients_at_once_and_a_disconnect_leaves_the_session_running():
    with LiveApp(grid(8, inset=1), port=0) as live:
        tabs = [Tab(live.port), Tab(live.port)]
        for tab in tabs:
            tab.start()
        assert _wait(lambda: tabs[0].count > 5 and tabs[1].count > 5)
        assert connected(live) == 2
        tabs[0].close()  # the first tab goes away mid-stream
        assert _wait(lambda: connected(live) == 1)
        t, seen = live.session.time, tabs[1].count
        assert _wait(lambda: live.session.time > t + 0.2 and tabs[1].count > seen + 5)
        assert live.session.running
        tabs[1].close()


def test_export_downloads_the_current_form_in_the_chosen_format(app):
    _press(app.panels.run.solve_button)
    app.session.flush()
    files = app.files.download_export("obj")
    ((name, data),) = files.items()
    assert name.endswith(".obj")
    vertices = [line for line in data.decode().splitlines() if line.startswith("v ")]
    assert len(vertices) == app.session.model.n_particles
    lowest = min(float(v.split()[3]) for v in vertices)
    assert lowest == pytest.approx(app.current_positions()[:, 2].min(), abs=1e-6)
    assert len(app.files.download_export("csv")) == 2  # springs and particles tables
    assert app.files.download_export("no-such-format") == {}
    assert "unknown export format 'no-such-format'" in app.messages[-1]


def test_dragging_the_gizmo_moves_the_support_and_the_net_follows(app):
    from types import SimpleNamespace

    model = app.session.model
    support = int(np.flatnonzero(model.fixed.all(axis=1))[0])
    app.selection.select(support)
    assert app.selection.gizmo.visible
    np.testing.assert_allclose(app.selection.gizmo.position, app.current_positions()[support])
    neighbours = np.unique(model.springs_ends[(model.springs_ends == support).any(axis=1)])
    neighbours = neighbours[neighbours != support]
    before = app.current_positions()[neighbours, 2].copy()
    target = app.current_positions()[support] + np.array([0.0, 0.0, 2.0])
    for phase in ("start", "update", "end"):
        app.selection.gizmo.position = tuple(target)
        app.selection.on_gizmo(
            SimpleNamespace(phase=phase, client=None, target=app.selection.gizmo)
        )
    np.testing.assert_allclose(app.current_positions()[support], target)
    for _ in range(5):
        _press(app.panels.run.step_button)
    assert (app.current_positions()[neighbours, 2] > before + 0.1).all()


def test_gizmo_updates_the_session_has_not_caught_up_with_are_coalesced(app):
    from types import SimpleNamespace

    model = app.session.model
    support = int(np.flatnonzero(model.fixed.all(axis=1))[0])
    home = app.current_positions()[support].copy()
    app.selection.select(support)
    app.session.move_support(support, tuple(home))  # an edit still queued: the session is busy
    assert app.session.pending == 1
    for dz in (0.5, 1.0, 1.5):
        app.selection.gizmo.position = tuple(home + [0.0, 0.0, dz])
        app.selection.on_gizmo(
            SimpleNamespace(phase="update", client=None, target=app.selection.gizmo)
        )
    assert app.session.pending == 1  # the three updates wait as one
    app.session.flush()
    app.selection.send_gizmo_target()
    np.testing.assert_allclose(app.current_positions()[support], home + [0.0, 0.0, 1.5])
    app.session.move_support(support, tuple(home))
    app.selection.gizmo.position = tuple(home + [0.0, 0.0, 3.0])
    app.selection.on_gizmo(SimpleNamespace(phase="end", client=None, target=app.selection.gizmo))
    np.testing.assert_allclose(app.current_positions()[support], home + [0.0, 0.0, 3.0])


def test_stop_waits_for_the_session_a_bounded_time():
    live = LiveApp(grid(4, inset=1), port=0, start=True, stop_timeout=3.0)
    session, asked = live.session, []
    real_stop = session.stop

    def stop(timeout=None):
        asked.append(timeout)
        return real_stop(timeout=timeout)

    session.stop = stop
    assert live.stop() is True
    assert len(asked) == 1 and 0 < asked[0] <= 3.0  # what is left of the one deadline
    assert not session.running and not session.paused


def test_a_session_that_does_not_stop_is_given_up_on_and_the_server_still_stops():
    import socket
    import threading

    live = LiveApp(grid(4, inset=1), port=0, start=True, stop_timeout=1.0)
    gate, inside = threading.Event(), threading.Event()

    def hold(frame):  # the session's thread, stuck in a frame callback
        inside.set()
        gate.wait(120)

    live.session.subscribe(hold, rate=1000.0)
    port = live.port

    def refused():
        try:
            socket.create_connection(("127.0.0.1", port), timeout=5).close()
        except ConnectionRefusedError:
            return True
        return False

    try:
        assert _wait(inside.is_set)
        assert live.stop() is False  # the deadline passed with the session still stepping
        assert _wait(refused)  # the server was stopped all the same
    finally:
        gate.set()
    assert _wait(lambda: not live.session.running)


def test_the_standing_datum_field_sets_the_ground_of_the_standing_view(app):
    app.session.solve_static()
    app.session.flush()
    view = app.panels.view
    view.standing_box.value = True
    hanging = app.current_positions()
    view.datum_text.value = "2.5"
    assert app.standing_datum == 2.5
    np.testing.assert_allclose(app.publisher.last_shown[:, 2], 5.0 - hanging[:, 2], atol=1e-12)
    view.datum_text.value = "high"  # refused: the field shows the datum in use again
    assert app.standing_datum == 2.5 and view.datum_text.value == "2.5"
    assert "standing datum: 'high' is not a number" in app.messages[-1]
    view.datum_text.value = ""  # back to the highest support's level
    assert app.standing_datum is None
    top = hanging[app.session.model.fixed.all(axis=1), 2].max()
    np.testing.assert_allclose(app.publisher.last_shown[:, 2], 2 * top - hanging[:, 2], atol=1e-12)
