"""Screenshots of the live viewer for the documentation, taken in headless Chromium.

Opens the viewer on 127.0.0.1 with the 25×25 grid (Fig. 7 of the paper),
brings it to equilibrium, and saves into ``docs/screenshots/``:

* ``live-hanging.png``: the hanging net, tension red, supports black, with the controls
  and the legend (the force scale with its numbers and unit);
* ``live-loads.png``: the same net with point loads on a row of particles: the load
  arrows, scaled to the largest load, and the legend naming it;
* ``live-standing.png``: the same net inverted (the standing vault), compression blue,
  the legend following it;
* ``live-selection.png``: a support selected, with its grab gizmo and the selection panel;
* ``live-grab.png``: a grab in progress: a free particle in the middle of the net pulled
  up by its gizmo while the net relaxes around it;
* ``live-drawing.png``: a net drawn from the *Draw* folder (a 12×12 grid fixed at its
  corners, a chain between two of them), several particles selected;
* ``live-optimising.png``: an optimisation in progress from the *Goals* folder: the
  goal list with its errors, target markers and ghost lines from particle to target.

Run from the repository root (needs the ``live`` extra and Debian's chromium)::

    python scripts/make_live_screenshots.py [--out docs/screenshots]
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import numpy as np

from funicular.examples import build
from funicular.live.app import LiveApp
from funicular.live.drawing import screen_points
from funicular.live.selection import _HANDLE_PIXELS

ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
]
HIDE_TOASTS = (
    ".mantine-Notifications-root, .mantine-Notification-root { display: none !important; }"
)


def _settle(page, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        page.wait_for_timeout(100)


def _open_folder(page, title: str, inside: str) -> None:
    """Expand the GUI folder ``title`` (in the page, as a user would)."""
    if not page.get_by_role("button", name=inside, exact=True).is_visible():
        page.get_by_text(title, exact=True).first.click()
    page.get_by_role("button", name=inside, exact=True).wait_for(timeout=10_000)


def _scroll_to(page, title: str) -> None:
    """Scroll the control panel so that the folder ``title`` starts at its top."""
    page.get_by_text(title, exact=True).first.evaluate("e => e.scrollIntoView({block: 'start'})")


def _press(button) -> None:
    button.value = True


def _grab_shot(app, page, out: Path) -> Path:
    """Pull the middle particle up by its gizmo's z arrow, the net running; shoot mid-drag."""
    x = app.current_positions()
    middle = int(np.argmin(np.linalg.norm(x[:, :2] - x[:, :2].mean(axis=0), axis=1)))
    app.selection.select(middle)
    _press(app.panels.run.play_button)
    _settle(page, 1.0)
    cam = next(iter(app.server.get_clients().values())).camera
    box = page.locator("canvas[data-engine^='three.js']").first.bounding_box()
    p = app.current_positions()[middle]
    uv, _ = screen_points(np.array([p, p + [0, 0, 1e-3]]), cam.position, cam.wxyz, cam.fov,
                          cam.aspect)  # fmt: skip
    xy = uv * [box["width"], box["height"]] + [box["x"], box["y"]]
    up = (xy[1] - xy[0]) / np.linalg.norm(xy[1] - xy[0])
    at = xy[0] + 0.7 * _HANDLE_PIXELS * up
    page.mouse.move(*at)
    page.mouse.down()
    for k in range(1, 16):
        page.mouse.move(*(at + 10 * k * up))
        page.wait_for_timeout(60)
    _settle(page, 2.5)
    path = out / "live-grab.png"
    page.screenshot(path=str(path), timeout=180_000)
    page.mouse.up()
    _settle(page, 0.5)
    _press(app.panels.run.play_button)  # pause again
    app.session.flush()
    return path


def _design_shots(app, page, out: Path) -> list[Path]:
    """Draw a net from the Draw folder, then optimise it from the Goals folder."""
    draw, goals = app.panels.draw, app.panels.goals
    _open_folder(page, "Draw", "Create")
    draw.net_dd.value = "grid"
    draw.nx_number.value = draw.ny_number.value = 12
    _press(draw.create_button)
    draw.pick_text.value = "0, 11, 132, 143"
    _press(draw.pick_button)
    _press(draw.fix_button)
    app.selection.select_many([0, 143])
    draw.chain_number.value = 8
    _press(draw.chain_button)
    _press(app.panels.run.solve_button)
    app.session.flush()
    app.selection.select_many([53, 54, 65, 66])
    _scroll_to(page, "Draw")
    _settle(page, 2.0)
    path_drawing = out / "live-drawing.png"
    page.screenshot(path=str(path_drawing), timeout=180_000)

    page.get_by_text("Draw", exact=True).first.click()
    _open_folder(page, "Goals", "Optimise")
    _scroll_to(page, "Goals")
    x = app.current_positions()
    block = [r * 12 + c for r in range(3, 9) for c in range(3, 9)]
    app.selection.select_many(block)
    goals.height_number.value = round(float(x[block, 2].max()) + 0.5, 3)
    _press(goals.height_button)  # a flat plateau in the middle of the hanging net
    goals.low_text.value, goals.high_text.value = "0.05", "3"
    _press(goals.allow_button)
    app.selection.select(None)
    goals.iterations_number.value = 5000
    _press(goals.optimise_button)
    end = time.monotonic() + 60
    while goals.optimiser.frames < 10 and goals.optimiser.running and time.monotonic() < end:
        page.wait_for_timeout(100)
    _settle(page, 0.5)
    path_optimising = out / "live-optimising.png"
    page.screenshot(path=str(path_optimising), timeout=180_000)
    goals.optimiser.stop(60)
    return [path_drawing, path_optimising]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/screenshots", help="folder for the PNG files")
    parser.add_argument("--example", default="grid-25", help="built-in example to show")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("needs a chromium executable on PATH (Debian: apt install chromium)")
    from playwright.sync_api import sync_playwright

    app = LiveApp(build(args.example), port=0, start=False)
    try:
        app.session.solve_static()
        app.session.flush()
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.get_by_role("button", name="Solve now").wait_for(timeout=60_000)
            page.add_style_tag(content=HIDE_TOASTS)
            _settle(page, 2.0)
            written = []

            path = out / "live-hanging.png"
            page.screenshot(path=str(path), timeout=180_000)
            written.append(path)

            loads = app.session.model.loads.copy()
            ys = np.unique(np.round(app.session.model.positions[:, 1], 9))
            row = np.flatnonzero(
                np.abs(app.session.model.positions[:, 1] - ys[len(ys) // 2]) < 1e-6
            )
            row = row[~app.session.model.fixed[row].any(axis=1)][::3]
            app.session.set_load(list(row), (0.0, 0.0, -150.0))
            app.session.solve_static()
            app.session.flush()
            app.publisher.publish_now()
            _settle(page, 2.0)
            path = out / "live-loads.png"
            page.screenshot(path=str(path), timeout=180_000)
            written.append(path)
            app.session.set_load(list(row), (0.0, 0.0, 0.0))
            app.session.solve_static()
            app.session.flush()
            assert np.array_equal(app.session.model.loads, loads)

            app.panels.view.standing_box.value = True
            _settle(page, 1.5)
            path = out / "live-standing.png"
            page.screenshot(path=str(path), timeout=180_000)
            written.append(path)

            app.panels.view.standing_box.value = False
            support = int(np.flatnonzero(app.session.model.fixed.all(axis=1))[0])
            app.selection.select(support)
            _settle(page, 1.5)
            path = out / "live-selection.png"
            page.screenshot(path=str(path), timeout=180_000)
            written.append(path)

            written.append(_grab_shot(app, page, out))
            app.session.reset()
            app.session.solve_static()
            app.session.flush()
            written += _design_shots(app, page, out)
            browser.close()
    finally:
        app.stop()
    for path in written:
        print(f"wrote {path} ({path.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
