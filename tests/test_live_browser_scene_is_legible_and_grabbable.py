"""End to end in headless Chromium: the scene can be read, and any particle grabbed.

A user's session in the page logs no console error; the legend names the
force scale with its numbers and unit and follows the standing view; the view
presets and *Frame model* fit the whole net into the canvas the docked panel
leaves free; a drag on the grab handle pins a free particle, moves it with
the pointer and releases it on mouse-up, as one undo step; a support's typed
coordinates move it; a grabbed support snaps to the drawing grid; the mirror
buttons add the mirror images to the selection.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")
playwright_api = pytest.importorskip(
    "playwright.sync_api", reason="browser tests need the 'live' extra (playwright)"
)

from funicular.examples import chain, grid  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from funicular.live.drawing import screen_points  # noqa: E402
from funicular.live.selection import _HANDLE_PIXELS as HANDLE_PIXELS  # noqa: E402
from live_page import chromium, press, retry, type_into, wait  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]

VIEWPORT = {"width": 1100, "height": 700}


@pytest.fixture(scope="module")
def browser():
    yield from chromium(playwright_api)


def _loaded_chain():
    model = chain(10, stiffness=200.0)
    loads = model.loads.copy()
    loads[3] = (0.0, 0.0, -40.0)
    return model.replace(loads=loads)


@pytest.fixture
def app():
    live = LiveApp(_loaded_chain(), port=0, start=False)
    yield live
    live.stop()


def _open(browser, live, messages=None):
    page = browser.new_page(viewport=VIEWPORT)
    if messages is not None:
        page.on("console", lambda m: messages.append((m.type, m.text)))
        page.on("pageerror", lambda e: messages.append(("error", str(e))))
    page.goto(live.url)
    page.get_by_role("button", name="Solve now").wait_for(timeout=60_000)
    assert wait(lambda: len(live.server.get_clients()) == 1)
    return page


def _canvas(page):
    return page.locator("canvas[data-engine^='three.js']").first


def _client(live):
    return next(iter(live.server.get_clients().values()))


def _on_screen(live, points):
    """(n, 2) screen fractions of ``points`` in the one tab's camera, and in front."""
    cam = _client(live).camera
    return screen_points(points, cam.position, cam.wxyz, cam.fov, cam.aspect)


def _click_particle(page, live, i, shift=False):
    """Click particle ``i`` where the tab's camera shows it; wait for it to be selected."""
    box = _canvas(page).bounding_box()

    def click():
        u, v = _on_screen(live, live.current_positions()[[i]])[0][0]
        _canvas(page).click(
            position={"x": u * box["width"], "y": v * box["height"]},
            modifiers=["Shift"] if shift else None,
        )

    assert retry(click, lambda: live.selection.particles[-1:] == [i])


def _press_z_arrow(page, live, i):
    """Press the mouse on the grab gizmo's z arrow at particle ``i``; the pixel pressed
    and the screen direction of +z there."""
    box = _canvas(page).bounding_box()
    p = live.current_positions()[i]
    uv, _ = _on_screen(live, np.array([p, p + [0.0, 0.0, 1e-3]]))
    xy = uv * [box["width"], box["height"]] + [box["x"], box["y"]]
    up = (xy[1] - xy[0]) / np.linalg.norm(xy[1] - xy[0])
    at = xy[0] + 0.7 * HANDLE_PIXELS * up  # along the arrow, clear of the plane squares
    page.mouse.move(*at)
    page.mouse.down()
    return at, up


def test_a_session_in_the_page_logs_no_console_error(browser, app):
    messages: list = []
    page = _open(browser, app, messages)
    _click_particle(page, app, 5)
    press(page, "Clear selection")
    assert wait(lambda: app.selection.particles == [])
    _click_particle(page, app, 0)
    page.get_by_text("View", exact=True).first.click()
    page.get_by_role("button", name="Top", exact=True).click()
    page.get_by_text("Standing (inverted)").first.click()
    assert wait(lambda: app.standing)
    press(page, "Frame model")
    press(page, "Clear selection")
    press(page, "Solve now")
    assert wait(lambda: app.session.pending == 0 and app.status()["balance"] < 1e-6)
    page.get_by_text("standing form").first.wait_for(timeout=60_000)
    page.reload()
    page.get_by_role("button", name="Solve now").wait_for(timeout=60_000)
    page.get_by_text("Member forces (kN)").first.wait_for(timeout=60_000)
    page.close()
    errors = [text for kind, text in messages if kind == "error"]
    assert errors == []
    assert any("Connected!" in text for _, text in messages)  # the log was listened to


def test_the_legend_names_the_scale_and_follows_the_standing_view(browser, app):
    app.session.solve_static()
    app.session.flush()
    app.publisher.publish_now()
    page = _open(browser, app)
    legend = page.get_by_text("Member forces (kN)").first
    legend.wait_for(timeout=60_000)
    tension = page.locator("[data-legend=tension]").first
    assert wait(lambda: float(tension.inner_text().lstrip("≥ ").replace(",", "")) > 0)
    page.get_by_text("hanging form").first.wait_for(timeout=60_000)
    page.get_by_text("point loads, the longest arrow 40 kN").first.wait_for(timeout=60_000)
    largest = app.status()["max_tension"]
    page.get_by_text("View", exact=True).first.click()
    page.get_by_text("Standing (inverted)").first.click()
    page.get_by_text("standing form").first.wait_for(timeout=60_000)
    # the standing form carries the tension of the hanging one as compression
    page.get_by_text(f"max compression {largest:,.4g} kN").first.wait_for(timeout=60_000)
    assert app.status()["max_compression"] == pytest.approx(largest)
    assert app.status()["max_tension"] == 0.0
    page.close()


def test_view_presets_and_frame_model_fit_the_net_into_the_free_canvas(browser, app):
    page = _open(browser, app)
    box = _canvas(page).bounding_box()
    # the panel is docked: the canvas is the window's width less the panel's
    assert box["width"] < VIEWPORT["width"] - 250
    page.get_by_text("View", exact=True).first.click()
    x = app.current_positions()
    for view in ("Top", "Front", "Side", "Iso"):
        page.get_by_role("button", name=view, exact=True).click()
        cam = _client(app).camera

        def fitted(cam=cam, view=view):
            sight = np.asarray(cam.look_at) - np.asarray(cam.position)
            sight /= np.linalg.norm(sight)
            want = {"Top": [0, 0, -1], "Front": [0, 1, 0], "Side": [-1, 0, 0]}.get(view)
            if want is not None and np.dot(sight, want) < 0.99:
                return False
            uv, ahead = _on_screen(app, x)
            return bool(ahead.all() and (uv > 0.0).all() and (uv < 1.0).all())

        assert wait(fitted), view
    press(page, "Frame model")
    page.close()


def test_dragging_the_handle_grabs_a_free_particle_and_lets_go_on_mouse_up(browser, app):
    page = _open(browser, app)
    _click_particle(page, app, 5)
    assert not app.session.model.fixed[5].any()
    assert wait(lambda: app.selection.gizmo.visible)
    start = app.current_positions()[5].copy()
    steps = app.session.undo_steps
    at, up = _press_z_arrow(page, app, 5)
    for k in range(1, 11):
        page.mouse.move(*(at + 8 * k * up))
    # held: pinned, and moved up with the pointer
    assert wait(lambda: app.session.model.fixed[5].all())
    assert wait(lambda: app.current_positions()[5, 2] > start[2] + 0.5)
    assert app.selection.grab is not None
    page.mouse.up()
    assert wait(lambda: app.selection.grabs == 1)
    assert wait(lambda: not app.session.model.fixed[5].any())  # released
    assert app.current_positions()[5, 2] > start[2] + 0.5
    assert app.session.undo_steps == steps + 1  # the whole drag is one step
    press(page, "Undo")
    assert wait(lambda: app.session.undo_steps == steps)
    assert not app.session.model.fixed[5].any()
    np.testing.assert_allclose(app.session.model.positions[5], start)
    page.close()


def test_a_support_moves_to_typed_coordinates_and_a_grab_snaps_to_the_grid(browser, app):
    page = _open(browser, app)
    _click_particle(page, app, 0)
    type_into(page, "Position (x, y, z)", "0.5, 0.25, 1")
    press(page, "Move support")
    assert wait(lambda: app.session.model.positions[0].tolist() == [0.5, 0.25, 1.0])
    type_into(page, "Position (x, y, z)", "0.5, up, 1")
    press(page, "Move support")
    page.get_by_text("must be three numbers").first.wait_for(timeout=60_000)
    assert app.session.model.positions[0].tolist() == [0.5, 0.25, 1.0]
    page.get_by_text("Snap to grid").first.click()
    assert wait(lambda: app.panels.selection.snap_step() == 0.5)
    at, up = _press_z_arrow(page, app, 0)
    for k in range(1, 9):
        page.mouse.move(*(at + 9 * k * up))
    page.mouse.up()
    assert wait(lambda: app.selection.grabs == 1)
    assert app.session.model.fixed[0].all()  # a support stays where it is dropped
    p = app.session.model.positions[0]
    assert p[2] >= 1.5  # lifted, and on the grid
    np.testing.assert_allclose(p / 0.5, np.round(p / 0.5), atol=1e-9)
    page.close()


def test_the_mirror_buttons_add_the_mirror_images_to_the_selection(browser):
    with LiveApp(grid(6, inset=1), port=0, start=False) as live:
        page = _open(browser, live)
        live.selection.select_many([7])  # a support near a corner
        page.get_by_role("button", name="x", exact=True).click()
        assert wait(lambda: sorted(live.selection.particles) == [7, 25])
        page.get_by_role("button", name="y", exact=True).click()
        assert wait(lambda: sorted(live.selection.particles) == [7, 10, 25, 28])
        live.selection.select_many([8])
        page.get_by_role("button", name="x and y", exact=True).click()
        assert wait(lambda: sorted(live.selection.particles) == [8, 27])
        page.close()


def test_an_empty_model_shows_the_ground_grid_and_logs_no_error(browser):
    from io import BytesIO

    from matplotlib.image import imread

    from funicular.examples.nets import empty_model

    with LiveApp(empty_model(), port=0, start=False) as live:
        assert live.panels.draw.ground.visible
        messages: list = []
        page = _open(browser, live, messages)
        box = _canvas(page).bounding_box()
        shown = {}

        def grid_drawn():
            image = (imread(BytesIO(page.screenshot())) * 255).astype(int)[..., :3]
            canvas = image[: int(box["height"]) - 200, 360 : int(box["width"])]  # no legend
            shown["drawn"] = (np.abs(canvas - 255).sum(axis=2) > 30).mean()
            return shown["drawn"] > 0.01

        assert wait(grid_drawn), f"{shown['drawn']:.2%} of the canvas drawn"
        page.close()
    assert [text for kind, text in messages if kind == "error"] == []
