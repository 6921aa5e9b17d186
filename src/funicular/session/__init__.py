"""The live session: edit a model while it moves (see :class:`Session`).

- :mod:`~funicular.session.edits`: the edits, pure operations on a model and its state
  (:mod:`~funicular.session.items` finds the items they name); :mod:`~funicular.session.whole`:
  those of the whole world (reset, replace the model, solve to equilibrium);
- :mod:`~funicular.session.editing`: the :class:`~funicular.session.editing.Editor`, the
  session's edit methods (``session.edits``), which submit the edits to the queue;
- :mod:`~funicular.session.loop`: the world, state and queue a session advances, edits
  applied in batches between steps;
- :mod:`~funicular.session.history`: undo, redo, and :func:`replay` of applied edits;
- :mod:`~funicular.session.queue`: the bounded queue of edits and its validation mirror;
- :mod:`~funicular.session.runner`: the background thread's flags and real-time pacing;
- :mod:`~funicular.session.frames`: the frames subscribers receive;
- :mod:`~funicular.session.session`: the public :class:`Session`.
"""

from .frames import Frame, Subscription
from .history import replay
from .session import Session

__all__ = ["Frame", "Session", "Subscription", "replay"]
