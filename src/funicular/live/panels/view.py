"""The *View* folder: hanging or standing form, the surface, view presets, framing."""

from __future__ import annotations

import math
from typing import Any

from .. import scene
from ..files import brief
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

            self.datum_text = gui.add_text("Standing datum z", "")
            self.datum_text.on_update(
                self.guard(lambda e: self.set_datum(self.datum_text.value, e.client))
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

    def set_datum(self, text: str, client: Any = None) -> None:
        """Mirror the standing form about the height ``text`` (its ground: supports on it stay
        where they are); blank: about the highest support's level. Also what a standing
        export from the page uses. A value that is not a finite number is refused, and the
        field shows the datum in use again."""
        text = str(text).strip()
        if not text:
            value = None
        else:
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                shown = "" if self.app.standing_datum is None else repr(self.app.standing_datum)
                self.datum_text.value = shown
                self.app.refuse(client, f"standing datum: {brief(text, 20)!r} is not a number")
                return
        self.app.standing_datum = value
        if self.app.standing:
            self.app.publisher.publish_now()
        self.app.note(
            "standing form mirrored about "
            + ("the highest support's level" if value is None else f"z = {value:g}")
        )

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
                                            app.standing, app.standing_datum)  # fmt: skip
        camera = client.camera
        try:  # known once the tab has reported its camera
            fov, aspect = float(camera.fov), float(camera.aspect)
        except (AssertionError, AttributeError):
            fov, aspect = 1.3, 1.0
        eye, target, up = scene.camera_view(shown, self.view, fov=fov, aspect=aspect)
        camera.up_direction = tuple(up)
        camera.position = tuple(eye)
        camera.look_at = tuple(target)
