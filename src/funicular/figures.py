"""Moved to :mod:`funicular.plots.figures`; this import path keeps working for one release.

Every name of the new module is found here too: the public ones are the same
objects, any other is looked up there when asked for.
"""

from typing import Any

from .plots import figures as _moved
from .plots.figures import *  # noqa: F403
from .plots.figures import __all__  # noqa: F401


def __getattr__(name: str) -> Any:
    return getattr(_moved, name)
