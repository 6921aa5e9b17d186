"""What every panel shares: the app it edits and a guard against echoed events."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..app import LiveApp

__all__ = ["Panel"]


class Panel:
    """One folder of the GUI: its widgets, each defined beside its callback.

    A panel edits the session only through ``app.edit`` (rejected edits are
    shown, never applied). :meth:`sync` sets it up for a newly opened model;
    :meth:`refresh` shows the session's current state in its widgets, and the
    app calls it after every change (``LiveApp.refresh``): a panel keeps no
    copy of model or selection state of its own.
    """

    def __init__(self, app: LiveApp) -> None:
        self.app = app

    def sync(self) -> None:
        """Set up the widgets for a newly opened model (no callbacks run)."""
        self.refresh()

    def refresh(self) -> None:
        """Show the session's current state in the widgets (no callbacks run)."""

    def guard(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """``fn`` as a widget callback that ignores the events :meth:`sync` itself causes."""

        def callback(event: Any) -> None:
            if not self.app.syncing:
                fn(event)

        return callback
