"""The *Model* folder: open an example or a file, download, save, export."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ...examples import EXAMPLES
from ..access import markdown_literal
from .base import Panel

__all__ = ["ModelPanel"]


class ModelPanel(Panel):
    """The buttons of :class:`~funicular.live.files.ModelFiles`."""

    def __init__(self, app: Any) -> None:
        from ...io.exporters import FORMATS

        super().__init__(app)
        files = app.files
        gui = app.server.gui
        with gui.add_folder("Model", expand_by_default=False):
            self.model_dd = gui.add_dropdown(
                "Open", ("(current)", *EXAMPLES), initial_value="(current)"
            )
            self.model_dd.on_update(
                self.guard(lambda e: files.open_example(self.model_dd.value, e.client))
            )

            self.upload_button = gui.add_upload_button(
                "Open model file", mime_type="application/json"
            )
            self.upload_button.on_upload(
                self.guard(lambda e: files.open_upload(self.upload_button.value, e.client))
            )

            self.result_button = gui.add_button("Download result JSON")
            self.result_button.on_click(self.guard(lambda e: files.download_result(e.client)))

            self.model_button = gui.add_button("Download model JSON")
            self.model_button.on_click(self.guard(lambda e: files.download_model(e.client)))

            self.save_button = gui.add_button("Save to file", disabled=True)
            self.save_button.on_click(self.guard(lambda e: files.save_model(e.client)))
            self.source_md = gui.add_markdown("")

            names = tuple(FORMATS)
            self.export_dd = gui.add_dropdown("Export format", names, initial_value=names[0])
            self.export_button = gui.add_button("Download export")
            self.export_button.on_click(
                self.guard(lambda e: files.download_export(self.export_dd.value, e.client))
            )

    def show_source(self, source: Path | None, label: str) -> None:
        """Enable Save to file for a model from ``source``; say why it is off without one."""
        self.save_button.disabled = source is None
        if source is not None:
            self.source_md.content = f"Save to file writes {markdown_literal(str(source))}."
        else:
            self.source_md.content = (
                f"{markdown_literal(label)} has no model file to save to: "
                "Save to file is off; Download model JSON keeps it."
            )
