"""The *Status* folder: time, step rate, energy, residual, forces, reactions and loads."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ...analysis import load_scale, particles_reactions
from ..access import markdown_literal
from .base import Panel

__all__ = ["StatusPanel"]


class StatusPanel(Panel):
    """A markdown block updated at most four times a second by the publisher."""

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        with app.server.gui.add_folder("Status"):
            self.status_md = app.server.gui.add_markdown("starting…")
        self.steps_per_second = 0.0
        self._last_update = 0.0
        self._rate_clock: tuple[float, int] | None = None

    def sync(self) -> None:
        self._rate_clock = None
        self.update(force=True)

    def refresh(self) -> None:
        self.update(force=True)

    def state(self) -> str:
        """The run's state in a word.

        "settled" while the session has stopped stepping because its form is at
        rest in equilibrium (resting, or paused there); "running" while it steps;
        else "paused".
        """
        session = self.app.session
        if session.resting:
            return "settled"
        if session.running:
            return "running"
        frame = self.app.current_frame()
        return "settled" if frame is not None and frame.settled else "paused"

    def figures(self) -> dict[str, Any]:
        """The figures of the status panel, as numbers."""
        app = self.app
        session = app.session
        frame = app.current_frame()
        model = session.model
        state = frame.state if frame is not None else session.state
        positions = np.asarray(state.positions, dtype=float)
        if positions.shape[0] != model.n_particles:
            positions = np.asarray(session.state.positions, dtype=float)
        forces = np.asarray(frame.forces, dtype=float) if frame is not None else np.zeros(0)
        if len(forces) != model.n_springs:
            from ...analysis import springs_forces

            forces = springs_forces(model, positions)
        if app.standing:  # the standing form carries the hanging form's forces reversed
            forces = -forces
        reactions = particles_reactions(model, positions).sum(axis=0)
        loads = model.external_forces.sum(axis=0)
        direction = app.panels.loads.gravity_direction
        axis = int(np.argmax(np.abs(direction)))
        heights = positions[:, axis] * -np.sign(direction[axis] or -1.0)
        if app.standing:  # the vault's crown: its highest point, where it stands
            from ...analysis import standing_positions

            up = standing_positions(model, positions, datum=app.standing_datum)[:, axis] * -np.sign(
                direction[axis] or -1.0
            )
        return {
            "time": float(state.time),
            "step": int(frame.step) if frame is not None else 0,
            "steps_per_second": float(self.steps_per_second),
            "kinetic_energy": float(frame.kinetic_energy) if frame is not None else 0.0,
            "relative_residual": float(frame.relative_residual) if frame is not None else math.nan,
            "max_speed": float(frame.max_speed) if frame is not None else 0.0,
            "max_tension": float(forces.max(initial=0.0)),
            "max_compression": float(max(0.0, -forces.min(initial=0.0))),
            "reactions": reactions,
            "loads": loads,
            "balance": float(np.linalg.norm(reactions + loads) / load_scale(model)),
            "lowest": float(heights.min(initial=0.0)),
            "highest": float(up.max(initial=0.0)) if app.standing else None,
            "settled": bool(frame.settled) if frame is not None else False,
            "running": bool(session.running),
            "particles": model.n_particles,
            "springs": model.n_springs,
            "shown_springs": len(app.publisher.shown_springs),
            "certificate": getattr(
                getattr(session.last_equilibrium, "report", None), "certificate", ""
            ),
        }

    def update(self, force: bool = False) -> None:
        """Refresh the text (at most every 0.25 s unless ``force``)."""
        now = time.monotonic()
        if not force and now - self._last_update < 0.25:
            return
        self._last_update = now
        self._measure_rate(now)
        try:
            s = self.figures()
        except Exception:  # noqa: BLE001 - a model swap in between; the next tick shows it
            return
        force_unit = markdown_literal(self.app.session.model.units.get("force", ""))
        r, w = s["reactions"], s["loads"]
        shown = f" (showing {s['shown_springs']:,})" if s["shown_springs"] < s["springs"] else ""
        state = self.state()
        self.status_md.content = "\n".join(
            [
                f"**{state}** · t = {s['time']:.3f} s · step {s['step']} · "
                f"{s['steps_per_second']:.0f} steps/s",
                "",
                f"kinetic energy {s['kinetic_energy']:.4g} · residual {s['relative_residual']:.3g}",
                "",
                f"max tension {s['max_tension']:.4g} {force_unit} · "
                f"max compression {s['max_compression']:.4g} {force_unit}",
                "",
                f"reactions Σ ({r[0]:.4g}, {r[1]:.4g}, {r[2]:.4g}) vs loads Σ "
                f"({w[0]:.4g}, {w[1]:.4g}, {w[2]:.4g}) · balance {s['balance']:.2g}",
                "",
                (
                    f"lowest point {s['lowest']:.4g}"
                    if s["highest"] is None
                    else f"highest point {s['highest']:.4g} (standing)"
                )
                + f" · {s['particles']:,} particles · "
                f"{s['springs']:,} springs{shown}",
                *(["", markdown_literal(s["certificate"])] if s["certificate"] else []),
            ]
        )

    def _measure_rate(self, now: float) -> None:
        """Steps per second over windows of at least half a second."""
        frame = self.app.current_frame()
        if frame is None:
            return
        clock = (now, int(frame.step))
        if self._rate_clock is not None and now > self._rate_clock[0]:
            dt = now - self._rate_clock[0]
            if dt >= 0.5:
                self.steps_per_second = (clock[1] - self._rate_clock[1]) / dt
                self._rate_clock = clock
        else:
            self._rate_clock = clock
