"""The viewer's GUI: one module per folder of the panel, each widget beside its callback.

:func:`build` adds the folders in the order the page shows them. A new
folder is a new module here with a :class:`~funicular.live.panels.base.Panel`
subclass, added to :class:`Panels` and to :func:`build`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from .base import Panel
from .loads import LoadsPanel
from .model import ModelPanel
from .run import RunPanel
from .selection import SelectionPanel
from .status import StatusPanel
from .view import ViewPanel

__all__ = [
    "Panel",
    "Panels",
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

    def sync(self) -> None:
        """Refresh every folder from the current model."""
        for f in fields(self):
            getattr(self, f.name).sync()


def build(app: Any) -> Panels:
    """Add the folders to ``app``'s GUI, top to bottom."""
    return Panels(
        status=StatusPanel(app),
        run=RunPanel(app),
        loads=LoadsPanel(app),
        view=ViewPanel(app),
        selection=SelectionPanel(app),
        model=ModelPanel(app),
    )
