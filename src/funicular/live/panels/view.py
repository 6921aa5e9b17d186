"""The *View* folder: hanging or standing form, the surface, view presets, framing."""

from __future__ import annotations

from typing import Any

from .. import scene
from .base import Panel

__all__ = ["ViewPanel"]

_PRESETS = ("Top", "Front", "Side", "Iso")


class ViewPanel(Panel):
    """How the form is drawn and looked at; changes nothing in the session.

    The control panel is docked on the right, so the canvas is the part of the
    window it leaves free: *Frame model* and the view presets (top, front,
    side, iso) fit the whole net into that canvas, for its width and height.
    """

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        gui = app.server.gui
        gui.main_panel.dock_right()
        #: The preset *Frame model* uses (the last one chosen).
        self.view = "iso"
        with gui.add_folder("View", expand_by_default=False):
            self.standing_box = gui.add_checkbox("Standing (inverted)", False)
            self.standing_box.on_update(
                self.guard(lambda e: self.set_standing(self.standing_box.value))
            )

            self.surface_box = gui.add_checkbox("Surface", False)
            self.surface_box.on_update(self.guard(lambda e: app.publisher.publish_now()))

            self.preset_buttons = gui.add_button_group("View from", _PRESETS)
            self.preset_buttons.on_click(
                self.guard(lambda e: self.look(e.target.value.lower(), e.client))
            )

            self.frame_button = gui.add_button("Frame model")
            self.frame_button.on_click(
                self.guard(lambda e: self.frame(e.client) if e.client else None)
            )

    def set_standing(self, standing: bool) -> None:
        """Show the hanging form or its inversion (the standing form), framed anew."""
        self.app.standing = bool(standing)
        self.app.publisher.redraw_colors()
        self.app.publisher.publish_now()
        for client in self.app.server.get_clients().values():
            self.frame(client)

    def look(self, view: str, client: Any = None) -> None:
        """Look at the whole net from the preset ``view`` (top, front, side, iso)."""
        self.view = view
        if client is not None:
            self.frame(client)

    def frame(self, client: Any) -> None:
        """Point ``client``'s camera at the whole net as drawn, from the chosen preset."""
        app = self.app
        shown = app.publisher.last_shown if hasattr(app, "publisher") else None
        if shown is None or len(shown) != app.session.model.n_particles:
            shown = scene.display_positions(app.session.model, app.current_positions(),
                                            app.standing)  # fmt: skip
        camera = client.camera
        try:  # known once the tab has reported its camera
            fov, aspect = float(camera.fov), float(camera.aspect)
        except (AssertionError, AttributeError):
            fov, aspect = 1.3, 1.0
        eye, target, up = scene.camera_view(shown, self.view, fov=fov, aspect=aspect)
        camera.up_direction = tuple(up)
        camera.position = tuple(eye)
        camera.look_at = tuple(target)
