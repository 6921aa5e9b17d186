"""Every edit is checked in the caller's thread: a bad one raises ModelError and changes nothing."""

import numpy as np
import pytest

from funicular import FunicularError, ModelError, solve
from funicular.examples import chain, grid
from funicular.io.model_file import model_document
from funicular.session import Session
from funicular.solvers.dynamics import StopRules


@pytest.fixture()
def session():
    return Session(grid(5, inset=1))


BAD = [
    (
        lambda s: s.move_support(7, [0, 0, 0]),
        "particle 7 is not a support (restrained on no axis); fix() it first",
    ),
    (
        lambda s: s.move_support(99, [0, 0, 0]),
        "particle 99 does not exist (the model has 25 particles)",
    ),
    (
        lambda s: s.move_support(6, [0, 0]),
        "support 6: position must be 3 finite numbers, got [0, 0]",
    ),
    (lambda s: s.drag_support(6, [0, 0, 1], 0.0), "support 6: duration must be > 0 s, got 0.0"),
    (lambda s: s.remove_spring(40), "spring 40 does not exist (the model has 40 springs)"),
    (lambda s: s.subdivide_spring(-1), "spring -1 does not exist (the model has 40 springs)"),
    (lambda s: s.add_spring(0, 0, stiffness=1.0), "spring 40 joins particle 0 to itself"),
    (
        lambda s: s.add_spring(0, 1, stiffness=1.0),
        "spring 40 duplicates spring 0: both join particles 0 and 1",
    ),
    (
        lambda s: s.add_spring(0, 25, stiffness=1.0),
        "spring 40: end 25 is out of range (the model has 25 particles)",
    ),
    (
        lambda s: s.add_spring(0, 6),
        "spring 40: give exactly one of 'stiffness' and 'EA', got neither",
    ),
    (lambda s: s.set_rest_lengths(scale=-1), "rest length: scale must be > 0, got -1"),
    (
        lambda s: s.set_rest_lengths(1.0, scale=2.0),
        "rest length: give exactly one of a value and scale",
    ),
    (
        lambda s: s.set_rest_lengths(-1.0, springs=[2]),
        "spring 2: rest length must be finite and > 0, got -1.0",
    ),
    (
        lambda s: s.set_rest_lengths([1.0, 2.0], springs=[1, 2, 3]),
        "rest length: 2 values for 3 springs",
    ),
    (
        lambda s: s.set_stiffness(scale=2.0, group="ribs"),
        "stiffness: no spring is in group 'ribs' (groups: none)",
    ),
    (lambda s: s.set_damping(-1.0), "spring 0: damping must be finite and >= 0, got -1.0"),
    (lambda s: s.set_mass(3, -2.0), "particle 3: mass must be a finite number >= 0, got -2.0"),
    (
        lambda s: s.set_load(3, [0, 0, float("nan")]),
        "load on particle 3: force must be 3 finite numbers, got [0, 0, nan]",
    ),
    (lambda s: s.set_gravity("down"), "gravity must be 3 finite numbers, got 'down'"),
    (lambda s: s.set_drag(-0.5), "drag must be a finite number >= 0, got -0.5"),
    (
        lambda s: s.set_integrator("euler"),
        "unknown integrator 'euler'; use 'implicit', 'rk4', 'semi-implicit'",
    ),
    (lambda s: s.fix(2, "w"), "particle 2: unknown axis 'w' in 'w'; use x, y and z"),
    (lambda s: s.remove_particle(25), "particle 25 does not exist (the model has 25 particles)"),
    (lambda s: s.undo(), "nothing to undo"),
    (lambda s: s.redo(), "nothing to redo"),
    (
        lambda s: s.solve_static(foo=1),
        "solve_static: unknown option 'foo'; use 'backend', 'blas_threads', 'check_stability', "
        "'continuation', 'factor_threads', 'max_iterations', 'method', 'progress', 'tolerance'",
    ),
    (lambda s: s.fix([3, 25]), "particle 25 does not exist (the model has 25 particles)"),
    (
        lambda s: s.set_mass([3, 4], -1.0),
        "particles 3, 4: mass must be a finite number >= 0, got -1.0",
    ),
    (lambda s: s.set_group([1, 40], "ribs"), "spring 40 does not exist (the model has 40 springs)"),
    (lambda s: s.set_group([1], 7), "group must be a string, got 7"),
    (
        lambda s: s.subdivide_spring(3, n=1),
        "spring 3: subdivide into an integer n >= 2 pieces, got 1",
    ),
]


@pytest.mark.parametrize(("edit", "message"), BAD)
def test_a_bad_edit_raises_and_changes_nothing(session, edit, message):
    before = model_document(session.model)
    with pytest.raises(ModelError) as caught:
        edit(session)
    assert str(caught.value) == message
    assert session.pending == 0
    session.flush()
    assert session.model_version == 0
    assert model_document(session.model) == before


def test_indices_returned_by_queued_edits_can_be_used_at_once(session):
    i = session.add_particle([2.0, 2.0, 1.0])
    s = session.add_spring(i, 12, stiffness=100.0)
    j = session.subdivide_spring(s)
    assert (i, s, j) == (25, 40, 26)
    session.remove_particle(i)
    with pytest.raises(ModelError, match="particle 26 does not exist"):
        session.fix(26)  # the queued removal shifted the index
    session.flush()
    assert session.model.n_particles == 26
    assert session.model_version == 4


def test_undo_and_reset_bring_the_model_back():
    model = chain(6)
    s = Session(model, drag=1.0)
    s.step(5)
    s.set_rest_lengths(scale=2.0)
    s.flush()
    s.undo()
    s.flush()
    assert np.array_equal(s.model.springs_rest_lengths, model.springs_rest_lengths)
    s.step(3)
    moving = np.array(s.state.positions)
    s.remove_particle(3)
    s.step(0)
    assert s.model.n_particles == 6
    s.undo()
    s.flush()
    assert s.model.n_particles == 7 and s.model.n_springs == 6
    # the particles that stayed keep their current motion, the removed one comes back
    assert np.array_equal(np.delete(s.state.positions, 3, axis=0), np.delete(moving, 3, axis=0))
    assert np.array_equal(s.state.positions[3], moving[3])
    s.reset()
    s.flush()
    assert s.time == 0.0 and model_document(s.model) == model_document(model)
    assert np.array_equal(s.state.positions, model.positions)


def test_drag_support_moves_it_at_constant_speed_and_stops_on_target():
    model = chain(6)
    s = Session(model, dt=0.05, drag=1.0)
    s.drag_support(6, [10.0, 0.0, 2.0], 1.0)
    s.run(StopRules(max_time=0.5))
    assert s.state.positions[6] == pytest.approx([10.0, 0.0, 1.0])
    s.run(StopRules(max_time=1.0))
    assert np.array_equal(s.state.positions[6], [10.0, 0.0, 2.0])
    assert np.array_equal(s.state.velocities[6], [0.0, 0.0, 0.0])
    assert np.array_equal(s.model.positions[6], [10.0, 0.0, 2.0])


def test_solve_static_jumps_to_the_newton_equilibrium():
    model = chain(8)
    s = Session(model)
    s.step(4)
    s.solve_static()
    s.flush()
    expected = solve(model).positions
    assert s.last_equilibrium.converged
    assert np.abs(s.state.positions - expected).max() < 1e-9
    assert not np.any(s.state.velocities)
    assert s.last_frame.relative_residual < 1e-9


def test_background_thread_start_pause_resume_stop():
    s = Session(chain(6), dt=0.01, drag=1.0)
    s.start(realtime=False)
    try:
        deadline = 0
        while s.steps < 5 and deadline < 10_000:
            deadline += 1
            s.flush(timeout=0.01)
        assert s.running and not s.paused
        with pytest.raises(FunicularError, match="cannot step: the session is running"):
            s.step()
        s.pause()
        assert s.paused and not s.running
        t = s.time
        s.set_mass(2, 3.0)
        s.flush()
        assert s.model.masses[2] == 3.0 and s.time == t  # applied while paused, no step taken
        s.resume()
    finally:
        report = s.stop()
    assert not s.running and not s.paused
    assert report.stopped_by == "stopped" and report.reason.startswith("stopped at t = ")
    s.step(1)  # a stopped session steps again
    assert s.errors == []


def test_frames_reach_subscribers_and_a_failing_callback_is_removed():
    s = Session(chain(6))
    frames = []
    sub = s.subscribe(frames.append, rate=1e6)
    broken = s.subscribe(lambda frame: 1 / 0, rate=1e6)
    s.step(3)
    s.set_rest_lengths(scale=1.1)
    s.step(1)
    steps = [f.step for f in frames]
    assert steps == sorted(steps) and {1, 2, 3, 4} <= set(steps)
    last = frames[-1]
    assert last.model_version == 1 and last.forces.shape == (6,) and last.time == s.time
    assert last.state is s.state
    assert isinstance(broken.error, ZeroDivisionError)
    assert any("ZeroDivisionError" in e for e in s.errors)
    sub.remove()
    s.step(1)
    assert frames[-1] is last


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda s: s.set_stiffness(scale=2.0),
            "spring 0 is a force-density spring: it has no stiffness (its force is q·l; "
            "change its force density, or select elastic springs)",
        ),
        (
            lambda s: s.set_rest_lengths(1.0, springs=[3]),
            "spring 3 is a force-density spring: it has no rest length (its force is q·l; "
            "change its force density, or select elastic springs)",
        ),
    ],
)
def test_a_force_density_spring_takes_no_stiffness_or_rest_length(edit, message):
    from funicular.examples import cable_net

    s = Session(cable_net(5))
    before = model_document(s.model)
    with pytest.raises(ModelError) as caught:
        edit(s)
    assert str(caught.value) == message
    s.flush()
    assert model_document(s.model) == before
    s.set_damping(0.5, springs=[3])  # damping along the spring stays allowed
    s.flush()
    assert s.model.springs_damping[3] == 0.5
