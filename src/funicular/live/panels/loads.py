"""The *Loads and lengths* folder: gravity, rest length and stiffness scales, damping, drag."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...model import Model
from .base import Panel

__all__ = ["LoadsPanel"]


class LoadsPanel(Panel):
    """Global edits of the whole net, relative to the model as opened.

    Attributes
    ----------
    gravity_direction : (3,) array
        The unit direction of the opened model's gravity (-z when it had none):
        the gravity slider sets the magnitude along it.
    """

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        self.gravity_direction = np.array([0.0, 0.0, -1.0])
        self._gravity0 = 9.81
        self._length_scale = 1.0
        self._stiffness_scale = 1.0
        gui = app.server.gui
        with gui.add_folder("Loads and lengths"):
            self.gravity_slider = gui.add_slider(
                "Gravity", min=0.0, max=30.0, step=0.01, initial_value=9.81
            )
            self.gravity_slider.on_update(
                self.guard(lambda e: self.set_gravity(self.gravity_slider.value, e.client))
            )

            self.length_slider = gui.add_slider(
                "Length scale", min=0.5, max=2.0, step=0.01, initial_value=1.0
            )
            self.length_slider.on_update(
                self.guard(lambda e: self.set_length_scale(self.length_slider.value, e.client))
            )

            self.stiffness_number = gui.add_number("Stiffness scale", 1.0, step=0.1)
            self.stiffness_number.on_update(
                self.guard(
                    lambda e: self.set_stiffness_scale(self.stiffness_number.value, e.client)
                )
            )

            self.damping_number = gui.add_number("Damping", 0.0, step=0.1)
            self.damping_number.on_update(
                self.guard(lambda e: self.set_damping(self.damping_number.value, e.client))
            )

            self.drag_number = gui.add_number("Drag", 0.0, step=0.1)
            self.drag_number.on_update(
                self.guard(lambda e: self.set_drag(self.drag_number.value, e.client))
            )

    def restart(self, model: Model) -> None:
        """Take ``model`` (as opened or reset) as the reference of the scales."""
        g = np.asarray(model.gravity, dtype=float)
        gnorm = float(np.linalg.norm(g))
        self.gravity_direction = g / gnorm if gnorm > 0 else np.array([0.0, 0.0, -1.0])
        self._gravity0 = gnorm
        self._length_scale = self._stiffness_scale = 1.0

    def sync(self) -> None:
        with self.app.quiet_widgets():
            self.gravity_slider.value = round(self._gravity0, 2)
            self.length_slider.value = 1.0
            self.stiffness_number.value = 1.0
            self.damping_number.value = 0.0
            self.drag_number.value = float(self.app.dynamics.drag)

    def set_gravity(self, magnitude: float, client: Any = None) -> None:
        """Gravity of ``magnitude`` along the model's gravity direction."""
        g = float(magnitude)
        if not math.isfinite(g) or g < 0:
            self.app.refuse(client, f"gravity must be a finite number >= 0, got {magnitude!r}")
            return
        session = self.app.session
        self.app.edit(
            f"gravity {g:g}", client, session.set_gravity, tuple(self.gravity_direction * g)
        )

    def set_length_scale(self, factor: float, client: Any = None) -> None:
        """All rest lengths ``factor`` times those of the model as opened."""
        ok = self._rescale("length scale", "rest lengths", factor, self._length_scale, client)
        if ok:
            self._length_scale = float(factor)

    def set_stiffness_scale(self, factor: float, client: Any = None) -> None:
        """All stiffnesses ``factor`` times those of the model as opened."""
        ok = self._rescale("stiffness scale", "stiffness", factor, self._stiffness_scale, client)
        if ok:
            self._stiffness_scale = float(factor)

    def _rescale(self, name: str, what: str, factor: float, now: float, client: Any) -> bool:
        """Scale ``what`` from ``now`` times the opened values to ``factor`` times them."""
        f = float(factor)
        if not math.isfinite(f) or f <= 0:
            self.app.refuse(client, f"{name} must be > 0, got {factor!r}")
            return False
        session = self.app.session
        fn = session.set_rest_lengths if what == "rest lengths" else session.set_stiffness
        ok, _ = self.app.edit(f"{what} × {f:g}", client, fn, scale=f / now)
        return ok

    def set_damping(self, c: float, client: Any = None) -> None:
        """Damping coefficient of every spring."""
        self.app.edit(f"damping {float(c):g}", client, self.app.session.set_damping, float(c))

    def set_drag(self, c: float, client: Any = None) -> None:
        """Viscous drag on every particle."""
        ok, _ = self.app.edit(f"drag {float(c):g}", client, self.app.session.set_drag, float(c))
        if ok:
            self.app.dynamics = self.app.dynamics.replace(drag=float(c))
