"""Value edits keep the structure (the same object, no rebuild); topology and support edits
rebuild it."""

import pytest

from funicular.examples import grid
from funicular.session import Session


@pytest.fixture()
def session():
    s = Session(grid(5, inset=1))
    s.step(2)
    return s


VALUE_EDITS = [
    lambda s: s.set_rest_lengths(scale=1.05),
    lambda s: s.set_rest_lengths(0.9, springs=[0, 1]),
    lambda s: s.set_stiffness(scale=2.0),
    lambda s: s.set_stiffness(500.0, springs=3),
    lambda s: s.set_damping(0.5),
    lambda s: s.set_drag(0.1),
    lambda s: s.set_gravity([0.0, 0.0, -5.0]),
    lambda s: s.set_load(12, [0.0, 0.0, -3.0]),
    lambda s: s.set_mass(12, 2.0),
    lambda s: s.move_support(6, [1.0, 1.0, 0.2]),
    lambda s: s.drag_support(6, [1.0, 1.0, 0.4], 0.5),
    lambda s: s.set_integrator("rk4", dt=0.01),
    lambda s: s.solve_static(),
]

TOPOLOGY_EDITS = [
    lambda s: s.add_spring(0, 6, stiffness=100.0),
    lambda s: s.remove_spring(0),
    lambda s: s.subdivide_spring(5),
    lambda s: s.add_particle([9.0, 9.0, 0.0], fixed=True),
    lambda s: s.remove_particle(24),
    lambda s: s.fix(12, "z"),
    lambda s: s.release(6, "x"),
]


@pytest.mark.parametrize("edit", VALUE_EDITS)
def test_a_value_edit_keeps_the_structure(session, edit):
    structure, builds, version = session.structure, session.structure_builds, session.model_version
    edit(session)
    session.step(1)
    assert session.model_version == version + 1
    assert session.structure is structure
    assert session.structure_builds == builds


@pytest.mark.parametrize("edit", TOPOLOGY_EDITS)
def test_a_topology_or_support_edit_rebuilds_it(session, edit):
    structure, builds, version = session.structure, session.structure_builds, session.model_version
    edit(session)
    session.step(1)
    assert session.model_version == version + 1
    assert session.structure is not structure
    assert session.structure_builds == builds + 1
    assert session.structure.matches(session.model.springs_ends, session.model.fixed)


def test_edits_applied_together_rebuild_once(session):
    builds = session.structure_builds
    session.add_spring(0, 6, stiffness=100.0)
    session.add_spring(1, 7, stiffness=100.0)
    session.fix(12)
    session.set_rest_lengths(scale=1.01)
    session.step(1)
    assert session.structure_builds == builds + 1
    assert session.model_version == 4
