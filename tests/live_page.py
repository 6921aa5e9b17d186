"""What the live viewer's tests share: headless Chromium, the page's widgets, polling,
websocket tabs, the ``app`` fixture.

Debian's chromium is driven through Playwright (it cannot download its own
browser here); the flags keep it off the GPU and the network.
"""

from __future__ import annotations

import shutil
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
]


def chromium(playwright_api) -> Iterator:
    """A launched headless Chromium for a module-scoped fixture (skips without one)."""
    if CHROMIUM is None:
        pytest.skip(
            "browser tests need a chromium executable on PATH (Debian: apt install chromium)"
        )
    with playwright_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield browser
        browser.close()


def field(page, label):
    """The input on the GUI row labelled ``label``."""
    return page.locator(
        f"xpath=//label[normalize-space(text())='{label}']"
        "/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input[not(@type='hidden')]"
    ).first


def type_into(page, label, text) -> None:
    """Type ``text`` into the row labelled ``label`` and press Enter."""
    box = field(page, label)
    box.fill(str(text))
    box.press("Enter")


def press(page, name) -> None:
    """Click the button called exactly ``name``."""
    page.get_by_role("button", name=name, exact=True).click()


def wait(predicate: Callable[[], bool], timeout: float = 60.0) -> bool:
    """Poll ``predicate`` until it holds (True) or ``timeout`` seconds pass (False).

    The timeout only bounds a test that fails: one that passes goes on as soon
    as the state it waits for holds, so it is generous (a loaded machine).
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return False


def app_fixture(make_model: Callable[[], Any], scope: str = "function", **options: Any):
    """An ``app`` fixture: a paused :class:`LiveApp` of ``make_model()`` on a free port.

    ``app = app_fixture(lambda: grid(6, inset=1))`` in a test module; ``options``
    go to the LiveApp (``token=...``).
    """

    @pytest.fixture(scope=scope)
    def app():
        from funicular.live.app import LiveApp

        live = LiveApp(make_model(), port=0, start=False, **options)
        yield live
        live.stop()

    return app


class Tab(threading.Thread):
    """A websocket client standing in for a browser tab of the viewer at ``port``.

    It connects as the viewer's own page does and hands every message it reads to
    ``on_message`` until :meth:`close` (or the server closes the connection);
    :attr:`count` is how many it read.
    """

    def __init__(self, port: int, on_message: Callable[[Any], None] = lambda m: None) -> None:
        super().__init__(daemon=True)
        self.port = port
        self.on_message = on_message
        self.count = 0
        self.stopping = threading.Event()

    def run(self) -> None:
        import viser
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect

        with connect(
            f"ws://127.0.0.1:{self.port}",
            subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None,
            origin=f"http://127.0.0.1:{self.port}",  # what the viewer's own page sends
        ) as ws:
            while not self.stopping.is_set():
                try:
                    message = ws.recv(timeout=0.2)  # a poll: close() is seen within 0.2 s
                except TimeoutError:
                    continue
                except ConnectionClosed:
                    return
                self.on_message(message)
                self.count += 1

    def close(self) -> None:
        """Disconnect, and wait for the thread to end."""
        self.stopping.set()
        self.join(timeout=60)
        assert not self.is_alive(), "the websocket tab did not end"


def connected(live: Any) -> int:
    """How many websocket clients ``live``'s server holds open now.

    A bare :class:`Tab` never announces itself as a viser client (no camera), so
    ``server.get_clients()`` does not count it; the connections do.
    """
    return len(live.server._websock_server._live_connections)


def window_payload(message: bytes) -> bytes:
    """The msgpack of one viser window (sizes, then zstd-compressed msgpack)."""
    import zstandard

    size = int.from_bytes(message[8:16], "little")
    return zstandard.ZstdDecompressor().decompress(message[16 : 16 + size])


def retry(action: Callable[[], None], done: Callable[[], bool], timeout: float = 60.0) -> bool:
    """Do ``action`` until ``done()`` holds (True), or ``timeout`` seconds pass (False).

    For an action on the page whose effect depends on a state the test cannot
    observe (a click on the canvas before the tab has drawn with the framed
    camera): each try waits up to a second for ``done``, then acts again.
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        action()
        if wait(done, min(1.0, max(end - time.monotonic(), 0.0))):
            return True
    return False


def open_page(browser, app, viewport=None):
    """A new tab on ``app``'s page, once its controls show."""
    page = browser.new_page(viewport=viewport or {"width": 1100, "height": 900})
    page.goto(app.url)
    page.get_by_role("button", name="Solve now").wait_for(timeout=60_000)
    return page


def open_folder(page, title, inside) -> None:
    """Expand the GUI folder ``title`` until the button ``inside`` shows."""
    if not page.get_by_role("button", name=inside, exact=True).is_visible():
        page.get_by_text(title, exact=True).first.click()
    page.get_by_role("button", name=inside, exact=True).wait_for(timeout=60_000)


def shift_box(page, half: float) -> None:
    """Shift-drag a square box of half-width ``half`` px about the canvas's centre."""
    canvas = page.locator("canvas[data-engine^='three.js']").first
    box = canvas.bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.keyboard.down("Shift")
    page.mouse.move(cx - half, cy - half)
    page.mouse.down()
    page.mouse.move(cx + half, cy + half, steps=5)
    page.mouse.up()
    page.keyboard.up("Shift")
