"""The designer's session of the issue, played through the page in headless Chromium.

Everything is done by typing and pressing in the page: a 20 × 20 grid is drawn and fixed
at its corners, an interior particle and its mirror image in x (the *x* mirror button)
become two symmetric interior supports, the form is solved, then a crown-height goal on
the four middle particles and equal forces on the springs among the middle 4 × 4 are set,
every rest length is let free, and *Optimise* runs. The final worst height error must be
under 1 mm within 60 s of pressing it, and what the page shows must equal the result
file it downloads: the goal line's worst error is the crown's distance from the target
in the downloaded positions.
"""

from __future__ import annotations

import json
import re
import time

import numpy as np
import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")
playwright_api = pytest.importorskip(
    "playwright.sync_api", reason="browser tests need the 'live' extra (playwright)"
)

from funicular.examples import chain  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from live_page import chromium, open_folder, open_page, press, type_into, wait  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]

N = 20
CORNERS = [0, N - 1, N * (N - 1), N * N - 1]
SUPPORT = 5 * N + 5  # its mirror image in x is 5 * N + 14
CROWN = [9 * N + 9, 9 * N + 10, 10 * N + 9, 10 * N + 10]
MIDDLE = [r * N + c for r in range(8, 12) for c in range(8, 12)]


@pytest.fixture(scope="module")
def browser():
    yield from chromium(playwright_api)


def _fixed(app) -> list[int]:
    return np.flatnonzero(app.session.model.fixed.all(axis=1)).tolist()


def test_a_designer_reaches_a_crown_height_with_equal_forces_in_the_page(browser, tmp_path):
    with LiveApp(chain(10, stiffness=200.0), port=0, start=True) as app:
        page = open_page(browser, app, {"width": 1280, "height": 900})

        open_folder(page, "Draw", "Create")
        type_into(page, "nx", str(N))
        type_into(page, "ny", str(N))
        press(page, "Create")
        assert wait(lambda: app.session.model.n_particles == N * N)
        type_into(page, "Select particles", ", ".join(map(str, CORNERS)))
        press(page, "Select")
        assert wait(lambda: app.selection.particles == CORNERS)
        press(page, "Fix selected")
        assert wait(lambda: _fixed(app) == CORNERS)

        # two symmetric interior supports: one particle, then its mirror image in x
        type_into(page, "Select particles", str(SUPPORT))
        press(page, "Select")
        assert wait(lambda: app.selection.particles == [SUPPORT])
        page.get_by_role("button", name="x", exact=True).click()
        assert wait(lambda: sorted(app.selection.particles) == [SUPPORT, SUPPORT + 9])
        press(page, "Fix selected")
        assert wait(lambda: _fixed(app) == sorted([*CORNERS, SUPPORT, SUPPORT + 9]))
        before = app.session.model_version
        press(page, "Solve now")
        assert wait(lambda: app.session.model_version > before and app.session.pending == 0)
        assert wait(lambda: app.status()["balance"] < 1e-6)

        # the goals: the crown 1 m higher than it hangs, equal forces around it
        crown_now = float(app.current_positions()[CROWN, 2].mean())
        target = round(crown_now + 1.0, 3)
        open_folder(page, "Goals", "Optimise")
        type_into(page, "Select particles", ", ".join(map(str, CROWN)))
        press(page, "Select")
        assert wait(lambda: sorted(app.selection.particles) == CROWN)
        type_into(page, "Target z", f"{target:.3f}")
        press(page, "Target height")
        type_into(page, "Select particles", ", ".join(map(str, MIDDLE)))
        press(page, "Select")
        assert wait(lambda: sorted(app.selection.particles) == MIDDLE)
        press(page, "Equal forces")
        goals = app.panels.goals
        assert wait(lambda: len(goals.board.goals) == 2)
        press(page, "Allow")  # every rest length, within its default bounds
        assert wait(lambda: len(goals.board.parameters) == 1)

        started = time.monotonic()
        press(page, "Optimise")
        assert wait(lambda: goals.optimiser.result is not None, 60)
        assert time.monotonic() - started < 60.0
        assert goals.optimiser.error is None
        app.session.flush()
        reached = app.current_positions()[CROWN, 2]
        worst = float(np.abs(reached - target).max())
        assert worst < 1e-3

        # what the page shows is what the downloaded result file holds
        open_folder(page, "Model", "Download result JSON")
        with page.expect_download() as download:
            press(page, "Download result JSON")
        saved = tmp_path / "result.json"
        download.value.save_as(saved)
        doc = json.loads(saved.read_text())
        heights = np.array([p["position"][2] for p in doc["particles"]])[CROWN]
        from_file = float(np.abs(heights - target).max())
        assert from_file == pytest.approx(worst, abs=1e-9)
        shown = page.get_by_text(re.compile(r"^height of particles")).first.inner_text()
        # "met: 9.6e-07 m (… of the span), within 0.001 m", or "worst error … m" when not met
        value = float(re.search(r"(?:met:|worst error) (\S+) m", shown).group(1))
        assert value == pytest.approx(from_file, rel=5e-3, abs=5e-7)
        page.close()
