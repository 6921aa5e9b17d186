"""The *Run* folder: play and pause, step, reset, undo, solve, the integrator."""

from __future__ import annotations

from typing import Any

from ...solvers.dynamics import INTEGRATORS
from .base import Panel

__all__ = ["RunPanel"]


class RunPanel(Panel):
    """Time stepping controls of the session."""

    def __init__(self, app: Any) -> None:
        super().__init__(app)
        gui = app.server.gui
        with gui.add_folder("Run"):
            self.play_button = gui.add_button("Pause", icon=None)
            self.play_button.on_click(self.guard(lambda e: self.toggle_play(e.client)))

            self.step_button = gui.add_button("Step")
            self.step_button.on_click(self.guard(lambda e: self.step(e.client)))

            self.reset_button = gui.add_button("Reset")
            self.reset_button.on_click(self.guard(lambda e: self.reset(e.client)))

            self.undo_button = gui.add_button("Undo")
            self.undo_button.on_click(self.guard(lambda e: self.undo(e.client)))

            self.solve_button = gui.add_button("Solve now")
            self.solve_button.on_click(self.guard(lambda e: self.solve(e.client)))

            self.integrator_dd = gui.add_dropdown(
                "Integrator", INTEGRATORS, initial_value="implicit"
            )
            self.integrator_dd.on_update(self.guard(lambda e: self.set_integrator(e.client)))

            self.dt_number = gui.add_number("Time step", 1 / 30, step=0.001)
            self.dt_number.on_update(self.guard(lambda e: self.set_integrator(e.client)))

    def sync(self, running: bool | None = None) -> None:
        """Show the integrator and time step in use; Play or Pause as ``running`` says.

        ``running`` defaults to whether a newly opened model starts stepping.
        """
        app = self.app
        running = app.autostart if running is None else running
        with app.quiet_widgets():
            self.integrator_dd.value = app.dynamics.integrator
            self.dt_number.value = float(app.dynamics.dt)
            self.play_button.label = "Pause" if running else "Play"

    def toggle_play(self, client: Any = None) -> None:
        """Pause a running session, or run a paused (or not yet started) one."""
        s = self.app.session
        if s.running:
            s.pause()
            self.play_button.label = "Play"
            self.app.note("paused")
        else:
            if s.paused:
                s.resume()
            else:
                s.start()
            self.play_button.label = "Pause"
            self.app.note("running")

    def step(self, client: Any = None) -> None:
        """One time step (pausing a running session first)."""
        if self.app.session.running:
            self.toggle_play(client)
        self.app.edit("step", client, self.app.session.step, 1)

    def reset(self, client: Any = None) -> None:
        """Back to the start: the model as opened, at rest, and the controls as they were."""
        app = self.app
        app.edit("reset to the start", client, app.session.reset)
        app.panels.loads.restart(app.initial_model)
        app.panels.loads.sync()
        self.sync(running=bool(app.session.running))
        app.panels.selection.sync()

    def undo(self, client: Any = None) -> None:
        """Undo the last edit."""
        self.app.edit("undone", client, self.app.session.undo)
        self.app.panels.selection.sync()

    def solve(self, client: Any = None) -> None:
        """Newton to static equilibrium from the current form."""
        self.app.edit("solved to equilibrium", client, self.app.session.solve_static)

    def set_integrator(self, client: Any = None) -> None:
        """Apply the integrator dropdown and the time step box."""
        name, dt = self.integrator_dd.value, float(self.dt_number.value)
        session = self.app.session
        ok, _ = self.app.edit(
            f"integrator {name}, dt {dt:g}", client, session.set_integrator, name, dt=dt
        )
        if ok:
            self.app.dynamics = self.app.dynamics.replace(integrator=name, dt=dt)
