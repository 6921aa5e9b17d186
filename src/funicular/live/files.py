"""The viewer's file actions: open an example or an upload, download, save, export.

A client reads the model through downloads (sent to that tab only) and
writes at most one file: the one the current model was opened from, which
:class:`ModelFiles` remembers per model (an example or an upload has none).
An uploaded file is parsed as data and validated like any model file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import FunicularError, ModelError
from ..examples import build
from ..io.model_file import model_document, model_from_document
from ..io.result import result_document
from ..model import write_json_atomic
from . import scene

if TYPE_CHECKING:
    from .app import LiveApp

__all__ = ["ModelFiles"]


class ModelFiles:
    """Open, download, save and export the viewer's current model.

    Attributes
    ----------
    source : Path or None
        The file the current model came from: the only one *Save to file* writes.
    """

    def __init__(self, app: LiveApp) -> None:
        self.app = app
        self.source: Path | None = None
        self.source_label = "this model"

    def set_source(self, source: str | Path | None, label: str | None) -> None:
        """Remember the current model's file (None: none) and show it in the Model folder."""
        self.source = Path(source).resolve() if source is not None else None
        self.source_label = label or "this model"
        self.app.panels.model.show_source(self.source, self.source_label)

    # ------------------------------------------------------------------ open
    def open_example(self, name: str, client: Any = None) -> None:
        """Open a built-in example by name (the dropdown)."""
        if name == "(current)":
            return
        try:
            self.app.open_model(build(name), label=f"example {name}")
        except FunicularError as exc:
            self.app.refuse(client, f"opening {name}: {exc}")

    def open_upload(self, uploaded: Any, client: Any = None) -> None:
        """Open an uploaded model or result file."""
        from ..io.result import RESULT_FORMAT, _from_result_document

        name = getattr(uploaded, "name", "upload")
        try:
            try:
                doc = json.loads(bytes(uploaded.content).decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise ModelError(f"not a JSON file ({exc})") from None
            if isinstance(doc, dict) and doc.get("format") == RESULT_FORMAT:
                model, positions, _ = _from_result_document(doc)
            else:
                model, positions = model_from_document(doc), None
            self.app.open_model(model, positions=positions, label=name)
        except FunicularError as exc:
            self.app.refuse(client, f"opening {name}: {exc}")

    # ------------------------------------------------------------------ download
    def result_document(self) -> dict[str, Any]:
        """The result file document of the current live state."""
        session = self.app.session
        model = session.model
        frame = self.app.current_frame()
        state = session.state
        res = scene.live_result(
            model,
            state.positions,
            settled=bool(frame.settled) if frame is not None else False,
            steps=int(frame.step) if frame is not None else 0,
            time=float(state.time),
        )
        return result_document(model, res)

    def file_stem(self) -> str:
        """A safe file name stem from the model's name."""
        name = self.app.session.model.name or "model"
        return "".join(c if c.isalnum() or c in "-_." else "-" for c in name).strip("-") or "model"

    def download_result(self, client: Any = None) -> bytes:
        """Send the result JSON to ``client`` (returns the bytes)."""
        data = (json.dumps(self.result_document(), indent=1, allow_nan=False) + "\n").encode()
        if client is not None:
            client.send_file_download(f"{self.file_stem()}-result.json", data)
        self.app.note("result JSON sent")
        return data

    def download_model(self, client: Any = None) -> bytes:
        """Send the edited model file to ``client`` (returns the bytes)."""
        model = self.app.session.model
        data = (json.dumps(model_document(model), indent=1, allow_nan=False) + "\n").encode()
        if client is not None:
            client.send_file_download(f"{self.file_stem()}.json", data)
        self.app.note("model JSON sent")
        return data

    def download_export(self, fmt: str, client: Any = None) -> dict[str, bytes]:
        """Send the current form in export format ``fmt`` (standing when the view is).

        Returns ``{file name: bytes}`` of what was sent (CSV sends two files);
        a format whose optional dependency is missing is reported in the page.
        """
        import tempfile

        from ..io.exporters import export, format_for

        app = self.app
        try:
            chosen = format_for(fmt)
            with tempfile.TemporaryDirectory(prefix="funicular-live-") as folder:
                suffix = "-standing" if app.standing else ""
                target = Path(folder) / f"{self.file_stem()}{suffix}{chosen.suffix}"
                paths = export(
                    chosen.name,
                    target,
                    app.session.model,
                    app.current_positions(),
                    standing=app.standing,
                )
                files = {path.name: path.read_bytes() for path in paths}
        except FunicularError as exc:
            app.refuse(client, f"export {fmt}: {exc}")
            return {}
        if client is not None:
            for name, data in files.items():
                client.send_file_download(name, data)
        app.note(f"{chosen.name} export sent: " + ", ".join(files))
        return files

    # ------------------------------------------------------------------ save
    def save_model(self, client: Any = None) -> Path | None:
        """Write the edited model to the file it was opened from (atomically).

        Only the file the *current* model came from: after opening an example or
        an upload there is none, and nothing is written. The write goes through
        the commands' output plan (:class:`funicular.commands._common.Outputs`):
        a file that has become read-only, or that now holds something other
        than a model file, is refused with the reason, and a replaced file
        keeps its permission bits.
        """
        from ..commands._common import OutputRefused, Outputs

        app = self.app
        if self.source is None:
            app.refuse(
                client,
                f"{self.source_label} has no model file to save to (only a model opened "
                "from a model file has); use Download model JSON",
            )
            return None
        try:
            outputs = Outputs()
            target = outputs.file(self.source, "Save to file", kind="model")
            with outputs.writing() as staged:
                write_json_atomic(staged(target), model_document(app.session.model))
        except (OSError, FunicularError) as exc:  # the plan refuses a folder in the way
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            reason = exc.reason if isinstance(exc, OutputRefused) else reason
            app.refuse(client, f"saving {self.source}: {reason}")
            return None
        app.note(f"saved to {self.source}")
        if client is not None:
            client.add_notification("Saved", f"wrote {self.source}", auto_close_seconds=5.0)
        return self.source
