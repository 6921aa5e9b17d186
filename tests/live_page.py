"""What the live viewer's tests share: headless Chromium, the page's widgets, polling.

Debian's chromium is driven through Playwright (it cannot download its own
browser here); the flags keep it off the GPU and the network.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable, Iterator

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


def wait(predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
    """Poll ``predicate`` until it holds (True) or ``timeout`` seconds pass (False)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return False
