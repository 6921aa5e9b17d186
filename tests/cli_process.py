"""The command line in a real process, as a user runs it: ``python -m funicular ...``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

_SRC = str(Path(__file__).parents[1] / "src")


def funicular(argv: list[str], folder: Path) -> tuple[int, str]:
    """Run ``python -m funicular argv`` in ``folder``: (exit code, stderr)."""
    out = subprocess.run(
        [sys.executable, "-m", "funicular", *argv],
        capture_output=True,
        text=True,
        cwd=folder,
        env={**os.environ, "PYTHONPATH": _SRC},
        timeout=600,  # a guard only: a reader that blocked on a FIFO would never return
    )
    return out.returncode, out.stderr
