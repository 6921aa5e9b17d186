"""Moved to :mod:`funicular.statics.lengthtrue`; this import path keeps working for one release.

The old name is the new module itself (not a copy), so every name, private ones
included, and every patch made through either name is shared.
"""

import sys

from .statics import lengthtrue as _moved

sys.modules[__name__] = _moved
