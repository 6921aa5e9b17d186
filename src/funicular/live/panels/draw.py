"""The *Draw* folder: make a new net, place particles, draw chains, edit a selection.

Every button turns into one :class:`~funicular.live.drawing.Drawing` call, so
into session edits that undo; a refused one is shown in the page and changes
nothing. While the optimiser runs, drawing is refused (its result would
replace the edit).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import FunicularError, ModelError
from ...examples.nets import NETS, SUPPORTS, net
from ...session.settling import settling_drag
from ..drawing import Drawing, plane_point, springs_between
from ..publish import ROOT
from .base import Panel
from .selection import parse_vector

__all__ = ["DrawPanel", "parse_indices"]


def parse_indices(text: str, what: str = "particles") -> list[int]:
    """Indices from ``"0, 9, 90"`` or ranges ``"10-14"`` (commas or spaces), else ModelError.

    >>> parse_indices("0, 9 20-22")
    [0, 9, 20, 21, 22]
    """
    out: list[int] = []
    for part in str(text).replace(",", " ").replace(";", " ").split():
        lo, dash, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if dash else a
        except ValueError:
            raise ModelError(f"{what} must be indices like '0, 9, 20-22', got {text!r}") from None
        if b < a or b - a > 100_000:
            raise ModelError(f"{what}: the range {part!r} must run upwards (at most 100000)")
        out.extend(range(a, b + 1))
    if not out:
        raise ModelError(f"{what}: type one or more indices like '0, 9, 20-22'")
    return out


class DrawPanel(Panel):
    """New nets, particles placed by clicking, chains, subdivision, selection edits."""

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        gui = app.server.gui
        with gui.add_folder("Draw", expand_by_default=False):
            with gui.add_folder("New model"):
                self.net_dd = gui.add_dropdown("Net", NETS, initial_value="grid")
                self.nx_number = gui.add_number("nx", 10, min=2, step=1)
                self.ny_number = gui.add_number("ny", 10, min=2, step=1)
                self.spacing_number = gui.add_number("Spacing", 1.0, min=1e-6, step=0.1)
                self.rings_number = gui.add_number("Rings", 5, min=1, step=1)
                self.spokes_number = gui.add_number("Spokes", 12, min=3, step=1)
                self.radius_number = gui.add_number("Radius", 5.0, min=1e-6, step=0.5)
                self.links_number = gui.add_number("Links n", 10, min=1, step=1)
                self.span_number = gui.add_number("Span", 10.0, min=1e-6, step=0.5)
                self.supports_dd = gui.add_dropdown("Supports", SUPPORTS, initial_value="none")
                self.net_mass_number = gui.add_number("Net mass", 1.0, min=0.0, step=0.1)
                self.net_k_number = gui.add_number("Net stiffness", 1e4, min=1e-9, step=100.0)
                self.create_button = gui.add_button("Create")
                self.create_button.on_click(self.guard(lambda e: self.create(e.client)))

            with gui.add_folder("Particles and springs"):
                self.click_box = gui.add_checkbox("Click adds particles", False)
                self.plane_number = gui.add_number("Plane height", 0.0, step=0.5)
                self.click_box.on_update(self.guard(lambda e: self.show_plane()))
                self.plane_number.on_update(self.guard(lambda e: self.show_plane()))
                self.chain_number = gui.add_number("Chain links", 5, min=1, step=1)
                self.chain_button = gui.add_button("Draw chain")
                self.chain_button.on_click(self.guard(lambda e: self.draw_chain(e.client)))
                self.subdivide_number = gui.add_number("Subdivide into", 2, min=2, step=1)
                self.subdivide_button = gui.add_button("Subdivide spring")
                self.subdivide_button.on_click(self.guard(lambda e: self.subdivide(e.client)))
                self.delete_button = gui.add_button("Delete selected")
                self.delete_button.on_click(self.guard(lambda e: self.delete(e.client)))

            with gui.add_folder("Several selected"):
                self.count_md = gui.add_markdown("Nothing selected.")
                self.pick_text = gui.add_text("Select particles", "")
                self.pick_button = gui.add_button("Select")
                self.pick_button.on_click(
                    self.guard(lambda e: self.select_typed(self.pick_text.value, e.client))
                )
                self.fix_button = gui.add_button("Fix selected")
                self.fix_button.on_click(self.guard(lambda e: self.fix(True, e.client)))
                self.release_button = gui.add_button("Release selected")
                self.release_button.on_click(self.guard(lambda e: self.fix(False, e.client)))
                self.mass_number = gui.add_number("Selected mass", 1.0, min=0.0, step=0.1)
                self.mass_button = gui.add_button("Set mass")
                self.mass_button.on_click(
                    self.guard(lambda e: self.set_mass(self.mass_number.value, e.client))
                )
                self.load_text = gui.add_text("Selected load", "0, 0, -1")
                self.load_button = gui.add_button("Set load")
                self.load_button.on_click(
                    self.guard(lambda e: self.set_load(self.load_text.value, e.client))
                )
                self.k_number = gui.add_number("Selected stiffness", 1000.0, min=1e-9, step=100.0)
                self.k_button = gui.add_button("Set stiffness")
                self.k_button.on_click(
                    self.guard(lambda e: self.set_stiffness(self.k_number.value, e.client))
                )
                self.rest_number = gui.add_number("Selected rest length", 1.0, min=0.0, step=0.1)
                self.rest_button = gui.add_button("Set rest length")
                self.rest_button.on_click(
                    self.guard(lambda e: self.set_rest_length(self.rest_number.value, e.client))
                )
                self.group_text = gui.add_text("Group name", "ribs")
                self.group_button = gui.add_button("Set group")
                self.group_button.on_click(
                    self.guard(lambda e: self.set_group(self.group_text.value, e.client))
                )
        self.ground = app.server.scene.add_grid(
            f"{ROOT}/drawing_plane", width=20.0, height=20.0, visible=False
        )
        self._hooked = False

    # ------------------------------------------------------------------ helpers
    @property
    def drawing(self) -> Drawing:
        return Drawing(self.app.session)

    def _run(self, what: str, client: Any, fn: Any, *args: Any, **kwargs: Any) -> tuple[bool, Any]:
        """One drawing action through ``app.edit``; refused while the optimiser runs."""
        goals = getattr(self.app.panels, "goals", None)
        if goals is not None and goals.optimiser.running:
            self.app.refuse(client, f"{what}: the optimiser is running; stop it first")
            return False, None
        ok, out = self.app.edit(what, client, fn, *args, **kwargs)
        if ok:
            self.sync()
        return ok, out

    def selected_particles(self) -> list[int]:
        """The selected particles (still in the model), in the order picked."""
        return list(dict.fromkeys(self.app.selection.picks()))

    def selected_springs(self) -> list[int]:
        """The selected spring, else the springs between the selected particles."""
        s = self.app.selection.current_spring()
        if s is not None:
            return [s]
        return springs_between(self.app.session.model, self.selected_particles())

    # ------------------------------------------------------------------ new model
    def net_parameters(self) -> tuple[str, dict[str, Any]]:
        """The net the *New model* widgets describe (kind, parameters)."""
        kind = self.net_dd.value
        common = {
            "supports": self.supports_dd.value,
            "mass": float(self.net_mass_number.value),
            "stiffness": float(self.net_k_number.value),
        }
        if kind == "grid":
            size = {"nx": self.nx_number.value, "ny": self.ny_number.value}
            return kind, {**size, "spacing": float(self.spacing_number.value), **common}
        if kind == "radial":
            size = {"rings": self.rings_number.value, "spokes": self.spokes_number.value}
            return kind, {**size, "radius": float(self.radius_number.value), **common}
        if kind == "chain":
            return kind, {"n": self.links_number.value, "span": float(self.span_number.value),
                          **common}  # fmt: skip
        return kind, {}

    def create(self, client: Any = None) -> None:
        """Replace the model by the net the panel describes (one undo step).

        The clock starts again from 0; the drag is the new net's settling drag
        (``LiveApp``'s ``drag``), or the one set by hand, kept.
        """
        kind, params = self.net_parameters()
        ok, _ = self._run(f"new {kind} net", client, self._create, kind, params)
        if ok:
            self.app.session.flush()
            self.app.selection.select(None)
            self.app.publisher.reset(self.app.session.model)
            self.app.panels.loads.restart(self.app.session.model)
            self.app.panels.sync()
            for c in self.app.server.get_clients().values():
                self.app.frame_client(c)
            self.show_plane()

    def _create(self, kind: str, params: dict[str, Any]) -> None:
        app = self.app
        session = app.session
        model = net(kind, **params)
        drag = settling_drag(model) if app.auto_drag else float(app.dynamics.drag)
        with session.undo_step():
            session.replace_model(model, restart=True)
            session.set_drag(drag)

    # ------------------------------------------------------------------ particles
    def show_plane(self) -> None:
        """Show the drawing plane's grid while clicking adds particles (or the model is empty)."""
        model = self.app.session.model
        x = self.app.current_positions()
        centre = x.mean(axis=0) if len(x) else np.zeros(3)
        span = float(np.ptp(x[:, :2], axis=0).max()) if len(x) > 1 else 10.0
        size = max(10.0, 2.0 * span)
        self.ground.width = self.ground.height = size
        self.ground.position = (float(centre[0]), float(centre[1]), float(self.plane_number.value))
        self.ground.visible = bool(self.click_box.value) or model.n_particles == 0

    def place_particle(self, origin: Any, direction: Any, client: Any = None) -> bool:
        """With *Click adds particles*: a click on empty space places a particle on the plane.

        The new particle is joined by a spring to the selected particle, if any, and
        becomes the selection, so clicks in a row draw a polyline.
        """
        if not self.click_box.value:
            return False
        try:
            p = plane_point(origin, direction, float(self.plane_number.value))
        except ModelError as exc:
            self.app.refuse(client, str(exc))
            return True
        start = self.app.selection.particle()
        k = float(self.net_k_number.value)
        ok, i = self._run(
            f"particle added at ({p[0]:.3g}, {p[1]:.3g}, {p[2]:.3g})",
            client,
            self.drawing.add_particle,
            p,
            mass=float(self.net_mass_number.value),
            from_particle=start,
            stiffness=k,
        )
        if ok and i is not None:
            self.app.selection.select(int(i))
        return True

    def draw_chain(self, client: Any = None) -> None:
        """A chain of *Chain links* springs between the last two picked particles."""
        picks = self.app.selection.picks()[-2:]
        if len(picks) != 2:
            self.app.refuse(client, "draw chain: pick two particles (click one, shift-click one)")
            return
        n = int(self.chain_number.value)
        i, j = picks
        self._run(
            f"chain of {n} between {i} and {j}",
            client,
            self.drawing.draw_chain,
            i,
            j,
            n,
            mass=float(self.net_mass_number.value),
            stiffness=float(self.net_k_number.value),
        )

    def subdivide(self, client: Any = None) -> None:
        """Cut the selected spring into *Subdivide into* pieces."""
        s = self.app.selection.current_spring()
        if s is None:
            self.app.refuse(client, "subdivide: select a spring first")
            return
        n = int(self.subdivide_number.value)
        ok, _ = self._run(f"spring {s} cut into {n}", client, self.drawing.subdivide, s, n)
        if ok:
            self.app.selection.select(None)

    def delete(self, client: Any = None) -> None:
        """Delete the selected spring, or the selected particles with their springs."""
        s = self.app.selection.current_spring()
        if s is not None:
            ok, _ = self._run(f"spring {s} deleted", client, self.drawing.delete_springs, [s])
        else:
            chosen = self.selected_particles()
            what = f"{len(chosen)} particle(s) deleted"
            ok, _ = self._run(what, client, self.drawing.delete_particles, chosen)
        if ok:
            self.app.selection.select(None)

    # ------------------------------------------------------------------ several
    def select_typed(self, text: str, client: Any = None) -> None:
        """Select the particles typed as indices (``0, 9, 90-99``)."""
        try:
            chosen = parse_indices(text)
            n = self.app.session.model.n_particles
            bad = [i for i in chosen if not 0 <= i < n]
            if bad:
                raise ModelError(f"particle {bad[0]} does not exist (the model has {n} particles)")
        except FunicularError as exc:
            self.app.refuse(client, f"select: {exc}")
            return
        self.app.selection.select_many(chosen)
        self.sync()

    def fix(self, fixed: bool, client: Any = None) -> None:
        """Fix (or release) every selected particle on all axes: one undo step."""
        chosen = self.selected_particles()
        word = "fixed" if fixed else "released"
        fn = self.drawing.fix if fixed else self.drawing.release
        self._run(f"{len(chosen)} particle(s) {word}", client, fn, chosen)

    def set_mass(self, mass: float, client: Any = None) -> None:
        chosen = self.selected_particles()
        self._run(f"mass of {len(chosen)} particle(s)", client, self.drawing.set_mass, chosen,
                  float(mass))  # fmt: skip

    def set_load(self, text: str, client: Any = None) -> None:
        chosen = self.selected_particles()
        try:
            force = parse_vector(text, "the load")
        except ModelError as exc:
            self.app.refuse(client, str(exc))
            return
        self._run(f"load on {len(chosen)} particle(s)", client, self.drawing.set_load, chosen,
                  tuple(force))  # fmt: skip

    def set_stiffness(self, k: float, client: Any = None) -> None:
        chosen = self.selected_springs()
        self._run(f"stiffness of {len(chosen)} spring(s)", client, self.drawing.set_stiffness,
                  chosen, float(k))  # fmt: skip

    def set_rest_length(self, length: float, client: Any = None) -> None:
        chosen = self.selected_springs()
        self._run(f"rest length of {len(chosen)} spring(s)", client,
                  self.drawing.set_rest_length, chosen, float(length))  # fmt: skip

    def set_group(self, name: str, client: Any = None) -> None:
        chosen = self.selected_springs()
        self._run(f"{len(chosen)} spring(s) grouped", client, self.drawing.set_group, chosen,
                  str(name))  # fmt: skip

    # ------------------------------------------------------------------ widgets
    def sync(self) -> None:
        """Say what is selected (and, the first time, take the clicks on empty space)."""
        if not self._hooked:  # the app builds its selection after the panels
            self.app.selection.on_empty_click.append(self.place_particle)
            self._hooked = True
        particles = self.selected_particles()
        springs = self.selected_springs()
        if not particles and not springs:
            self.count_md.content = "Nothing selected. Shift-click or shift-drag a box to add."
        else:
            self.count_md.content = (
                f"**{len(particles)}** particle(s), **{len(springs)}** spring(s) selected"
            )
