"""Moved to :mod:`funicular.plots.sweep`; this import path keeps working for one release.

The old name is the new module itself (not a copy), so every name, private ones
included, and every patch made through either name is shared.
"""

import sys

from .plots import sweep as _moved

sys.modules[__name__] = _moved
