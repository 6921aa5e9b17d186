"""The live session: edit a model while it moves (see :class:`Session`)."""

from .session import Frame, Session, Subscription

__all__ = ["Frame", "Session", "Subscription"]
