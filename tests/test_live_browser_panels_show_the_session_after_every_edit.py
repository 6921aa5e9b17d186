"""In headless Chromium: after every edit made in the page, every panel shows the session.

Each edit is made through the page (typing, buttons, a shift-drag box) on a
session that keeps stepping, so an edit applies a little after its button
returns; each panel must then show what the session holds: the count of the
selection, the selected particle's supports and load, the gravity, the goals'
errors (after Undo too), and a status that says "settled" only when the run has
stopped stepping.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")
playwright_api = pytest.importorskip(
    "playwright.sync_api", reason="browser tests need the 'live' extra (playwright)"
)

import live_page as lp  # noqa: E402
from funicular.examples.nets import grid_net  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from live_page import field, open_folder, open_page, press, type_into  # noqa: E402
from live_page import wait as _wait  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]


@pytest.fixture(scope="module")
def browser():
    yield from lp.chromium(playwright_api)


def _shows(page, text):
    """Wait until the page shows ``text`` (True), or give up (False)."""
    return _wait(lambda: page.get_by_text(text).count() > 0)


def _shown_step(text):
    """The step counter in the status text."""
    found = re.search(r"step (\d+)", text)
    return int(found.group(1)) if found else -1


def _select_typed(page, app, text, expected):
    type_into(page, "Select particles", text)
    press(page, "Select")
    assert _wait(lambda: app.selection.particles == expected)


def test_every_panel_follows_each_edit_of_a_running_session(browser):
    with LiveApp(grid_net(6, 6, supports="corners", stiffness=1e3), port=0) as app:
        page = open_page(browser, app)
        open_folder(page, "Draw", "Create")

        # two particles typed: both counted, the pair shown
        _select_typed(page, app, "7, 8", [7, 8])
        assert _shows(page, "2 particle(s)")
        assert _shows(page, "picked pair: 7 – 8")

        # a shift-drag box adds the particles inside it: the count follows
        boxed = lambda: len(set(app.selection.particles)) > 4  # noqa: E731
        assert lp.retry(lambda: lp.shift_box(page, 120), boxed)
        boxed = list(dict.fromkeys(app.selection.picks()))
        assert _shows(page, f"{len(boxed)} particle(s)"), len(boxed)
        last = boxed[-1]

        # Fix selected: the header of the last picked particle says so, Undo frees it
        press(page, "Fix selected")
        assert _wait(lambda: bool(app.session.model.fixed[boxed].all()))
        assert _shows(page, f"particle {last} (xyz)")
        press(page, "Undo")
        assert _wait(lambda: not app.session.model.fixed[last].any())
        assert _shows(page, f"particle {last} (free)")

        # a load applied to the selected particle shows in its Load field
        _select_typed(page, app, "14", [14])
        type_into(page, "Load (fx, fy, fz)", "0, 0, -200")
        press(page, "Apply load")
        assert _wait(lambda: app.session.model.loads[14].tolist() == [0.0, 0.0, -200.0])
        assert _wait(lambda: field(page, "Load (fx, fy, fz)").input_value() == "0, 0, -200")

        # the Gravity field follows Undo
        type_into(page, "Gravity", "20")
        assert _wait(lambda: np.allclose(app.session.model.gravity, [0, 0, -20]))
        press(page, "Undo")
        assert _wait(lambda: np.allclose(app.session.model.gravity, [0, 0, -9.81]))
        assert _wait(lambda: field(page, "Gravity").input_value() == "9.81")

        # "settled" only when the run has stopped stepping: then the step counter stands
        press(page, "Solve now")
        status = page.get_by_text("steps/s").first
        assert _wait(lambda: status.inner_text().startswith("settled"))
        assert app.session.resting and app.current_frame().settled
        assert _wait(lambda: _shown_step(status.inner_text()) == app.session.steps)
        assert app.session.resting
        # an edit: it steps again until it has settled again
        steps = app.session.steps
        type_into(page, "Gravity", "12")
        assert _wait(lambda: app.session.steps > steps)
        assert _wait(lambda: status.inner_text().startswith("settled"))
        assert app.session.resting and app.session.steps > steps
        page.close()


def test_goal_errors_and_the_gravity_field_follow_undo(browser):
    with LiveApp(grid_net(6, 6, supports="corners", stiffness=1e3), port=0, start=False) as app:
        page = open_page(browser, app)
        goals = app.panels.goals

        def shown_error():
            model, x = app.session.model, app.current_positions()
            (_, worst), *_ = goals.board.errors(model, x)
            return f"{worst:.3g}"

        open_folder(page, "Draw", "Create")
        _select_typed(page, app, "14", [14])
        open_folder(page, "Goals", "Optimise")
        type_into(page, "Target z", "-1.5")
        press(page, "Target height")
        assert _wait(lambda: len(goals.board.goals) == 1)
        assert _shows(page, f"worst error {shown_error()}")

        press(page, "Solve now")
        assert _wait(lambda: app.session.model_version == 1 and app.session.pending == 0)
        solved = shown_error()
        assert _shows(page, f"worst error {solved}")

        type_into(page, "Gravity", "20")
        assert _wait(lambda: app.session.model_version == 2)
        press(page, "Solve now")
        assert _wait(lambda: app.session.model_version == 3 and app.session.pending == 0)
        deeper = shown_error()
        assert deeper != solved
        assert _shows(page, f"worst error {deeper}")

        press(page, "Undo")  # back to the form solved under gravity 20's edit, unsolved
        press(page, "Undo")  # gravity back to 9.81
        assert _wait(lambda: np.allclose(app.session.model.gravity, [0, 0, -9.81]))
        assert _wait(lambda: field(page, "Gravity").input_value() == "9.81")
        assert _wait(lambda: app.session.pending == 0)
        assert _shows(page, f"worst error {shown_error()}")
        page.close()


def test_redo_and_the_undo_keys_in_the_page(browser):
    with LiveApp(grid_net(6, 6, supports="corners", stiffness=1e3), port=0, start=False) as app:
        page = open_page(browser, app)

        def gravity(g):
            shown = f"{g:g}"
            return _wait(
                lambda: (
                    np.allclose(app.session.model.gravity, [0, 0, -g])
                    and field(page, "Gravity").input_value() == shown
                )
            )

        type_into(page, "Gravity", "20")
        assert gravity(20)
        press(page, "Undo")
        assert gravity(9.81)
        press(page, "Redo")
        assert gravity(20)
        page.get_by_text("steps/s").first.click()  # the keyboard leaves the Gravity box
        page.keyboard.press("Control+z")
        assert gravity(9.81)
        page.keyboard.press("Control+Shift+z")
        assert gravity(20)
        page.keyboard.press("Control+z")
        assert gravity(9.81)
        page.keyboard.press("Control+y")
        assert gravity(20)
        assert app.session.undo_steps == 1 and app.session.redo_steps == 0
        page.close()
