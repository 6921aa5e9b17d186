"""The viewer's GUI: one module per folder of the panel, each widget beside its callback.

:func:`build` adds the folders in the order the page shows them. A new
folder is a new module here with a :class:`~funicular.live.panels.base.Panel`
subclass, added to :class:`Panels` and to :func:`build`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from .base import Panel
from .draw import DrawPanel
from .goals import GoalsPanel
from .loads import LoadsPanel
from .model import ModelPanel
from .run import RunPanel
from .selection import SelectionPanel
from .status import StatusPanel
from .view import ViewPanel

__all__ = [
    "Panel",
    "Panels",
    "DrawPanel",
    "GoalsPanel",
    "build",
    "LoadsPanel",
    "ModelPanel",
    "RunPanel",
    "SelectionPanel",
    "StatusPanel",
    "ViewPanel",
]


@dataclass(frozen=True)
class Panels:
    """Every folder of the GUI, by name."""

    status: StatusPanel
    run: RunPanel
    loads: LoadsPanel
    view: ViewPanel
    selection: SelectionPanel
    model: ModelPanel
    draw: DrawPanel
    goals: GoalsPanel

    def sync(self) -> None:
        """Set up every folder for a newly opened model."""
        for f in fields(self):
            getattr(self, f.name).sync()

    def refresh(self) -> None:
        """Show the session's current state in every folder (see ``LiveApp.refresh``).

        A folder whose class keeps :meth:`Panel.refresh` as it is shows that state
        in its ``sync``.
        """
        for f in fields(self):
            panel = getattr(self, f.name)
            if type(panel).refresh is Panel.refresh:
                panel.sync()
            else:
                panel.refresh()


def build(app: Any) -> Panels:
    """Add the folders to ``app``'s GUI, top to bottom."""
    return Panels(
        status=StatusPanel(app),
        run=RunPanel(app),
        loads=LoadsPanel(app),
        view=ViewPanel(app),
        selection=SelectionPanel(app),
        model=ModelPanel(app),
        draw=DrawPanel(app),
        goals=GoalsPanel(app),
    )
