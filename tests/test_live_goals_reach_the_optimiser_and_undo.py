"""Goals in the live viewer, without a browser: the goal list writes the goals-file
contract, bad goals change nothing, and the optimiser thread moves the session's form
to the goals, keeps the best when stopped and is undone in one step."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from funicular.design import design_from_dict, optimize
from funicular.errors import ModelError
from funicular.examples.nets import grid_net
from funicular.live.goals import GoalBoard, Optimiser
from funicular.session import Session
from live_page import wait as _wait

CENTRE = 44  # a 10 x 10 grid's particle next to its centre


@pytest.fixture
def net():
    model = grid_net(10, 10, supports="corners", stiffness=1e3)
    session = Session(model, drag=2.0)
    session.solve_static()
    session.flush()
    yield session
    session.stop()


def _form(session):
    session.flush()
    return session.model, np.array(session.state.positions)


def test_every_goal_kind_writes_an_entry_that_funicular_optimize_reads(net):
    model, x = _form(net)
    b = GoalBoard()
    b.set_parameter(model, "rest_length", "all", low=0.1, high=3.0)
    b.set_parameter(model, "support", "all", low=-2.0, high=2.0, axes="z")
    b.set_parameter(model, "load", [CENTRE], low=-5.0, high=0.0)
    b.target_height(model, x, [CENTRE], -2.0)
    b.target_height(model, x, [11, 12], "here")
    b.pin(model, x, [55])
    b.target_force(model, [0, 1], 5.0)
    b.target_length(model, [2], 1.2)
    b.equal_forces(model, [3, 4, 5])
    b.equal_lengths(model, x, [6, 7])
    b.reaction(model, [0], 25.0, axes="z")
    b.minimise_load_path(model, 1e-4)
    b.set_tension_only(True)
    doc = json.loads(json.dumps(b.document()))  # what Download goals JSON writes
    design = design_from_dict(doc, model)
    assert [g.kind for g in design.goals] == [
        "position", "position", "position", "force", "length", "equal_force", "equal_length",
        "reaction", "load_path",
    ]  # fmt: skip
    np.testing.assert_allclose(design.goals[1].target[:, 0], x[[11, 12], 2])
    np.testing.assert_allclose(design.goals[2].target, x[[55]])
    assert design.goals[6].index.tolist() == [6, 7]  # equal lengths: one length, none given
    assert doc["constraints"] == [{"kind": "force", "springs": "all", "min": 0.0}]
    assert doc["parameters"][1]["particles"] == [0, 9, 90, 99]
    other = GoalBoard()
    other.load(doc, model)  # Open goals file
    assert other.document() == doc


def _lengths(model, x):
    return np.linalg.norm(np.diff(x[model.springs_ends], axis=1)[:, 0], axis=1)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda b, m, x: b.target_height(m, x, [], 1.0),
            r"^target height: select one or more particles first$",
        ),
        (
            lambda b, m, x: b.target_height(m, x, [400], "here"),
            r"^target height: particle 400 does not exist \(the model has 100 particles\)$",
        ),
        (
            lambda b, m, x: b.target_height(m, x, [3], "high"),
            r"^target height must be a finite number, got 'high'$",
        ),
        (
            lambda b, m, x: b.target_force(m, [999], 1.0),
            r"^goal 2 \(force\): spring 999 is out of range",
        ),
        (lambda b, m, x: b.target_length(m, [1], -1.0), r"^target length must be >= 0, got -1.0$"),
        (
            lambda b, m, x: b.equal_forces(m, [1]),
            r"^goal 2 \(equal_force\): equal forces need two or more springs$",
        ),
        (
            lambda b, m, x: b.equal_lengths(m, x, [1]),
            r"^equal lengths: select two or more springs$",
        ),
        (
            lambda b, m, x: b.reaction(m, [5], 1.0),
            r"^goal 2 \(reaction\): particle 5 is not restrained along z, "
            r"so it has no reaction there$",
        ),
        (
            lambda b, m, x: b.minimise_load_path(m, -1.0),
            r"^load path: weight must be >= 0, got -1.0$",
        ),
        (
            lambda b, m, x: b.set_parameter(m, "mass", "all"),
            r"^parameter: unknown kind 'mass'; expected one of 'rest_length', ",
        ),
        (
            lambda b, m, x: b.set_parameter(m, "rest_length", "all", low=2.0, high=1.0),
            r"^parameter 1 \(rest_length\): min 2 > max 1$",
        ),
        (
            lambda b, m, x: b.set_parameter(m, "force_density", "all"),
            r"^parameter 1 \(force_density\): spring 0 is not a force-density spring",
        ),
        (
            lambda b, m, x: b.set_parameter(m, "support", [5]),
            r"^parameter 1 \(support\): particle 5 is not restrained along z",
        ),
        (lambda b, m, x: b.reweight(12345, 1.0), r"^goal 12345 does not exist$"),
        (
            lambda b, m, x: b.set_optimizer("newton"),
            r"^optimiser: unknown method 'newton'; "
            r"expected one of 'L-BFGS-B', 'SLSQP', 'trust-constr', 'least-squares', "
            r"'gauss-newton'$",
        ),
        (
            lambda b, m, x: b.load({"format": "funicular-goals", "version": 2}, m),
            r"^unsupported goals file version 2",
        ),
    ],
)
def test_bad_goal_input_is_refused_and_changes_nothing(net, call, message):
    model, x = _form(net)
    b = GoalBoard()
    b.target_height(model, x, [CENTRE], -1.0)
    before, version = b.document(), b.version
    with pytest.raises(ModelError, match=message):
        call(b, model, x)
    assert b.document() == before and b.version == version


def test_goals_are_reweighted_and_removed_and_show_their_worst_error(net):
    model, x = _form(net)
    b = GoalBoard()
    height = b.target_height(model, x, [CENTRE], float(x[CENTRE, 2]) - 0.5)
    force = b.target_force(model, [0], 0.0)
    rows = dict((r.id, w) for r, w in b.errors(model, x))
    assert rows[height.id] == pytest.approx(0.5)
    forces = _lengths(model, x) - model.springs_rest_lengths
    assert rows[force.id] == pytest.approx(abs(model.springs_stiffness[0] * forces[0]))
    b.reweight(height.id, 4.0)
    assert b.document()["goals"][0]["weight"] == 4.0
    b.remove(force.id)
    assert [g.id for g in b.goals] == [height.id]


def test_two_tabs_see_one_goal_list():
    """The board belongs to the server: what one tab adds, every tab is told and shows."""
    model = grid_net(4, 4, supports="corners")
    b = GoalBoard()
    seen_a, seen_b = [], []
    b.subscribe(lambda board: seen_a.append(board.document()))
    stop_b = b.subscribe(lambda board: seen_b.append(board.document()))
    b.target_height(model, model.positions, [5], -1.0)  # from tab A
    b.target_force(model, [0, 1], 2.0)  # from tab B
    assert seen_a == seen_b and len(seen_a) == 2
    stop_b()  # tab B closes
    b.remove(b.goals[0].id)
    assert len(seen_a) == 3 and len(seen_b) == 2


def _height_design(session, target):
    model, x = _form(session)
    b = GoalBoard(tolerance=1e-4)
    b.set_parameter(model, "rest_length", "all", low=0.05, high=5.0)
    b.target_height(model, x, [CENTRE], target)
    b.set_optimizer(max_iterations=300)
    return b


def test_optimiser_moves_the_session_form_to_the_target_and_undo_brings_it_back(net):
    model, before = _form(net)
    target = float(before[CENTRE, 2]) - 1.0
    board = _height_design(net, target)
    run = Optimiser(net, board, rate=50.0)
    run.start()
    assert run.wait(120) and run.error is None
    model, x = _form(net)
    assert abs(x[CENTRE, 2] - target) <= board.tolerance
    assert run.result.converged and run.frames >= 1
    # the session holds the optimised model: its own equilibrium is the form shown
    reference = optimize(before_model(net, before), board.design(model))
    np.testing.assert_allclose(
        model.springs_rest_lengths, reference.model.springs_rest_lengths, rtol=1e-6
    )
    net.undo()
    np.testing.assert_allclose(_form(net)[1], before, atol=1e-12)


def before_model(session, positions):
    return session.model.replace(positions=positions)


def test_stop_keeps_the_best_form_so_far_and_the_session_steps_again(net):
    model, before = _form(net)
    board = _height_design(net, float(before[CENTRE, 2]) - 3.0)
    board.set_optimizer(max_iterations=100000)
    board.set_parameter(model, "rest_length", "all", low=0.05, high=5.0)
    board.target_force(model, list(range(model.n_springs)), 1.0)  # slow: many conflicting goals
    net.start()
    run = Optimiser(net, board, rate=20.0)
    gate, inside = threading.Event(), threading.Event()

    def hold(progress):  # holds the run after its first iterations until Stop is pressed
        if progress.running and progress.iteration >= 1 and not gate.is_set():
            inside.set()
            gate.wait(60)

    run.subscribe(hold)
    run.start()
    assert net.paused  # no physics while the optimiser owns the form
    assert _wait(inside.is_set, 60)
    stopping = threading.Thread(target=run.stop, args=(60,))
    stopping.start()
    assert _wait(lambda: run.stop_requested)
    gate.set()
    stopping.join(60)
    result = run.result
    assert result.stopped and result.loss < result.loss_initial
    np.testing.assert_allclose(
        _form(net)[0].springs_rest_lengths, result.model.springs_rest_lengths
    )
    assert not run.running and not net.paused
    steps = net.steps
    assert _wait(lambda: net.steps > steps)  # physics goes on after the optimisation
    with pytest.raises(ModelError, match=r"^optimise: an optimisation is running; stop it first$"):
        run.start()
        run.start()
    run.stop(60)


def test_optimise_without_goals_or_parameters_says_what_is_missing(net):
    run = Optimiser(net, GoalBoard())
    with pytest.raises(ModelError, match=r"^optimise: add a goal first$"):
        run.start()
    model, x = _form(net)
    board = GoalBoard()
    board.target_height(model, x, [CENTRE], -1.0)
    with pytest.raises(ModelError, match=r"^optimise: choose what the optimiser may change first$"):
        Optimiser(net, board).start()
    assert net.undo_steps == 1  # only the static solve of the fixture


def test_optimise_again_goes_on_from_the_last_loss_and_never_first_rises(net):
    model, before = _form(net)
    board = _height_design(net, float(before[CENTRE, 2]) - 2.0)
    board.equal_forces(model, list(range(model.n_springs)))  # cannot be met: runs go on
    board.set_optimizer(max_iterations=15)
    run = Optimiser(net, board)
    run.start()
    assert run.wait(120) and run.error is None
    first = run.result
    run.start()  # Optimise again, on the form the first run left
    assert run.wait(120) and run.error is None
    second = run.result
    assert second.report.start == "warm start"
    assert second.loss_initial == pytest.approx(first.loss, rel=1e-9)
    assert all(b <= a for a, b in zip(second.history, second.history[1:], strict=False))
    assert second.loss <= first.loss
