"""The legend on the canvas: a small floating window over the scene's lower left corner.

It shows what the colours and symbols of the scene mean for the form drawn
now (:func:`funicular.live.scene.legend_html`): the colour scale of the member
forces with its numbers and unit, tension and compression named, the slack and
buckling markers, the load arrows and the support symbols. The publisher hands
it the figures of every frame it draws; the page gets new text only when the
text changes, and at most four times a second (the publisher sends the last
text once frames stop coming).
"""

from __future__ import annotations

import time
from typing import Any

from . import scene

__all__ = ["Legend"]


class Legend:
    """The legend window of one viewer (shared by every tab).

    Parameters
    ----------
    gui : viser GuiApi
        The server's GUI, where the window is added.
    """

    def __init__(self, gui: Any) -> None:
        self.panel = gui.add_panel()
        with self.panel.add_tab("Legend"):
            self.html = gui.add_html("<div>Legend</div>")
        self.panel.float(x=12, y=-12, width=330)
        self.figures: dict | None = None
        self.content = ""
        self._pending: str | None = None
        self._sent_at = 0.0

    #: Seconds between two updates of the text at least.
    INTERVAL = 0.25

    def show(self, figures: dict, unit: str, largest_load: float = 0.0) -> int:
        """Show the legend of ``figures`` (:func:`~funicular.live.scene.force_legend`).

        Returns the bytes sent (0 when the text did not change).
        """
        self.figures = figures
        content = scene.legend_html(figures, unit, largest_load=largest_load)
        if content == self.content:
            self._pending = None
            return 0
        self._pending = content
        if time.monotonic() - self._sent_at < self.INTERVAL:
            return 0
        return self.flush()

    def flush(self) -> int:
        """Send the text held back by the rate limit, if any; returns the bytes sent."""
        content, self._pending = self._pending, None
        if content is None or content == self.content:
            return 0
        self.content = content
        self.html.content = content
        self._sent_at = time.monotonic()
        return len(content)
