"""Screenshots of the live viewer for the documentation, taken in headless Chromium.

Opens the viewer on 127.0.0.1 with the 25×25 grid (Fig. 7 of the paper),
brings it to equilibrium, and saves into ``docs/screenshots/``:

* ``live-hanging.png``: the hanging net, tension red, supports black, with the controls;
* ``live-standing.png``: the same net inverted (the standing vault), compression blue;
* ``live-selection.png``: a support selected, with its drag gizmo and the selection panel.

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
            page.screenshot(path=str(path))
            written.append(path)

            app.panels.view.standing_box.value = True
            _settle(page, 1.5)
            path = out / "live-standing.png"
            page.screenshot(path=str(path))
            written.append(path)

            app.panels.view.standing_box.value = False
            support = int(np.flatnonzero(app.session.model.fixed.all(axis=1))[0])
            app.selection.select(support)
            _settle(page, 1.5)
            path = out / "live-selection.png"
            page.screenshot(path=str(path))
            written.append(path)
            browser.close()
    finally:
        app.stop()
    for path in written:
        print(f"wrote {path} ({path.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
