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
    shown, never applied) and refreshes its widgets from the model in
    :meth:`sync`, which the app calls when a model is opened.
    """

    def __init__(self, app: LiveApp) -> None:
        self.app = app

    def sync(self) -> None:
        """Show the current model's values in the widgets (no callbacks run)."""

    def guard(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """``fn`` as a widget callback that ignores the events :meth:`sync` itself causes."""

        def callback(event: Any) -> None:
            if not self.app.syncing:
                fn(event)

        return callback
