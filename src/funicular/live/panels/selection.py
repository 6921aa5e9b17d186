"""The *Selection* folder: edit the selected particle or spring, connect a picked pair,
type a support's coordinates, snap to the drawing grid, select by symmetry."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...errors import ModelError
from .base import Panel

__all__ = ["SelectionPanel", "parse_vector"]

_AXES = "xyz"


def parse_vector(text: str, what: str) -> np.ndarray:
    """Three finite numbers from ``"fx, fy, fz"`` (commas or spaces), else ModelError.

    >>> parse_vector("0, 0; -5", "the load").tolist()
    [0.0, 0.0, -5.0]
    """
    parts = [p for p in str(text).replace(",", " ").replace(";", " ").split() if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ModelError(f"{what} must be three numbers like '0, 0, -5', got {text!r}") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ModelError(f"{what} must be three finite numbers like '0, 0, -5', got {text!r}")
    return np.array(values)


class SelectionPanel(Panel):
    """Supports, load and mass of the selected particle; rest length, stiffness of a spring."""

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        gui = app.server.gui
        with gui.add_folder("Selection"):
            self.selection_md = gui.add_markdown(
                "Nothing selected. Shift-click a second particle to connect."
            )

            self.fix_boxes = [gui.add_checkbox(f"Fixed {a}", False, disabled=True) for a in _AXES]
            for axis, box in enumerate(self.fix_boxes):
                box.on_update(
                    self.guard(
                        lambda e, axis=axis: self.set_fixed_axis(
                            axis, self.fix_boxes[axis].value, e.client
                        )
                    )
                )

            self.position_text = gui.add_text("Position (x, y, z)", "0, 0, 0", disabled=True)
            self.position_button = gui.add_button("Move support", disabled=True)
            self.position_button.on_click(
                self.guard(lambda e: self.move_to(self.position_text.value, e.client))
            )

            self.load_text = gui.add_text("Load (fx, fy, fz)", "0, 0, 0", disabled=True)
            self.load_button = gui.add_button("Apply load", disabled=True)
            self.load_button.on_click(
                self.guard(lambda e: self.apply_load(self.load_text.value, e.client))
            )

            self.mass_number, self.mass_button = self._number_and_button(
                "Mass", 1.0, 0.1, "Apply mass", self.apply_mass
            )
            self.rest_number, self.rest_button = self._number_and_button(
                "Rest length", 1.0, 0.01, "Apply rest length", self.apply_rest_length
            )
            self.k_number, self.k_button = self._number_and_button(
                "Stiffness", 1.0, 1.0, "Apply stiffness", self.apply_stiffness
            )

            self.delete_button = gui.add_button("Delete spring", disabled=True)
            self.delete_button.on_click(self.guard(lambda e: self.delete_spring(e.client)))

            self.connect_button = gui.add_button("Connect picked particles", disabled=True)
            self.connect_button.on_click(self.guard(lambda e: self.connect_picked(e.client)))

            self.mirror_buttons = gui.add_button_group("Add mirror in", ("x", "y", "x and y"))
            self.mirror_buttons.on_click(
                self.guard(
                    lambda e: app.selection.mirror(e.target.value.replace(" and ", ""), e.client)
                )
            )

            self.snap_box = gui.add_checkbox("Snap to grid", False)
            self.snap_box.on_update(self.guard(lambda e: self.show_grid()))
            self.step_number = gui.add_number("Grid step", 0.5, min=1e-6, step=0.1)
            self.step_number.on_update(self.guard(lambda e: self.show_grid()))

            self.clear_button = gui.add_button("Clear selection")
            self.clear_button.on_click(self.guard(lambda e: app.selection.select(None)))

    # ------------------------------------------------------------------ snapping
    def snap_step(self) -> float:
        """The drawing grid's step while *Snap to grid* is on, else 0 (no snapping)."""
        step = float(self.step_number.value)
        return step if self.snap_box.value and step > 0 else 0.0

    def plane_height(self) -> float:
        """The height of the drawing plane (the grid's origin in z)."""
        draw = getattr(self.app.panels, "draw", None)
        return float(draw.plane_number.value) if draw is not None else 0.0

    def show_grid(self) -> None:
        """Draw the drawing plane's grid at the snapping step while snapping is on."""
        draw = getattr(self.app.panels, "draw", None)
        if draw is None:
            return
        step = float(self.step_number.value)
        if step > 0:
            draw.ground.cell_size = step
            draw.ground.section_size = 5.0 * step
        draw.show_plane()
        if self.snap_box.value:
            draw.ground.visible = True

    def _number_and_button(
        self, label: str, initial: float, step: float, button: str, apply: Any
    ) -> tuple[Any, Any]:
        """A number box and the button that applies it (both off until something is selected)."""
        gui = self.app.server.gui
        number = gui.add_number(label, initial, step=step, disabled=True)
        press = gui.add_button(button, disabled=True)
        press.on_click(self.guard(lambda e: apply(number.value, e.client)))
        return number, press

    # ------------------------------------------------------------------ particle
    def _particle(self, client: Any) -> int | None:
        i = self.app.selection.particle()
        if i is None:
            self.app.refuse(client, "select a particle first")
        return i

    def set_fixed_axis(self, axis: int, fixed: bool, client: Any = None) -> None:
        """Fix or release the selected particle along one axis."""
        i = self._particle(client)
        if i is None:
            return
        mask = [a == axis for a in range(3)]
        session = self.app.session
        fn = session.fix if fixed else session.release
        word = "fixed" if fixed else "released"
        self.app.edit(f"particle {i} {word} in {_AXES[axis]}", client, fn, i, axes=mask)
        self.sync()

    def move_to(self, text: str, client: Any = None) -> None:
        """Move the selected support to the typed ``"x, y, z"`` (the model's coordinates).

        Only its restrained coordinates move; a free particle is refused.
        """
        i = self._particle(client)
        if i is None:
            return
        session = self.app.session
        if not session.model.fixed[i].any():
            self.app.refuse(client, f"particle {i} is not a support: fix it first")
            return
        try:
            p = parse_vector(text, f"the position of support {i}")
        except ModelError as exc:
            self.app.refuse(client, str(exc))
            return
        self.app.edit(f"support {i} moved", client, session.move_support, i, tuple(p))
        self.sync()

    def apply_load(self, text: str, client: Any = None) -> None:
        """Point load on the selected particle from ``"fx, fy, fz"``."""
        i = self._particle(client)
        if i is None:
            return
        try:
            force = parse_vector(text, f"the load on particle {i}")
        except ModelError as exc:
            self.app.refuse(client, str(exc))
            return
        self.app.edit(f"load on particle {i}", client, self.app.session.set_load, i, tuple(force))
        self.sync()

    def apply_mass(self, mass: float, client: Any = None) -> None:
        """Mass of the selected particle."""
        i = self._particle(client)
        if i is not None:
            session = self.app.session
            self.app.edit(f"mass of particle {i}", client, session.set_mass, i, float(mass))
            self.sync()

    # ------------------------------------------------------------------ spring
    def _spring(self, client: Any) -> int | None:
        s = self.app.selection.current_spring()
        if s is None:
            self.app.refuse(client, "select a spring first")
        return s

    def apply_rest_length(self, length: float, client: Any = None) -> None:
        """Rest length of the selected spring."""
        self._edit_spring("rest length", self.app.session.set_rest_lengths, length, client)

    def apply_stiffness(self, k: float, client: Any = None) -> None:
        """Stiffness of the selected spring."""
        self._edit_spring("stiffness", self.app.session.set_stiffness, k, client)

    def _edit_spring(self, what: str, fn: Any, value: float, client: Any) -> None:
        s = self._spring(client)
        if s is not None:
            self.app.edit(f"{what} of spring {s}", client, fn, float(value), springs=[s])
            self.sync()

    def delete_spring(self, client: Any = None) -> None:
        """Remove the selected spring."""
        s = self._spring(client)
        if s is not None:
            session = self.app.session
            ok, _ = self.app.edit(f"spring {s} deleted", client, session.remove_spring, s)
            if ok:
                self.app.selection.spring = None
            self.sync()

    def connect_picked(self, client: Any = None) -> None:
        """A new spring between the two picked particles (rest length: their distance)."""
        app = self.app
        picks = app.selection.particles[-2:]
        if len(picks) != 2:
            app.refuse(client, "pick two particles (click one, shift-click another)")
            return
        i, j = picks
        model = app.session.model
        k = float(np.median(model.springs_k)) if model.n_springs else 1e4
        ok, s = app.edit(
            f"spring added between {i} and {j}", client, app.session.add_spring, i, j, stiffness=k
        )
        if ok and s is not None:
            app.selection.spring = int(s)
        self.sync()

    # ------------------------------------------------------------------ widgets
    def sync(self) -> None:
        """Enable what applies to the selection and show its values."""
        app = self.app
        model = app.session.model
        picks = app.selection.picks()
        particle = picks[-1] if picks else None
        s = app.selection.current_spring()
        with app.quiet_widgets():
            for axis, box in enumerate(self.fix_boxes):
                box.disabled = particle is None
                box.value = bool(model.fixed[particle, axis]) if particle is not None else False
            for w in (self.load_text, self.load_button, self.mass_number, self.mass_button):
                w.disabled = particle is None
            support = particle is not None and bool(model.fixed[particle].any())
            self.position_text.disabled = self.position_button.disabled = not support
            if particle is not None:
                p = app.current_positions()[particle]
                self.position_text.value = ", ".join(f"{v:.6g}" for v in p)
                self.load_text.value = ", ".join(f"{v:g}" for v in model.loads[particle])
                self.mass_number.value = float(model.masses[particle])
            for w in (
                self.rest_number,
                self.rest_button,
                self.k_number,
                self.k_button,
                self.delete_button,
            ):
                w.disabled = s is None
            if s is not None:
                self.rest_number.value = float(model.springs_rest_lengths[s])
                self.k_number.value = float(model.springs_k[s])
            self.connect_button.disabled = len(picks) != 2
        self.selection_md.content = self._describe(picks, s)

    def _describe(self, picks: list[int], s: int | None) -> str:
        app = self.app
        model = app.session.model
        lines = []
        if picks:
            i = picks[-1]
            p = app.current_positions()[i]
            axes = "".join(a for a, f in zip(_AXES, model.fixed[i], strict=True) if f) or "free"
            lines.append(
                f"particle **{i}** ({axes}) at ({p[0]:.3g}, {p[1]:.3g}, {p[2]:.3g}), "
                f"mass {model.masses[i]:.4g}"
            )
            if len(picks) == 2:
                lines.append(f"picked pair: {picks[0]} – {picks[1]}")
        if s is not None:
            i, j = model.springs_ends[s]
            lines.append(
                f"spring **{s}** ({i}–{j}), rest length {model.springs_rest_lengths[s]:.4g}, "
                f"stiffness {model.springs_k[s]:.4g}"
            )
        return "\n\n".join(lines) or (
            "Nothing selected. Click a particle or spring; shift-click a second particle "
            "to connect."
        )
