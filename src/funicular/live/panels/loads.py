"""The *Loads and lengths* folder: gravity, rest length and stiffness scales, damping, drag."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...model import Model
from ...operations import Behavior
from .base import Panel

__all__ = ["LoadsPanel"]

TENSION_ONLY = int(Behavior.TENSION_ONLY)


class LoadsPanel(Panel):
    """Global edits of the whole net; the scales are relative to a reference model.

    Every widget shows the session's model: the gravity its magnitude, each scale
    the median ratio of the model's rest lengths (stiffnesses) to the reference's,
    the damping the springs' median, the drag the session's. The reference is the
    model as opened, created or reset; an edit of the topology makes the model as
    it is then the reference (scale 1).

    Attributes
    ----------
    gravity_direction : (3,) array
        The unit direction of the model's gravity (the last one it had; -z when it
        never had any): the gravity slider sets the magnitude along it.
    """

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        self.gravity_direction = np.array([0.0, 0.0, -1.0])
        self._reference: Model | None = None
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
            self.damping_number.precision = self.drag_number.precision = 4  # shown: 4 decimals
            self.drag_number.on_update(
                self.guard(lambda e: self.set_drag(self.drag_number.value, e.client))
            )

            self.cables_box = gui.add_checkbox("Tension only (cables)", False)
            self.cables_box.on_update(
                self.guard(lambda e: self.set_tension_only(self.cables_box.value, e.client))
            )

    def restart(self, model: Model) -> None:
        """Take ``model`` (as opened, created or reset) as the reference of the scales."""
        self._reference = model
        self._take_direction(model)

    def _take_direction(self, model: Model) -> None:
        g = np.asarray(model.gravity, dtype=float)
        gnorm = float(np.linalg.norm(g))
        if gnorm > 0:
            self.gravity_direction = g / gnorm

    def scales(self) -> tuple[float, float]:
        """(length scale, stiffness scale) of the session's model against the reference."""
        model = self.app.session.model
        ref = self._reference
        if (
            ref is None
            or ref.n_springs != model.n_springs
            or not np.array_equal(ref.springs_ends, model.springs_ends)
        ):
            self._reference = ref = model  # a new topology: the scales start again
        return (
            _ratio(model.springs_rest_lengths, ref.springs_rest_lengths),
            _ratio(model.springs_k, ref.springs_k),
        )

    def refresh(self) -> None:
        model = self.app.session.model
        self._take_direction(model)
        length, stiffness = self.scales()
        damping = float(np.median(model.springs_damping)) if model.n_springs else 0.0
        with self.app.quiet_widgets():
            self.gravity_slider.value = min(round(float(np.linalg.norm(model.gravity)), 2), 30.0)
            self.length_slider.value = min(max(round(length, 2), 0.5), 2.0)
            self.stiffness_number.value = round(stiffness, 6)
            self.damping_number.value = round(damping, 6)
            self.drag_number.value = round(float(self.app.session.drag), 6)
            self.cables_box.value = bool(
                model.n_springs and (model.springs_behavior == TENSION_ONLY).all()
            )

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
        """All rest lengths ``factor`` times those of the reference model."""
        self._rescale("length scale", "rest lengths", factor, self.scales()[0], client)

    def set_stiffness_scale(self, factor: float, client: Any = None) -> None:
        """All stiffnesses ``factor`` times those of the reference model."""
        self._rescale("stiffness scale", "stiffness", factor, self.scales()[1], client)

    def _rescale(self, name: str, what: str, factor: float, now: float, client: Any) -> bool:
        """Scale ``what`` from ``now`` times the reference values to ``factor`` times them."""
        f = float(factor)
        if not math.isfinite(f) or f <= 0:
            self.app.refuse(client, f"{name} must be > 0, got {factor!r}")
            return False
        session = self.app.session
        fn = session.set_rest_lengths if what == "rest lengths" else session.set_stiffness
        ok, _ = self.app.edit(f"{what} × {f:g}", client, fn, scale=f / now)
        return ok

    def set_tension_only(self, on: bool, client: Any = None) -> None:
        """Every spring a cable (slack when shorter than its rest length), as the CLI's
        ``--tension-only``; off, the springs behave as in the reference model again
        (elastic where the topology changed since)."""
        session = self.app.session
        if on:
            self.app.edit("every spring a cable", client, session.set_behavior, "tension_only")
            return
        model, ref = session.model, self._reference
        same = ref is not None and np.array_equal(ref.springs_ends, model.springs_ends)
        behavior = ref.springs_behavior.tolist() if same else "elastic"
        self.app.edit("springs as drawn", client, session.set_behavior, behavior)

    def set_damping(self, c: float, client: Any = None) -> None:
        """Damping coefficient of every spring."""
        self.app.edit(f"damping {float(c):g}", client, self.app.session.set_damping, float(c))

    def set_drag(self, c: float, client: Any = None) -> None:
        """Viscous drag on every particle."""
        ok, _ = self.app.edit(f"drag {float(c):g}", client, self.app.session.set_drag, float(c))
        if ok:  # a drag set by hand is kept for the models opened or created after
            self.app.dynamics = self.app.dynamics.replace(drag=float(c))
            self.app.auto_drag = False


def _ratio(values: np.ndarray, reference: np.ndarray) -> float:
    """The median of ``values / reference`` where both are finite and > 0 (1 if nowhere).

    >>> _ratio(np.array([2.0, 4.0, np.inf]), np.array([1.0, 2.0, 1.0]))
    2.0
    """
    ok = np.isfinite(values) & np.isfinite(reference) & (values > 0) & (reference > 0)
    return float(np.median(values[ok] / reference[ok])) if ok.any() else 1.0
