"""Live viewer speed: scene updates a browser receives per second, and move-to-frame latency.

Starts the viewer headless on 127.0.0.1 with a square grid of 10⁴ and 10⁵
particles and opens it in headless Chromium (Playwright); the page's
websocket frames are timed as they arrive. Three figures per size:

* **viewer throughput**: updates/s received while frames arrive faster than
  the viewer may send them (a feeder hands it a new, slightly moved form every
  2 ms): what the viewer can deliver, throttled to ``rate`` and to its byte
  budget, with the springs decimated above ``max_springs``;
* **live**: updates/s while the session really steps (bounded by its steps/s,
  printed alongside);
* **move-to-frame latency**: from ``move_support`` (what the gizmo calls) to
  the arrival in the browser of the first scene update that shows it, with the
  session paused (the viewer's own latency) and running (adds the wait for
  the step in progress).

Run::

    python benchmarks/bench_live.py               # 10⁴ and 10⁵ particles
    python benchmarks/bench_live.py --sides 100   # 10⁴ only
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import threading
import time

import numpy as np

from funicular.examples import grid
from funicular.live.app import LiveApp
from funicular.session import Frame

ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
]


class FrameLog:
    """Arrival times (s, epoch) and sizes of the websocket frames the page receives."""

    def __init__(self) -> None:
        self.frames: list[tuple[float, int]] = []
        self.lock = threading.Lock()

    def attach(self, page) -> None:
        def on_socket(ws) -> None:
            ws.on("framereceived", self._received)

        page.on("websocket", on_socket)

    def _received(self, payload) -> None:
        with self.lock:
            self.frames.append((time.time(), len(payload)))

    def big_since(self, t0: float, threshold: int) -> list[float]:
        with self.lock:
            return [t for t, n in self.frames if t >= t0 and n >= threshold]


def _pump(page, seconds: float) -> None:
    """Let Playwright deliver its events for ``seconds``."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        page.wait_for_timeout(50)


def measure(side: int, seconds: float, browser) -> dict[str, float]:
    model = grid(side, inset=max(1, side // 6))
    app = LiveApp(model, port=0, start=False)
    page = browser.new_page(viewport={"width": 1000, "height": 700})
    log = FrameLog()
    log.attach(page)
    try:
        page.goto(app.url)
        page.get_by_role("button", name="Solve now").wait_for(timeout=120_000)
        _pump(page, 2.0)
        threshold = len(app.publisher.shown_ends) * 2 * 3 * 4  # a frame carrying every drawn spring
        out: dict[str, float] = {
            "particles": model.n_particles,
            "springs": model.n_springs,
            "shown springs": len(app.publisher.shown_ends),
        }

        # Viewer throughput: a feeder offers a new form every 2 ms.
        stop = threading.Event()
        base = np.array(app.session.state.positions)
        forces = np.asarray(app.session.last_frame.forces)
        state0 = app.session.state

        def feed() -> None:
            k = 0
            while not stop.is_set():
                k += 1
                moved = base.copy()
                moved[:, 2] += 0.05 * np.sin(0.1 * k)
                state = state0._replace(positions=moved, time=k * 1e-3)
                app.publisher.on_frame(Frame(state, k * 1e-3, k, 0.0, 1.0, 0.0, forces, False, 0))
                time.sleep(0.002)

        feeder = threading.Thread(target=feed, daemon=True)
        published0 = app.publisher.published
        t0 = time.time()
        feeder.start()
        _pump(page, seconds)
        stop.set()
        feeder.join()
        elapsed = time.time() - t0
        out["viewer updates/s"] = len(log.big_since(t0, threshold)) / elapsed
        out["published/s"] = (app.publisher.published - published0) / elapsed

        # Move-to-frame latency, paused: the session's thread waits, applies the edit, publishes.
        app.session.start()
        app.session.pause()
        support = int(np.flatnonzero(model.fixed.all(axis=1))[0])
        home = model.positions[support].copy()
        _pump(page, 1.0)
        sent: dict[int, float] = {}

        def on_published(frame, now) -> None:
            if frame is not None:
                sent.setdefault(frame.model_version, now)

        app.publisher.on_published.append(on_published)
        paused, server = [], []
        for k in range(8):
            version = app.session.model_version
            t_move = time.time()
            app.selection.move_support(support, home + np.array([0.0, 0.0, 0.2 * (k + 1)]))
            deadline = time.monotonic() + 20
            while not log.big_since(t_move, threshold) and time.monotonic() < deadline:
                page.wait_for_timeout(2)
            arrivals = log.big_since(t_move, threshold)
            if arrivals:
                paused.append(arrivals[0] - t_move)
            shown = [t for v, t in sent.items() if v > version]
            if shown:
                server.append(min(shown) - t_move)
            _pump(page, 0.3)
        out["latency paused ms (median)"] = 1e3 * statistics.median(paused)
        out["latency paused ms (max)"] = 1e3 * max(paused)
        out["  of which server ms (median)"] = 1e3 * statistics.median(server)

        # Live: the session steps; updates/s received, steps/s, and latency while running.
        app.session.resume()
        steps0, t0 = app.session.steps, time.time()
        _pump(page, seconds)
        elapsed = time.time() - t0
        out["live updates/s"] = len(log.big_since(t0, threshold)) / elapsed
        out["session steps/s"] = (app.session.steps - steps0) / elapsed
        running = []
        for k in range(5 if model.n_particles <= 20_000 else 2):
            version = app.session.model_version
            t_move = time.time()
            app.selection.move_support(support, home + np.array([0.0, 0.0, -0.2 * (k + 1)]))
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                shown = [t for v, t in sent.items() if v > version]
                if shown and log.big_since(min(shown), threshold):
                    running.append(log.big_since(min(shown), threshold)[0] - t_move)
                    break
                page.wait_for_timeout(2)
        if running:
            out["latency running ms (median)"] = 1e3 * statistics.median(running)
        return out
    finally:
        page.close()
        app.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="+", default=[100, 317])
    parser.add_argument("--seconds", type=float, default=8.0, help="length of each rate window")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("needs a chromium executable on PATH (Debian: apt install chromium)")
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, ")
    print(f"         {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    print("targets: >= 30 updates/s at 10^4 particles, >= 5 at 10^5, latency < 100 ms at 10^4")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=ARGS)
        try:
            rows = [measure(side, args.seconds, browser) for side in args.sides]
        finally:
            browser.close()
    keys = list(dict.fromkeys(k for r in rows for k in r))
    width = max(len(k) for k in keys)
    print()
    print(f"{'':{width}}" + "".join(f"{int(r['particles']):>14,}" for r in rows))
    for key in keys[1:]:
        cells = "".join(
            f"{r[key]:>14,.1f}"
            if key in r and not float(r[key]).is_integer()
            else f"{r.get(key, float('nan')):>14,.0f}"
            for r in rows
        )
        print(f"{key:{width}}{cells}")
    if len(rows) == 2:
        a, b = rows
        print(
            f"{'ratio 10^5 / 10^4 viewer updates/s':{width}}"
            f"{b['viewer updates/s'] / a['viewer updates/s']:>14.2f}"
        )


if __name__ == "__main__":
    main()
