"""The *Run* folder: play and pause, step, reset, undo and redo, solve, the integrator.

Ctrl+Z presses *Undo*, Ctrl+Shift+Z and Ctrl+Y press *Redo* (Cmd on a Mac), except
while a text box has the keyboard (there the keys edit the text).
"""

from __future__ import annotations

from typing import Any

from ...solvers.dynamics import INTEGRATORS
from .base import Panel

__all__ = ["RunPanel", "KEYS_HTML"]

#: A script (run by the page as it draws this element) that turns the undo and redo
#: keys into clicks on the *Undo* and *Redo* buttons, once per page.
_KEYS_SCRIPT = (
    "if(!window.funicularKeys){window.funicularKeys=1;"
    "document.addEventListener('keydown',function(e){"
    "if(!(e.ctrlKey||e.metaKey)||e.altKey)return;"
    "var t=e.target;if(t&&(t.isContentEditable||/^(INPUT|TEXTAREA|SELECT)$/.test(t.tagName)))"
    "return;var k=(e.key||'').toLowerCase(),name=null;"
    "if(k==='z')name=e.shiftKey?'Redo':'Undo';else if(k==='y'&&!e.shiftKey)name='Redo';"
    "if(!name)return;var b=Array.prototype.find.call(document.querySelectorAll('button'),"
    "function(x){return x.textContent.trim()===name;});"
    "if(b&&!b.disabled){e.preventDefault();b.click();}});}"
)
KEYS_HTML = f'<img alt="" src="data:," style="display:none" onerror="{_KEYS_SCRIPT}">'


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

            self.redo_button = gui.add_button("Redo")
            self.redo_button.on_click(self.guard(lambda e: self.redo(e.client)))
            self.keys_html = gui.add_html(KEYS_HTML)

            self.solve_button = gui.add_button("Solve now")
            self.solve_button.on_click(self.guard(lambda e: self.solve(e.client)))

            self.integrator_dd = gui.add_dropdown(
                "Integrator", INTEGRATORS, initial_value=app.dynamics.integrator
            )
            self.integrator_dd.on_update(self.guard(lambda e: self.set_integrator(e.client)))

            self.dt_number = gui.add_number("Time step", float(app.dynamics.dt), step=0.001)
            self.dt_number.on_update(self.guard(lambda e: self.set_integrator(e.client)))

    def refresh(self) -> None:
        self.sync()

    def sync(self, running: bool | None = None) -> None:
        """Show the integrator and time step in use; Play or Pause as ``running`` says.

        ``running`` defaults to whether the session steps (or, before its thread
        started, whether a newly opened model starts stepping); while the optimiser
        holds the session paused the button keeps its word.
        """
        app = self.app
        session = app.session
        if running is None:
            if app.panels.goals.optimiser.running:
                running = self.play_button.label == "Pause"
            elif session.running or session.paused:
                running = session.running
            else:
                running = app.autostart and session.steps == 0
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
                self.app.start_session()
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
        app.refresh()

    def undo(self, client: Any = None) -> None:
        """Undo the last edit."""
        self.app.edit("undone", client, self.app.session.undo)

    def redo(self, client: Any = None) -> None:
        """Take the last undone edit again."""
        self.app.edit("redone", client, self.app.session.redo)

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
