"""The *View* folder: hanging or standing form, the surface, framing the camera."""

from __future__ import annotations

from typing import Any

from .base import Panel

__all__ = ["ViewPanel"]


class ViewPanel(Panel):
    """How the form is drawn; changes nothing in the session."""

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        gui = app.server.gui
        with gui.add_folder("View", expand_by_default=False):
            self.standing_box = gui.add_checkbox("Standing (inverted)", False)
            self.standing_box.on_update(
                self.guard(lambda e: self.set_standing(self.standing_box.value))
            )

            self.surface_box = gui.add_checkbox("Surface", False)
            self.surface_box.on_update(self.guard(lambda e: app.publisher.publish_now()))

            self.frame_button = gui.add_button("Frame model")
            self.frame_button.on_click(
                self.guard(lambda e: app.frame_client(e.client) if e.client else None)
            )

    def set_standing(self, standing: bool) -> None:
        """Show the hanging form or its inversion (the standing form)."""
        self.app.standing = bool(standing)
        self.app.publisher.redraw_colors()
        self.app.publisher.publish_now()
