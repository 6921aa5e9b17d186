"""Moved to :mod:`funicular.statics.graphic`; this import path keeps working for one release.

Every name of the new module is found here too: the public ones are the same
objects, any other is looked up there when asked for.
"""

from typing import Any

from .statics import graphic as _moved
from .statics.graphic import *  # noqa: F403
from .statics.graphic import __all__  # noqa: F401


def __getattr__(name: str) -> Any:
    return getattr(_moved, name)
