"""In headless Chromium: the page's loop settles a net soon, rests, and offers cables.

The default drag damps the net's lowest mode critically (``settling_drag``): a
20 × 20 net hung from its corners settles within 10 s of simulated time (with no
drag it takes over 60) into Newton's static equilibrium, and the session then stops
stepping. *Create* starts the clock again and gives the new net its own settling
drag; the *Tension only* switch makes every spring a cable and Undo takes it back;
a download is one click and leaves no notification behind.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")
playwright_api = pytest.importorskip(
    "playwright.sync_api", reason="browser tests need the 'live' extra (playwright)"
)

import live_page as lp  # noqa: E402
from funicular import solve  # noqa: E402
from funicular.examples.nets import grid_net  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from funicular.session.settling import settling_drag  # noqa: E402
from live_page import field, open_folder, open_page, press, type_into  # noqa: E402
from live_page import wait as _wait  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]


@pytest.fixture(scope="module")
def browser():
    yield from lp.chromium(playwright_api)


def _shows_number(page, label, value):
    """Wait until the number box ``label`` shows ``value`` (to its 4 decimals)."""

    def shown():
        try:
            return abs(float(field(page, label).input_value()) - value) <= 0.51e-4
        except ValueError:  # between two renderings
            return False

    return _wait(shown)


def _settled_status(page):
    return _wait(lambda: page.get_by_text("steps/s").first.inner_text().startswith("settled"))


def test_a_net_settles_into_equilibrium_soon_and_the_session_rests(browser):
    net = grid_net(20, 20, supports="corners", stiffness=1e4)
    with LiveApp(net, port=0) as app:
        page = open_page(browser, app)
        assert app.session.drag == pytest.approx(settling_drag(net))
        assert _shows_number(page, "Drag", settling_drag(net))
        assert _settled_status(page)
        assert app.session.resting and app.session.time < 10.0
        np.testing.assert_allclose(
            app.current_positions(), solve(app.session.model).positions, atol=1e-4
        )

        # Create: a new net, the clock from 0, its own drag
        open_folder(page, "Draw", "Create")
        type_into(page, "nx", "12")
        type_into(page, "ny", "8")
        before = app.session.drag
        press(page, "Create")
        assert _wait(lambda: app.session.model.n_particles == 96)
        assert _wait(lambda: app.session.pending == 0)
        made = [when for _, when, name in app.session.log if name == "replace_model"]
        assert made == [0.0]  # the clock starts again with the new net
        drag = settling_drag(app.session.model)
        assert app.session.drag == pytest.approx(drag) and drag != pytest.approx(before)
        assert _shows_number(page, "Drag", drag)
        page.close()


def test_tension_only_switch_and_one_click_downloads(browser):
    with LiveApp(grid_net(6, 6, supports="corners", stiffness=1e3), port=0) as app:
        page = open_page(browser, app)
        box = field(page, "Tension only (cables)")
        box.click()
        assert _wait(lambda: (app.session.model.springs_behavior == 1).all())
        assert _wait(lambda: box.is_checked())
        press(page, "Undo")
        assert _wait(lambda: (app.session.model.springs_behavior == 0).all())
        assert _wait(lambda: not box.is_checked())

        open_folder(page, "Model", "Download model JSON")
        with page.expect_download() as download:
            press(page, "Download model JSON")
        assert download.value.suggested_filename.endswith(".json")
        received = page.get_by_text("Received")
        assert _wait(lambda: received.count() == 0)  # the notice closed by itself
        page.close()
