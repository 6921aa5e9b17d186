"""The legend on the canvas: a small floating window over the scene's lower left corner.

It shows what the colours and symbols of the scene mean for the form drawn
now (:func:`funicular.live.scene.legend_html`): the colour scale of the member
forces with its numbers and unit, tension and compression named, the slack and
buckling markers, the load arrows and the support symbols. The publisher hands
it the figures of every frame it draws; the page gets new text only when the
text changes.
"""

from __future__ import annotations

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

    def show(self, figures: dict, unit: str, largest_load: float = 0.0) -> int:
        """Show the legend of ``figures`` (:func:`~funicular.live.scene.force_legend`).

        Returns the bytes sent (0 when the text did not change).
        """
        self.figures = figures
        content = scene.legend_html(figures, unit, largest_load=largest_load)
        if content == self.content:
            return 0
        self.content = content
        self.html.content = content
        return len(content)
