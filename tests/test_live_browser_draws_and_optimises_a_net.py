"""End to end in headless Chromium: draw a net from the page, hang it, optimise it.

Everything is done through the page's widgets (typing, pressing buttons); the
test reads the form the server reports: a 10 × 10 grid created from the Draw
folder and fixed at its corners hangs (100 particles, 180 springs, 4 supports);
a chain joins two particles; a target height on the centre particle is reached
by *Optimise* within the goal tolerance; *Undo* brings the form before back.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")
playwright_api = pytest.importorskip(
    "playwright.sync_api", reason="browser tests need the 'live' extra (playwright)"
)

from funicular.examples import chain  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from live_page import chromium, press, retry, type_into  # noqa: E402
from live_page import wait as _wait  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]

CORNERS = [0, 9, 90, 99]
CENTRE = 44


@pytest.fixture(scope="module")
def browser():
    yield from chromium(playwright_api)


def _open_folder(page, title, inside):
    """Expand the GUI folder ``title`` until the widget labelled ``inside`` shows."""
    if not page.get_by_role("button", name=inside, exact=True).is_visible():
        page.get_by_text(title, exact=True).first.click()
    page.get_by_role("button", name=inside, exact=True).wait_for(timeout=60_000)


def _settled(app, page):
    before = app.session.model_version
    press(page, "Solve now")
    assert _wait(lambda: app.session.model_version > before and app.session.pending == 0)
    assert _wait(lambda: app.status()["balance"] < 1e-6)


def test_a_net_drawn_in_the_page_hangs_and_optimises_to_its_goal(browser):
    with LiveApp(chain(10, stiffness=200.0), port=0, start=True) as app:
        page = browser.new_page(viewport={"width": 1100, "height": 900})
        page.goto(app.url)
        page.get_by_role("button", name="Solve now").wait_for(timeout=60_000)

        # Draw: a 10 x 10 grid, its four corners fixed
        _open_folder(page, "Draw", "Create")
        type_into(page, "nx", "10")
        type_into(page, "ny", "10")
        press(page, "Create")
        assert _wait(lambda: app.session.model.n_particles == 100)
        type_into(page, "Select particles", ", ".join(map(str, CORNERS)))
        press(page, "Select")
        assert _wait(lambda: app.selection.particles == CORNERS)
        press(page, "Fix selected")
        assert _wait(lambda: int(app.session.model.fixed.all(axis=1).sum()) == 4)
        m = app.session.model
        assert (m.n_particles, m.n_springs) == (100, 180)
        assert np.flatnonzero(m.fixed.all(axis=1)).tolist() == CORNERS
        assert _wait(lambda: app.current_positions()[CENTRE, 2] < -0.5)  # it hangs
        _settled(app, page)
        assert app.current_positions()[CENTRE, 2] < -1.0

        # a chain of 5 links between two corners
        type_into(page, "Select particles", "0, 99")
        press(page, "Select")
        type_into(page, "Chain links", "5")
        press(page, "Draw chain")
        assert _wait(lambda: app.session.model.n_springs == 185)
        assert app.session.model.n_particles == 104
        _settled(app, page)

        # Goals: the centre particle 0.5 higher, rest lengths free; Optimise
        before = app.current_positions()
        target = round(float(before[CENTRE, 2]) + 0.5, 3)
        _open_folder(page, "Goals", "Optimise")
        type_into(page, "Select particles", str(CENTRE))
        press(page, "Select")
        assert _wait(lambda: app.selection.particles == [CENTRE])
        type_into(page, "Target z", f"{target:.3f}")
        press(page, "Target height")
        page.get_by_text("height of particle 44").first.wait_for(timeout=60_000)
        press(page, "Allow")
        goals = app.panels.goals
        assert _wait(lambda: len(goals.board.parameters) == 1)
        assert goals.board.goals[0].entry["target"] == [[target]]
        press(page, "Optimise")
        assert _wait(lambda: goals.optimiser.result is not None, 120)
        assert goals.optimiser.error is None
        app.session.flush()
        reached = app.current_positions()[CENTRE, 2]
        assert abs(reached - target) <= goals.board.tolerance
        page.get_by_text("optimised: iteration").first.wait_for(timeout=60_000)

        # Undo: the form before the optimisation
        press(page, "Undo")
        assert _wait(lambda: abs(app.current_positions()[CENTRE, 2] - before[CENTRE, 2]) < 1e-6)
        np.testing.assert_allclose(app.current_positions(), before, atol=1e-6)
        page.close()


def test_a_shift_drag_box_in_the_page_selects_the_particles_drawn_inside_it(browser):
    with LiveApp(chain(10, stiffness=200.0), port=0, start=False) as app:
        page = browser.new_page(viewport={"width": 1100, "height": 700})
        page.goto(app.url)
        page.get_by_role("button", name="Solve now").wait_for(timeout=60_000)
        canvas = page.locator("canvas[data-engine^='three.js']").first
        box = canvas.bounding_box()
        cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2

        def box_select():
            # the straight chain lies across the middle of the view: a small box at the
            # centre holds its middle particle and no end
            page.keyboard.down("Shift")
            page.mouse.move(cx - 25, cy - 25)
            page.mouse.down()
            page.mouse.move(cx + 25, cy + 25, steps=5)
            page.mouse.up()
            page.keyboard.up("Shift")

        # once the tab has drawn the framed view, a box there selects the middle particle
        assert retry(box_select, lambda: 5 in app.selection.particles)
        assert 0 not in app.selection.particles and 10 not in app.selection.particles
        page.get_by_text("particles boxed").first.wait_for(timeout=60_000)
        page.close()
