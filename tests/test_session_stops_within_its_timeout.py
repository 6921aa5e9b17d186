"""stop() ends the background thread within its timeout even with slow edits queued (a static
solve in progress gives up), and says so when the thread could not stop."""

import threading
import time

import pytest

from funicular import FunicularError
from funicular.examples import grid
from funicular.session import Session


def test_stop_interrupts_queued_static_solves():
    session = Session(grid(16, inset=1), dt=0.01)
    session.start(realtime=False)
    for _ in range(30):  # each takes a few tenths of a second
        session.solve_static(tolerance=1e-300)
    deadline = time.monotonic() + 10
    while session.pending == 30 and time.monotonic() < deadline:
        time.sleep(0.005)  # the first solve is under way
    started = time.monotonic()
    report = session.stop(timeout=3)
    assert time.monotonic() - started < 3
    assert not session.running and session.wait(0)
    assert report.stopped_by == "stopped"
    assert session.pending > 20  # what did not start stays queued
    assert session.errors in ([], ["solve_static: interrupted because the session is stopping"])


def test_stop_raises_when_the_thread_cannot_stop_in_time_and_can_be_called_again():
    session = Session(grid(4, inset=1), dt=0.01)
    gate = threading.Event()
    session.subscribe(lambda frame: gate.wait(20), rate=1e6)  # a frame callback that hangs
    session.start(realtime=False)
    time.sleep(0.1)
    with pytest.raises(FunicularError) as caught:
        session.stop(timeout=0.2)
    assert str(caught.value) == (
        "the session's thread did not stop within 0.2 s "
        "(a step or a frame callback is still running); call stop() again to wait"
    )
    gate.set()
    assert session.stop().stopped_by == "stopped"
    assert not session.running


def test_stop_has_a_default_timeout():
    import inspect

    assert inspect.signature(Session.stop).parameters["timeout"].default == 10.0


def test_a_frame_callback_may_stop_the_session_it_belongs_to():
    session = Session(grid(4, inset=1), dt=0.01)
    session.subscribe(lambda frame: frame.step >= 3 and session.stop(), rate=1e6)
    session.start(realtime=False)
    assert session.wait(10)
    assert session.last_report.stopped_by == "stopped"
    session.set_mass(5, 2.0)
    session.step(1)  # a session stopped from inside steps and edits again
    assert session.model.masses[5] == 2.0
