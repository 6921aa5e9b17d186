"""The *Goals* folder: goals from the selection, what may change, Optimise / Stop.

The goal list (:class:`~funicular.live.goals.GoalBoard`) and the optimiser
(:class:`~funicular.live.goals.Optimiser`) belong to the server, so every tab
shows the same goals and a run goes on when the tab that started it closes.
Position goals are drawn in the scene: a marker at each target and a ghost line
from the particle to it.
"""

from __future__ import annotations

import json
import math
import threading
import time
from typing import Any

import numpy as np

from ...design.goals_file import METHODS
from ...design.parameters import PARAMETER_KINDS
from ...errors import FunicularError, ModelError
from ..access import markdown_literal
from ..drawing import springs_between
from ..files import failure, read_upload, upload_name
from ..goals import GoalBoard, Optimiser, Progress
from ..publish import ROOT
from .base import Panel

__all__ = ["GoalsPanel"]

_TARGET = (40, 160, 255)
_SCOPES = ("all", "selection")
#: The *Method* choices: "auto" is the optimiser's own choice (L-BFGS-B without
#: constraints, SLSQP with them), then SciPy's methods by name.
_METHODS = ("auto", *METHODS)


def _bound(text: str, what: str) -> float | None:
    """A bound typed in a text box: a number, or blank for none."""
    text = str(text).strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ModelError(f"{what} must be a number or blank, got {text!r}") from None
    if not math.isfinite(value):
        raise ModelError(f"{what} must be finite, got {text!r}")
    return value


class GoalsPanel(Panel):
    """Goals of the selection and of the whole model, parameters, the optimiser's buttons."""

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        self.board = GoalBoard()
        self.optimiser = Optimiser(lambda: self.app.session, self.board, rate=5.0)
        self._drawn = (-1, -1.0)
        self._lock = threading.Lock()
        gui = app.server.gui
        with gui.add_folder("Goals", expand_by_default=False):
            self.list_md = gui.add_markdown("No goals yet: select particles or springs.")
            self.progress_md = gui.add_markdown("")
            self.iterations_number = gui.add_number("Max iterations", 1000, min=1, step=10)
            self.method_dd = gui.add_dropdown("Method", _METHODS, initial_value="auto")
            self.method_dd.on_update(self.guard(lambda e: self.choose_method(e.client)))
            self.optimise_button = gui.add_button("Optimise")
            self.optimise_button.on_click(self.guard(lambda e: self.optimise(e.client)))
            self.stop_button = gui.add_button("Stop optimising", disabled=True)
            self.stop_button.on_click(self.guard(lambda e: self.stop(e.client)))
            with gui.add_folder("Of the selection"):
                self.height_number = gui.add_number("Target z", 0.0, step=0.001)
                self.height_button = gui.add_button("Target height")
                self.height_button.on_click(
                    self.guard(lambda e: self.target_height(self.height_number.value, e.client))
                )
                self.here_button = gui.add_button("Height here")
                self.here_button.on_click(
                    self.guard(lambda e: self.target_height("here", e.client))
                )
                self.pin_button = gui.add_button("Pin position")
                self.pin_button.on_click(self.guard(lambda e: self.pin(e.client)))
                self.force_number = gui.add_number("Target force value", 1.0, step=0.1)
                self.force_button = gui.add_button("Target force")
                self.force_button.on_click(
                    self.guard(lambda e: self.target_force(self.force_number.value, e.client))
                )
                self.length_number = gui.add_number("Target length value", 1.0, min=0.0, step=0.1)
                self.length_button = gui.add_button("Target length")
                self.length_button.on_click(
                    self.guard(lambda e: self.target_length(self.length_number.value, e.client))
                )
                self.equal_force_button = gui.add_button("Equal forces")
                self.equal_force_button.on_click(self.guard(lambda e: self.equal_forces(e.client)))
                self.equal_length_button = gui.add_button("Equal lengths")
                self.equal_length_button.on_click(
                    self.guard(lambda e: self.equal_lengths(e.client))
                )
                self.reaction_number = gui.add_number("Reaction z", 0.0, step=1.0)
                self.reaction_button = gui.add_button("Reaction")
                self.reaction_button.on_click(
                    self.guard(lambda e: self.reaction(self.reaction_number.value, e.client))
                )
            with gui.add_folder("Of the whole model"):
                self.load_path_number = gui.add_number("Load path weight", 1e-3, min=0.0, step=1e-6)
                self.load_path_button = gui.add_button("Minimise load path")
                self.load_path_button.on_click(
                    self.guard(lambda e: self.load_path(self.load_path_number.value, e.client))
                )
                self.tension_box = gui.add_checkbox("Tension only", False)
                self.tension_box.on_update(
                    self.guard(lambda e: self.tension_only(self.tension_box.value, e.client))
                )
            with gui.add_folder("Edit a goal"):
                self.goal_number = gui.add_number("Goal number", 1, min=1, step=1)
                self.weight_number = gui.add_number("Weight", 1.0, min=0.0, step=1e-6)
                self.weight_button = gui.add_button("Re-weight")
                self.weight_button.on_click(
                    self.guard(
                        lambda e: self.reweight(
                            self.goal_number.value, self.weight_number.value, e.client
                        )
                    )
                )
                self.remove_button = gui.add_button("Remove goal")
                self.remove_button.on_click(
                    self.guard(lambda e: self.remove(self.goal_number.value, e.client))
                )
                self.met_number = gui.add_number(
                    "Met within", self.board.tolerance, min=0.0, step=1e-6
                )
                self.met_number.on_update(
                    self.guard(lambda e: self.met_within(self.met_number.value, e.client))
                )
            with gui.add_folder("May change"):
                self.params_md = gui.add_markdown("Nothing yet: allow rest lengths, say.")
                self.kind_dd = gui.add_dropdown(
                    "Parameter", PARAMETER_KINDS, initial_value="rest_length"
                )
                self.scope_dd = gui.add_dropdown("For", _SCOPES, initial_value="all")
                self.low_text = gui.add_text("Min", "")
                self.high_text = gui.add_text("Max", "")
                self.allow_button = gui.add_button("Allow")
                self.allow_button.on_click(self.guard(lambda e: self.allow(e.client)))
                self.forbid_button = gui.add_button("Forbid")
                self.forbid_button.on_click(
                    self.guard(lambda e: self.forbid(self.kind_dd.value, e.client))
                )
            self.download_button = gui.add_button("Download goals JSON")
            self.download_button.on_click(self.guard(lambda e: self.download(e.client)))
            self.upload_button = gui.add_upload_button(
                "Open goals file", mime_type="application/json"
            )
            self.upload_button.on_upload(
                self.guard(lambda e: self.open_upload(self.upload_button.value, e.client))
            )
        sc = app.server.scene
        self.targets_handle = sc.add_point_cloud(
            f"{ROOT}/goal_targets",
            np.zeros((0, 3), np.float32),
            _TARGET,
            point_size=0.2,
            point_shape="diamond",
            point_shading="flat",
            precision="float32",
        )
        self.ghosts_handle = sc.add_line_segments(
            f"{ROOT}/goal_ghosts",
            np.zeros((1, 2, 3), np.float32),
            _TARGET,
            thickness=2.0,
            thickness_units="screen",
            visible=False,
        )
        self.board.subscribe(lambda board: self.show())
        self.optimiser.subscribe(self.on_progress)
        self._hooked = False

    # ------------------------------------------------------------------ helpers
    def _state(self) -> tuple[Any, np.ndarray]:
        self.app.session.flush()
        return self.app.session.model, self.app.current_positions()

    def _add(self, what: str, client: Any, fn: Any, *args: Any) -> bool:
        """Add a goal through ``fn``; a refused one is shown and changes nothing."""
        try:
            fn(*args)
        except (FunicularError, ValueError) as exc:
            self.app.refuse(client, f"{what}: {exc}")
            return False
        self.app.note(f"goal added: {what}")
        return True

    def _particles(self) -> list[int]:
        return list(dict.fromkeys(self.app.selection.picks()))

    def _springs(self) -> list[int]:
        s = self.app.selection.current_spring()
        if s is not None:
            return [s]
        return springs_between(self.app.session.model, self._particles())

    # ------------------------------------------------------------------ goals
    def target_height(self, height: float | str, client: Any = None) -> None:
        """The selected particles at ``height`` (z), or where they are now with ``"here"``."""
        model, x = self._state()
        h = height if height == "here" else float(height)
        self._add("target height", client, self.board.target_height, model, x, self._particles(), h)

    def pin(self, client: Any = None) -> None:
        model, x = self._state()
        self._add("pin position", client, self.board.pin, model, x, self._particles())

    def target_force(self, force: float, client: Any = None) -> None:
        model, _ = self._state()
        self._add("target force", client, self.board.target_force, model, self._springs(),
                  float(force))  # fmt: skip

    def target_length(self, length: float, client: Any = None) -> None:
        model, _ = self._state()
        self._add("target length", client, self.board.target_length, model, self._springs(),
                  float(length))  # fmt: skip

    def equal_forces(self, client: Any = None) -> None:
        model, _ = self._state()
        self._add("equal forces", client, self.board.equal_forces, model, self._springs())

    def equal_lengths(self, client: Any = None) -> None:
        model, x = self._state()
        self._add("equal lengths", client, self.board.equal_lengths, model, x, self._springs())

    def reaction(self, value: float, client: Any = None) -> None:
        model, _ = self._state()
        self._add("reaction", client, self.board.reaction, model, self._particles(), float(value))

    def load_path(self, weight: float, client: Any = None) -> None:
        model, _ = self._state()
        self._add("minimise load path", client, self.board.minimise_load_path, model,
                  float(weight))  # fmt: skip

    def tension_only(self, on: bool, client: Any = None) -> None:
        self.board.set_tension_only(bool(on))
        self.app.note("tension only: " + ("on (SLSQP)" if on else "off"))

    def reweight(self, number: float, weight: float, client: Any = None) -> None:
        """Give the goal listed as ``number`` (1, 2, …) the weight ``weight``."""
        try:
            self.board.reweight(self._goal_id(number), float(weight))
        except ModelError as exc:
            self.app.refuse(client, f"re-weight: {exc}")
            return
        self.app.note(f"goal {int(number)} weighs {float(weight):g}")

    def remove(self, number: float, client: Any = None) -> None:
        try:
            self.board.remove(self._goal_id(number))
        except ModelError as exc:
            self.app.refuse(client, f"remove goal: {exc}")
            return
        self.app.note(f"goal {int(number)} removed")

    def met_within(self, tolerance: float, client: Any = None) -> None:
        """A goal is *met* where its worst error is within ``tolerance`` (the model's unit)."""
        t = float(tolerance)
        if not (t >= 0 and math.isfinite(t)):
            self.app.refuse(client, f"met within: must be a finite number >= 0, got {t:g}")
            return
        self.board.tolerance = t
        self.show()
        self.app.note(f"a goal is met within {t:g} of its target")

    def _goal_id(self, number: float) -> int:
        rows = self.board.goals
        k = int(number)
        if k != number or not 1 <= k <= len(rows):
            raise ModelError(f"goal {number:g} is not in the list (it has {len(rows)} goals)")
        return rows[k - 1].id

    # ------------------------------------------------------------------ parameters
    def allow(self, client: Any = None) -> None:
        """Let the optimiser change *Parameter* of all or of the selection within Min..Max."""
        kind = self.kind_dd.value
        try:
            model, _ = self._state()
            low = _bound(self.low_text.value, "min")
            high = _bound(self.high_text.value, "max")
            if self.scope_dd.value == "all":
                chosen: Any = "all"
            elif kind in ("rest_length", "stiffness", "force_density"):
                chosen = self._springs()
            else:
                chosen = self._particles()
            self.board.set_parameter(model, kind, chosen, low=low, high=high)
        except (FunicularError, ValueError) as exc:
            self.app.refuse(client, f"allow {kind}: {exc}")
            return
        self.app.note(f"the optimiser may change {kind.replace('_', ' ')}s")

    def forbid(self, kind: str, client: Any = None) -> None:
        self.board.clear_parameter(kind)
        self.app.note(f"the optimiser keeps {kind.replace('_', ' ')}s")

    # ------------------------------------------------------------------ optimiser
    def choose_method(self, client: Any = None) -> None:
        """Use the *Method* chosen (for every tab: the goals are the server's)."""
        chosen = str(self.method_dd.value)
        method = None if chosen == "auto" else chosen
        if self.board.document()["optimizer"].get("method") == method:
            return  # the board already says so (a tab showing what another chose)
        try:
            self.board.set_optimizer(method=method)
        except FunicularError as exc:
            self.app.refuse(client, str(exc))
            return
        self.app.note(
            "the optimiser chooses its method" if method is None else f"the optimiser uses {method}"
        )

    def optimise(self, client: Any = None) -> None:
        """Start the optimiser from the current form (the goals, the parameters, the budget)."""
        try:
            options = self.board.document()["optimizer"]
            budget = int(self.iterations_number.value)
            if options.get("max_iterations") != budget:
                self.board.set_optimizer(method=options.get("method"), max_iterations=budget)
            self.optimiser.start()
        except (FunicularError, ValueError) as exc:
            self.app.refuse(client, str(exc))
            return
        self.stop_button.disabled = False
        self.optimise_button.disabled = True
        self.app.note("optimising…")

    def stop(self, client: Any = None) -> None:
        """Stop the optimiser; the best form so far stays (Undo brings back the one before)."""
        if not self.optimiser.running:
            self.app.refuse(client, "stop: the optimiser is not running")
            return
        threading.Thread(target=self.optimiser.stop, daemon=True).start()  # never block the GUI
        self.app.note("stopping the optimiser…")

    def on_progress(self, progress: Progress) -> None:
        """Optimiser thread: show the iteration and the goals' errors."""
        word = "optimising" if progress.running else "optimised"
        self.progress_md.content = (
            f"{word}: iteration {progress.iteration}, loss {progress.loss:.4g}, worst "
            f"goal error {progress.worst:.4g} ({progress.seconds:.1f} s)"
            + ("" if progress.running else f"  \n{markdown_literal(progress.reason)}")
        )
        if not progress.running:
            self.stop_button.disabled = True
            self.optimise_button.disabled = False
            self.app.panels.run.sync()
            error = self.optimiser.error
            if error is not None:
                self.app.refuse(None, error)
            else:
                self.app.note(f"optimised in {progress.iteration} iterations: {progress.reason}")
        self.show()

    # ------------------------------------------------------------------ files
    def download(self, client: Any = None) -> bytes:
        """Send the goals as a ``funicular-goals`` file (what ``funicular optimize`` reads)."""
        data = (json.dumps(self.board.document(), indent=2) + "\n").encode()
        if client is not None:
            client.send_file_download(
                f"{self.app.files.file_stem()}-goals.json", data, save_immediately=True
            )
        self.app.note("goals JSON sent")
        return data

    def open_upload(self, uploaded: Any, client: Any = None) -> None:
        """Load a goals file; a bad one changes nothing and says why.

        Whatever loading it raises reaches the page (see
        :func:`funicular.live.files.failure`).
        """
        name = upload_name(uploaded)
        try:
            doc = read_upload(uploaded)
            model, _ = self._state()
            self.board.load(doc, model)
        except Exception as exc:  # noqa: BLE001 - every failure is the page's to hear
            what = f"opening goals {name}"
            self.app.refuse(client, f"{what}: {failure(exc, what)}")
            return
        self.app.note(f"goals from {name}")

    # ------------------------------------------------------------------ widgets
    def sync(self) -> None:
        """A new model: stop an optimiser still writing into the old session; redraw."""
        if not self._hooked:  # the app builds its publisher after the panels
            self.app.publisher.on_published.append(lambda frame, now: self.draw_goals())
            self._hooked = True
        if self.optimiser.running and self.optimiser.session is not self.app.session:
            threading.Thread(target=self.optimiser.stop, daemon=True).start()
        self.show()

    def show(self) -> None:
        """The goal list with each goal's worst error now, and the parameter list."""
        session = self.app.session
        if session is None:
            return
        model, x = session.model, self.app.current_positions()
        lines = []
        if len(x) == model.n_particles:
            sizes = _Sizes(model, x)
            for k, (row, worst) in enumerate(self.board.errors(model, x), start=1):
                w = row.entry.get("weight", 1.0)
                if math.isnan(worst):
                    state = "no longer fits the model"
                else:
                    state = sizes.words(type(row.goal), worst, self.board.tolerance)
                lines.append(f"{k}. {markdown_literal(row.label)} · weight {w:g} · {state}")
        if self.board.tension_only:
            lines.append("constraint: tension only")
        self.list_md.content = "\n".join(lines) or "No goals yet: select particles or springs."
        params = []
        for p in self.board.parameters:
            sel = p.get("springs", p.get("particles"))
            shown = sel if isinstance(sel, str) else f"{len(sel)} items"
            low, high = p.get("min", "-∞"), p.get("max", "∞")
            if p["kind"] == "rest_length":  # default: a ratio of each drawn rest length
                low = p.get("min", f"{p.get('min_ratio', 0.1):g} × drawn")
                high = p.get("max", f"{p.get('max_ratio', 10.0):g} × drawn")
            bounds = f"[{low}, {high}]"
            params.append(f"{p['kind'].replace('_', ' ')} of {shown} in {bounds}")
        self.params_md.content = "\n\n".join(params) or "Nothing yet: allow rest lengths, say."
        method = self.board.document()["optimizer"].get("method") or "auto"
        if self.method_dd.value != method:  # a goals file opened, or another tab's choice
            self.method_dd.value = method
        self._drawn = (-1, -1.0)
        self.draw_goals()

    def draw_goals(self) -> None:
        """Markers at the position goals' targets, ghost lines from their particles to them."""
        with self._lock:
            now = time.monotonic()
            key = (self.board.version, now)
            if key[0] == self._drawn[0] and now - self._drawn[1] < 0.2:
                return
            self._drawn = key
            app = self.app
            model = app.session.model
            shown = app.publisher.last_shown
            if shown is None or len(shown) != model.n_particles or app.standing:
                self.targets_handle.points = np.zeros((0, 3), np.float32)
                self.ghosts_handle.visible = False
                return
            starts, ends = [], []
            for row in self.board.goals:
                e = row.entry
                if e.get("kind") != "position" or not isinstance(e.get("particles"), list):
                    continue
                idx = [i for i in e["particles"] if 0 <= i < len(shown)]
                if len(idx) != len(e["particles"]):
                    continue
                axes = [("xyz").index(a) for a in e.get("axes", "xyz")]
                at = shown[idx].astype(float)
                target = at.copy()
                target[:, axes] = np.asarray(e["target"], float).reshape(len(idx), len(axes))
                starts.append(at)
                ends.append(target)
            if not starts:
                self.targets_handle.points = np.zeros((0, 3), np.float32)
                self.ghosts_handle.visible = False
                return
            a, b = np.vstack(starts), np.vstack(ends)
            self.targets_handle.points = b.astype(np.float32)
            self.targets_handle.colors = np.tile(np.array([_TARGET], np.uint8), (len(b), 1))
            self.targets_handle.point_size = 0.3 * float(app.selection.particles_handle.point_size)
            self.ghosts_handle.points = np.stack([a, b], axis=1).astype(np.float32)
            self.ghosts_handle.visible = True


class _Sizes:
    """A goal's error in words: in the model's unit and relative to the goal's scale.

    The span is the loss's own (:func:`funicular.design.goals.span`); a force goal's
    relative size is taken against the mean member force of the form shown (the
    loss takes it at the optimisation's start, which the page would have to solve for).
    """

    def __init__(self, model: Any, positions: np.ndarray) -> None:
        self.model, self.positions = model, positions
        self._span: float | None = None
        self._force: float | None = None

    def scale(self, name: str) -> float:
        from ...analysis import springs_forces
        from ...design.goals import span

        if self._span is None:
            self._span = span(self.model)
        if name == "span":
            return self._span
        if self._force is None:
            forces = np.abs(springs_forces(self.model, self.positions))
            mean = float(forces.mean()) if len(forces) else 0.0
            self._force = mean if mean > 0 and math.isfinite(mean) else 1.0
        return self._force if name == "mean member force" else self._force * self._span

    def words(self, kind: type, worst: float, tolerance: float) -> str:
        """``met: 0.0004 m (within 0.001 m)`` or ``worst error 0.0269 m (0.17 % of the span)``."""
        units = self.model.units
        force, length = units.get("force", ""), units.get("length", "")
        name = getattr(kind, "scale_name", "span")
        unit = {"span": length, "mean member force": force}.get(name, f"{force}·{length}")
        if not getattr(kind, "measures_error", True):
            return f"load path {worst:.4g} {unit}"
        relative = worst / self.scale(name)
        size = f"{worst:.3g} {unit} ({100.0 * relative:.2g} % of the {name})"
        if worst <= tolerance:
            return f"met: {size}, within {tolerance:g} {unit}"
        return f"worst error {size}"
