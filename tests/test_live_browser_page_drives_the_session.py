"""End to end: headless Chromium on the viewer's page.

The page must load and show the controls, draw the net (the canvas is not
blank and shows tension red), and what a user does in it (typing a gravity or
a length scale, pressing Pause / Reset / Solve now, clicking the net, typing a
bad value) must reach the session: the tests read the form the server
reports, not the pixels.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")
playwright_api = pytest.importorskip(
    "playwright.sync_api", reason="browser tests need the 'live' extra (playwright)"
)

from funicular.examples import chain  # noqa: E402
from funicular.io.model_file import model_document  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from live_page import chromium, field, press, retry, type_into  # noqa: E402
from live_page import wait as _wait  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]

VIEWPORT = {"width": 1100, "height": 700}


@pytest.fixture(scope="module")
def browser():
    yield from chromium(playwright_api)


def _open(browser, app):
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(app.url)
    page.get_by_role("button", name="Solve now").wait_for(timeout=60_000)
    return page


def _lowest(app):
    return float(app.current_positions()[:, 2].min())


def _solved(app, page):
    """Press Solve now in the page; wait until the server reports static equilibrium."""
    before = app.session.model_version
    press(page, "Solve now")
    assert _wait(lambda: app.session.model_version > before and app.session.pending == 0)
    assert _wait(lambda: app.status()["balance"] < 1e-6)
    return _lowest(app)


@pytest.fixture
def paused_app():
    live = LiveApp(chain(10, stiffness=200.0), port=0, start=False)
    yield live
    live.stop()


@pytest.fixture
def running_app():
    live = LiveApp(chain(10, stiffness=200.0), port=0, start=True)
    yield live
    live.stop()


def test_page_loads_shows_the_controls_and_draws_the_net(browser, running_app):
    page = _open(browser, running_app)
    for label in ("Gravity", "Length scale", "Stiffness scale", "Damping", "Drag", "Integrator"):
        assert field(page, label).is_visible(), label
    for name in ("Pause", "Step", "Reset", "Undo", "Solve now"):
        assert page.get_by_role("button", name=name, exact=True).is_visible(), name
    page.get_by_text("particles ·").first.wait_for(timeout=60_000)
    assert _wait(lambda: running_app.session.time > 1.0)
    shown = {}

    def net_drawn():
        from io import BytesIO

        from matplotlib.image import imread

        image = (imread(BytesIO(page.screenshot())) * 255).astype(int)[:, :650, :3]  # canvas
        shown["drawn"] = (np.abs(image - image[5, 640]).sum(axis=2) > 60).mean()
        r, g, b = image[..., 0], image[..., 1], image[..., 2]
        shown["red"] = ((r > 150) & (g < 120) & (b < 120)).mean()
        return shown["drawn"] > 0.002 and shown["red"] > 0.0002

    # the page draws the frames as they come: wait for one with the net in it
    assert _wait(net_drawn), f"{shown['drawn']:.2%} of the canvas drawn, {shown['red']:.3%} red"
    page.close()


def test_gravity_typed_in_the_page_changes_the_reported_form(browser, running_app):
    page = _open(browser, running_app)
    low = _solved(running_app, page)
    type_into(page, "Gravity", "25")
    assert _wait(lambda: np.allclose(running_app.session.model.gravity, [0, 0, -25]))
    deeper = _solved(running_app, page)
    page.close()
    assert deeper < low - 0.05


def test_length_scale_typed_in_the_page_changes_the_reported_form(browser, running_app):
    page = _open(browser, running_app)
    low = _solved(running_app, page)
    rest = running_app.session.model.springs_rest_lengths.copy()
    type_into(page, "Length scale", "1.3")
    assert _wait(lambda: np.allclose(running_app.session.model.springs_rest_lengths, 1.3 * rest))
    deeper = _solved(running_app, page)
    page.close()
    assert deeper < low - 0.5


def test_pause_in_the_page_stops_time_and_play_restarts_it(browser, running_app):
    page = _open(browser, running_app)
    assert _wait(lambda: running_app.session.time > 0.2)
    press(page, "Pause")
    # "Play" shows once the session's pause returned: the step in progress has ended
    page.get_by_role("button", name="Play", exact=True).wait_for(timeout=60_000)
    assert running_app.session.paused
    t, steps = running_app.session.time, running_app.session.steps
    type_into(page, "Gravity", "11")  # an edit wakes the paused thread: no step follows
    assert _wait(lambda: np.allclose(running_app.session.model.gravity, [0, 0, -11]))
    assert running_app.session.time == t and running_app.session.steps == steps
    page.get_by_text("paused ·").first.wait_for(timeout=60_000)
    press(page, "Play")
    assert _wait(lambda: running_app.session.time > t + 0.1)
    page.close()


def test_reset_in_the_page_restores_the_start(browser, running_app):
    page = _open(browser, running_app)
    start = running_app.session.model.positions.copy()
    type_into(page, "Gravity", "20")
    assert _wait(lambda: _lowest(running_app) < -1.0)
    press(page, "Reset")
    assert _wait(lambda: np.allclose(running_app.session.model.gravity, [0, 0, -9.81]))
    assert _wait(lambda: field(page, "Gravity").input_value() == "9.81")
    press(page, "Pause")
    assert _wait(lambda: not running_app.session.running)
    # Reset put the particles back at rest where they were drawn, at t = 0 (since then
    # the session has stepped until the chain settled again)
    resets = [when for _, when, name in running_app.session.log if name == "reset"]
    assert resets == [0.0]
    press(page, "Reset")
    assert _wait(lambda: running_app.session.pending == 0 and running_app.session.time == 0.0)
    np.testing.assert_allclose(running_app.current_positions(), start)
    page.close()


def _click_center(page, shift=False):
    canvas = page.locator("canvas[data-engine^='three.js']").first
    box = canvas.bounding_box()
    canvas.click(
        position={"x": box["width"] / 2, "y": box["height"] / 2},
        modifiers=["Shift"] if shift else None,
    )


def test_clicking_the_net_selects_the_particle_under_the_pointer(browser, paused_app):
    page = _open(browser, paused_app)
    # the straight chain's middle particle is at the view's centre, once the tab is framed
    assert retry(lambda: _click_center(page), lambda: paused_app.selection.particles == [5])
    page.get_by_text("particle 5").first.wait_for(timeout=60_000)
    type_into(page, "Load (fx, fy, fz)", "0, 0, -7")
    press(page, "Apply load")
    assert _wait(lambda: paused_app.session.model.loads[5].tolist() == [0.0, 0.0, -7.0])
    page.close()


def test_bad_input_in_the_page_shows_an_error_and_changes_nothing(browser, paused_app):
    page = _open(browser, paused_app)
    before = model_document(paused_app.session.model)
    assert retry(lambda: _click_center(page), lambda: paused_app.selection.particles == [5])
    # A load that is not numbers.
    type_into(page, "Load (fx, fy, fz)", "down, a lot, please")
    press(page, "Apply load")
    page.get_by_text("must be three numbers").first.wait_for(timeout=60_000)
    # A spring from particle 5 to itself: pick it again (the canvas cannot: the selected
    # particle's grab gizmo covers it), connect.
    paused_app.selection.select(5, add=True)
    assert _wait(lambda: paused_app.selection.particles == [5, 5])
    press(page, "Connect picked particles")
    page.get_by_text("to itself").first.wait_for(timeout=60_000)
    # A negative stiffness on a spring.
    paused_app.selection.select(None, spring=2)
    page.get_by_text("spring 2").first.wait_for(timeout=60_000)
    type_into(page, "Stiffness", "-5")
    press(page, "Apply stiffness")
    page.get_by_text("must be finite and > 0").first.wait_for(timeout=60_000)
    paused_app.session.flush()
    assert model_document(paused_app.session.model) == before
    page.close()


def test_two_tabs_share_the_session_and_closing_one_leaves_it_running(browser, running_app):
    first, second = _open(browser, running_app), _open(browser, running_app)
    assert _wait(lambda: len(running_app.server.get_clients()) == 2)
    type_into(first, "Gravity", "15")
    assert _wait(lambda: field(second, "Gravity").input_value() == "15")
    first.close()
    assert _wait(lambda: len(running_app.server.get_clients()) == 1)
    t = running_app.session.time
    status = second.get_by_text("particles ·").first
    text = status.inner_text()
    type_into(second, "Gravity", "16")  # settled or not, the session steps on after an edit
    assert _wait(lambda: running_app.session.time > t + 0.3)
    assert _wait(lambda: status.inner_text() != text)
    second.close()


def test_with_a_token_the_printed_address_opens_the_page_and_the_bare_one_does_not(browser):
    with LiveApp(chain(10, stiffness=200.0), port=0, start=False, token="t0ken-42") as live:
        page = _open(browser, live)  # live.url: the page, told to present the token
        type_into(page, "Gravity", "12")
        assert _wait(lambda: np.allclose(live.session.model.gravity, [0, 0, -12]))
        page.close()
        bare = browser.new_page(viewport=VIEWPORT)
        bare.goto(f"http://127.0.0.1:{live.port}/")
        assert _wait(lambda: "wrong or missing token" in live.refused)
        # refused before any message went out: the page never had a GUI to show
        assert bare.get_by_role("button", name="Solve now").count() == 0
        bare.close()
