"""The viewer's file actions: open an example or an upload, download, save, export.

A client reads the model through downloads (sent to that tab only, saved at
once: one click, and the page's notice of it closes by itself) and writes at
most one file: the one the current model was opened from, which
:class:`ModelFiles` remembers per model (an example or an upload has none).
An uploaded file is parsed as data and validated like any model file.
"""

from __future__ import annotations

import json
import logging
import re
import sys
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

__all__ = ["ModelFiles", "brief", "failure", "read_upload", "safe_stem", "upload_name"]

_log = logging.getLogger("funicular.live")

#: The most characters of an uploaded file's name, and of a reason, the page is shown.
NAME_CHARS, REASON_CHARS = 40, 160
#: The most characters of a download's file name stem (the model's name, made safe).
STEM_CHARS = 64


def brief(text: str, limit: int) -> str:
    """``text`` cut to at most ``limit`` characters, a cut marked by an ellipsis.

    >>> brief("hanging chain", 40), brief("x" * 50, 8)
    ('hanging chain', 'xxxxxxx…')
    """
    return text if len(text) <= limit else text[: limit - 1] + "…"


def upload_name(uploaded: Any) -> str:
    """The name of an uploaded file as the page is shown it (at most :data:`NAME_CHARS`)."""
    name = getattr(uploaded, "name", None)
    return brief(name, NAME_CHARS) if isinstance(name, str) and name else "upload"


def read_upload(uploaded: Any) -> Any:
    """The JSON document of an uploaded file.

    Raises
    ------
    ModelError
        The file is not UTF-8 JSON that Python reads: undecodable bytes, a syntax
        error, nesting too deep for the parser, a number with too many digits, or
        a file too big for the memory (the message quotes none of the file).
    """
    try:
        text = bytes(uploaded.content).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"not a JSON file (not UTF-8 text: byte {exc.start})") from None
    except (AttributeError, TypeError):
        raise ModelError("the upload carried no file content") from None
    except MemoryError:
        raise ModelError("the file is too big for this machine's memory") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelError(f"not a JSON file ({exc})") from None
    except Exception as exc:  # RecursionError, a huge integer's ValueError, MemoryError
        raise ModelError(f"not a JSON file funicular reads: {failure(exc, 'reading')}") from None


def failure(exc: BaseException, what: str) -> str:
    """What the page is told about ``exc``, raised while ``what`` (at most :data:`REASON_CHARS`).

    An error about the input (funicular's own, a value error, nesting too deep, a
    file too big) is described; any other exception is a bug: it is logged with
    its traceback on the server, and the page hears that ``what`` failed.

    >>> failure(RecursionError("maximum recursion depth exceeded"), "opening a.json")
    'nested too deeply'
    """
    if isinstance(exc, RecursionError):
        return "nested too deeply"
    if isinstance(exc, MemoryError):
        return "too big for this machine's memory"
    if isinstance(exc, (FunicularError, ValueError, OverflowError)):
        text = str(exc)
        if isinstance(exc, ValueError) and "integer string conversion" in text:
            return f"a number has more than {sys.get_int_max_str_digits()} digits"
        return brief(text, REASON_CHARS)
    _log.error("%s failed", what, exc_info=exc)
    return f"an internal error ({type(exc).__name__}; the server's log has the details)"


def safe_stem(name: str | None) -> str:
    """A file name stem for ``name``: ``[A-Za-z0-9_.-]``, no leading dot, short.

    >>> safe_stem("Hanging net (v2)"), safe_stem("../../etc"), safe_stem("Æ" * 5000)
    ('Hanging-net-v2', 'etc', 'model')
    >>> len(safe_stem("x" * 5000)) == STEM_CHARS
    True
    """
    stem = re.sub(r"[^A-Za-z0-9_.]+", "-", name or "")[:STEM_CHARS]
    return stem.strip("-.") or "model"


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
        """Open an uploaded model or result file; a bad one changes nothing and says why.

        Whatever opening it raises reaches the page (see :func:`failure`).
        """
        from ..io.result import RESULT_FORMAT, _from_result_document

        name = upload_name(uploaded)
        try:
            doc = read_upload(uploaded)
            if isinstance(doc, dict) and doc.get("format") == RESULT_FORMAT:
                model, positions, _ = _from_result_document(doc)
            else:
                model, positions = model_from_document(doc), None
            self.app.open_model(model, positions=positions, label=name)
        except Exception as exc:  # noqa: BLE001 - every failure is the page's to hear
            self.app.refuse(client, f"opening {name}: {failure(exc, f'opening {name}')}")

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
        """A file name stem from the model's name: safe anywhere, at most :data:`STEM_CHARS`.

        ASCII letters, digits, ``_`` and inner dots are kept; every run of other
        characters becomes one ``-``.
        """
        return safe_stem(self.app.session.model.name)

    def download_result(self, client: Any = None) -> bytes:
        """Send the result JSON to ``client`` (returns the bytes)."""
        data = (json.dumps(self.result_document(), indent=1, allow_nan=False) + "\n").encode()
        if client is not None:
            client.send_file_download(
                f"{self.file_stem()}-result.json", data, save_immediately=True
            )
        self.app.note("result JSON sent")
        return data

    def download_model(self, client: Any = None) -> bytes:
        """Send the edited model file to ``client`` (returns the bytes)."""
        model = self.app.session.model
        data = (json.dumps(model_document(model), indent=1, allow_nan=False) + "\n").encode()
        if client is not None:
            client.send_file_download(f"{self.file_stem()}.json", data, save_immediately=True)
        self.app.note("model JSON sent")
        return data

    def download_export(self, fmt: str, client: Any = None) -> dict[str, bytes]:
        """Send the current form in export format ``fmt`` (standing when the view is).

        Returns ``{file name: bytes}`` of what was sent (CSV sends two files);
        a format whose optional dependency is missing, or any other failure, is
        reported in the page and sends nothing.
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
                    datum=app.standing_datum,
                )
                files = {path.name: path.read_bytes() for path in paths}
        except OSError as exc:
            app.refuse(client, f"export {brief(fmt, 20)}: {exc.strerror or exc}")
            return {}
        except Exception as exc:  # noqa: BLE001 - every failure is the page's to hear
            what = f"export {brief(fmt, 20)}"
            app.refuse(client, f"{what}: {failure(exc, what)}")
            return {}
        if client is not None:
            for name, data in files.items():
                client.send_file_download(name, data, save_immediately=True)
        app.note(f"{chosen.name} export sent: " + ", ".join(files))
        return files

    # ------------------------------------------------------------------ save
    def save_model(self, client: Any = None) -> Path | None:
        """Write the edited model to the file it was opened from (atomically).

        Only the file the *current* model came from: after opening an example or
        an upload there is none, and nothing is written. The write goes through
        the output plan (:class:`funicular.io.outputs.Outputs`):
        a file that has become read-only, or that now holds something other
        than a model file, is refused with the reason, and a replaced file
        keeps its permission bits.
        """
        from ..io.outputs import OutputRefused, Outputs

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
