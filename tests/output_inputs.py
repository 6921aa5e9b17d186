"""The input files the output-plan tests read: a tiny model's goals.

One goal on a three-bar model (particle 1 at height -1 by the rest lengths),
so that ``optimize`` has a goals file that reads and runs in a moment.
"""

from __future__ import annotations

import json

GOALS = {
    "format": "funicular-goals",
    "version": 1,
    "parameters": [{"kind": "rest_length"}],
    "goals": [{"kind": "position", "particles": [1], "target": [-1.0], "axes": "z"}],
}

#: The goals file's text.
GOALS_TEXT = json.dumps(GOALS) + "\n"
