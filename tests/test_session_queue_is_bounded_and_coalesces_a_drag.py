"""The edit queue is bounded: the moves of a drag (and a value set again and again) take one
place, and beyond the limit an edit waits for room and then is refused with the reason."""

import contextlib
import threading
import time

import numpy as np
import pytest

from funicular import FunicularError
from funicular.examples import grid
from funicular.session import Session


@contextlib.contextmanager
def held(edit_timeout=0.2):
    """A running session whose thread is held in a frame callback until ``gate`` is set."""
    session = Session(grid(5, inset=1), dt=0.01, max_pending=5, edit_timeout=edit_timeout)
    gate, inside = threading.Event(), threading.Event()

    def hold(frame):
        inside.set()
        gate.wait(20)

    sub = session.subscribe(hold, rate=1e6)
    session.start(realtime=False)
    assert inside.wait(10)
    try:
        yield session, gate, sub
    finally:
        sub.remove()
        gate.set()
        session.stop()


@pytest.fixture()
def blocked():
    with held() as parts:
        yield parts


def test_a_drag_takes_one_place_and_the_last_move_wins(blocked):
    session, gate, sub = blocked
    support = 6
    start = session.model.positions[support].copy()
    for k in range(1, 501):
        session.move_support(support, start + [0.0, 0.0, 0.001 * k])
    for k in range(1, 101):
        session.set_load(12, [0.0, 0.0, -0.01 * k])
    assert session.pending == 2
    sub.remove()
    gate.set()
    session.flush()
    np.testing.assert_allclose(session.model.positions[support], start + [0, 0, 0.5])
    np.testing.assert_allclose(session.model.loads[12], [0, 0, -1.0])
    assert session.model_version == 2 and session.undo_steps == 2  # a drag, then a load
    assert [name for _, _, name in session.log] == ["move_support", "set_load"]


def test_beyond_the_limit_an_edit_waits_then_is_refused(blocked):
    session, gate, sub = blocked
    for _ in range(5):
        session.set_rest_lengths(scale=1.01)  # a scale compounds: never merged
    started = time.monotonic()
    with pytest.raises(FunicularError) as caught:
        session.set_rest_lengths(scale=1.01)
    assert time.monotonic() - started >= 0.2
    assert str(caught.value) == (
        "set rest length: refused after waiting 0.2 s for room: 5 edits are already waiting "
        "(the limit); send edits more slowly or let the session step"
    )
    assert session.pending == 5
    sub.remove()
    gate.set()
    session.flush()
    assert session.model_version == 5


def test_an_edit_that_waits_for_room_goes_in_once_the_thread_moves_on():
    with held(edit_timeout=10.0) as (session, gate, sub):
        for _ in range(5):
            session.set_rest_lengths(scale=1.01)
        threading.Timer(0.3, lambda: (sub.remove(), gate.set())).start()
        session.set_rest_lengths(scale=1.01)  # blocks until the thread applies a batch
        session.flush()
        assert session.model_version == 6
        assert session.model.springs_rest_lengths[0] == pytest.approx(1.01**6)


def test_a_stopped_session_applies_edits_to_make_room():
    session = Session(grid(4, inset=1), max_pending=3)
    for _ in range(10):
        session.set_rest_lengths(scale=1.1)
    assert session.pending <= 3
    session.flush()
    assert session.model_version == 10
    assert session.model.springs_rest_lengths[0] == pytest.approx(1.1**10)
