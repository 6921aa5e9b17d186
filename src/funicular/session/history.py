"""Undo and redo of session edits, and the one function that applies an edit to a world.

:func:`apply_edit` is shared by the session (on its world), its validation
mirror (on the world once every queued edit has applied) and :func:`replay`
(on a copy of the initial model), so the three cannot disagree.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable
from typing import NamedTuple

import numpy as np

from ..errors import ModelError
from ..model import Model
from .edits import Change, Edit, Redo, Undo, World
from .items import frozen

__all__ = ["History", "Snapshot", "apply_edit", "replay"]


class Snapshot(NamedTuple):
    """A world kept for undo (before an edit) or redo (after it)."""

    world: World
    mapping: np.ndarray | None  # for each particle after the edit: its index before (-1: new)
    whole: bool = False  # the whole world comes back (reset, solve_static), motion included


class History:
    """Bounded undo and redo stacks of :class:`Snapshot` s.

    Parameters
    ----------
    depth : int
        Undo steps kept; older ones are forgotten.
    """

    def __init__(self, depth: int) -> None:
        self.depth = int(depth)
        self.undo_stack: list[Snapshot] = []
        self.redo_stack: list[Snapshot] = []
        self.merge_open: Hashable | None = None  # merge key of the edit on top of undo_stack

    def __len__(self) -> int:
        return len(self.undo_stack)

    def copy(self) -> History:
        other = History(self.depth)
        other.undo_stack = list(self.undo_stack)
        other.redo_stack = list(self.redo_stack)
        other.merge_open = self.merge_open
        return other

    def record(self, before: World, change: Change, edit: Edit) -> bool:
        """Keep ``before`` for undo unless ``edit`` continues the step on top; True if kept."""
        self.redo_stack.clear()
        merge = edit.merge
        kept = merge is None or merge != self.merge_open or not self.undo_stack
        if kept:
            self.undo_stack.append(Snapshot(before, change.mapping, edit.whole))
            del self.undo_stack[: -self.depth]
        elif change.mapping is not None:  # one step of several edits: compose their mappings
            top = self.undo_stack[-1]
            first = top.mapping
            if first is None:
                first = np.arange(top.world.model.n_particles)
            later = change.mapping
            composed = np.where(later >= 0, first[np.maximum(later, 0)], -1)
            self.undo_stack[-1] = top._replace(mapping=composed)
        self.merge_open = merge
        return kept

    def undo(self, current: World) -> World:
        """The world before the last step; particles that stay keep their current motion."""
        if not self.undo_stack:
            raise ModelError("nothing to undo")
        snapshot = self.undo_stack.pop()
        self.redo_stack.append(Snapshot(current, snapshot.mapping, snapshot.whole))
        self.merge_open = None
        return _undone(current, snapshot)

    def redo(self, current: World) -> World:
        """The world after the last undone step; particles that stay keep their current motion."""
        if not self.redo_stack:
            raise ModelError("nothing to redo")
        snapshot = self.redo_stack.pop()
        self.undo_stack.append(Snapshot(current, snapshot.mapping, snapshot.whole))
        self.merge_open = None
        return _redone(current, snapshot)


def apply_edit(world: World, history: History, edit: Edit, t: float) -> tuple[World, Change]:
    """Apply ``edit`` to a copy of ``world`` at time ``t``, keeping ``history`` up to date.

    Returns the new world and the :class:`Change`; ``world`` is never changed.
    Raises what the edit raises (``history`` then is as it was).
    """
    if isinstance(edit, Undo):
        return history.undo(world), Change(None, edit)
    if isinstance(edit, Redo):
        return history.redo(world), Change(None, edit)
    new = world.copy()
    change = edit.apply(new, t)
    if edit.undoable:
        history.record(world, change, edit)
    return new, change


def replay(model: Model, edits: Iterable[Edit], *, undo_depth: int = 100) -> Model:
    """The model that ``edits`` (as a session applied them: its ``journal``) make of ``model``.

    No stepping: the applied edits carry what they read from the moving state,
    so the model comes out the same as the session's.
    """
    world = World.at_rest(model.copy(), "implicit", 1.0, 0.0)  # stepping settings: no model
    history = History(undo_depth)
    for edit in edits:
        world, _ = apply_edit(world, history, edit, 0.0)
    return world.model


def _undone(current: World, snapshot: Snapshot) -> World:
    """The world before the snapshot's edit, with the current motion of particles that stayed."""
    before = snapshot.world.copy()
    if snapshot.whole:
        return before  # reset, solve_static: the state before them comes back
    mapping = snapshot.mapping
    if mapping is None:
        mapping = np.arange(before.model.n_particles)
    x = np.array(before.positions)
    v = np.array(before.velocities)
    stayed = mapping >= 0
    x[mapping[stayed]] = current.positions[: len(mapping)][stayed]
    v[mapping[stayed]] = current.velocities[: len(mapping)][stayed]
    _settle_supports(before, x, v)
    return before


def _redone(current: World, snapshot: Snapshot) -> World:
    """The world after the snapshot's edit, with the current motion of particles that stayed."""
    after = snapshot.world.copy()
    if snapshot.whole:
        return after
    mapping = snapshot.mapping
    if mapping is None:
        mapping = np.arange(after.model.n_particles)
    x = np.array(after.positions)
    v = np.array(after.velocities)
    stayed = np.flatnonzero(mapping >= 0)
    x[stayed] = current.positions[mapping[stayed]]
    v[stayed] = current.velocities[mapping[stayed]]
    _settle_supports(after, x, v)
    return after


def _settle_supports(world: World, x: np.ndarray, v: np.ndarray) -> None:
    """Supports go where the model puts them, moving only as their drag says."""
    fixed = world.model.fixed
    x = np.where(fixed, world.model.positions, x)
    v = np.where(fixed, 0.0, v)
    for i, (velocity, _, _) in world.motions.items():
        v[i] = np.where(fixed[i], velocity, v[i])
    world.positions, world.velocities = frozen(x), frozen(v)
