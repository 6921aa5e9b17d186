"""Soak: the server under four clients for 60 s at 10⁴ particles.

Four websocket clients read everything the server sends (as four tabs would)
while the session runs and the test keeps editing (a support moves four
times a second, as a slow drag of the gizmo does). The server process's
resident memory, sampled after a warm-up, must stay flat, and everything must
stop cleanly. The figure is printed (run with ``-s`` to see it).

The warm-up is longer than it takes to fill the session's undo history
(``undo_depth`` = 100 edits, each keeping the arrays it replaced): that memory
is bounded, and the warm-up makes the bound part of the baseline.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

viser = pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")

from funicular.examples import grid  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from live_page import Tab  # noqa: E402

SOAK_SECONDS = 60.0
WARM_UP = 30.0
EDIT_EVERY = 0.25
GROWTH_LIMIT_MB = 40.0


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    import os

    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


@pytest.mark.slow
def test_four_clients_for_a_minute_keep_memory_flat_and_stop_cleanly():
    try:
        open("/proc/self/statm").close()
    except OSError:
        pytest.skip("needs /proc/self/statm (Linux) to read the resident memory")
    model = grid(100, inset=16)
    assert model.n_particles == 10_000
    app = LiveApp(model, port=0)
    received = [0, 0, 0, 0]

    def counter(k):
        def add(message):
            received[k] += len(message)

        return add

    readers = [Tab(app.port, counter(k)) for k in range(4)]
    support = int(np.flatnonzero(model.fixed.all(axis=1))[0])
    home = model.positions[support].copy()
    samples: list[tuple[float, float]] = []
    try:
        for r in readers:
            r.start()
        start = time.monotonic()
        tick = 0
        while (now := time.monotonic() - start) < SOAK_SECONDS:
            app.selection.move_support(
                support, home + np.array([0.0, 0.0, 0.5 * np.sin(tick / 12)])
            )
            tick += 1
            if now >= WARM_UP and tick % 8 == 0:
                samples.append((now, _rss_mb()))
            time.sleep(EDIT_EVERY)
        steps = app.session.steps
        assert tick > app.session.undo_depth  # the warm-up filled the undo history
    finally:
        for r in readers:
            r.stopping.set()
        for r in readers:
            r.join(timeout=60)
        app.stop()
    assert not any(r.is_alive() for r in readers)
    assert not app.session.running and not app.publisher.thread.is_alive()
    assert all(b > 0 for b in received), received
    assert steps > 0 and app.publisher.published > 0
    rss = np.array([m for _, m in samples])
    first, peak, last = float(rss[:3].mean()), float(rss.max()), float(rss[-3:].mean())
    print(
        f"\nsoak: 4 clients, {SOAK_SECONDS:.0f} s, {model.n_particles} particles: "
        f"{steps} steps, {app.publisher.published} scene updates, "
        f"{sum(received) / 2**20:.1f} MiB sent; RSS after warm-up {first:.1f} MiB, "
        f"peak {peak:.1f} MiB, end {last:.1f} MiB (growth {last - first:+.1f} MiB)"
    )
    assert last - first < GROWTH_LIMIT_MB and peak - first < GROWTH_LIMIT_MB + 20
