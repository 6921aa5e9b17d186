"""Sets added by ``with_elements`` survive ``replace`` and the topology operations.

A set's particles are renumbered where an operation renumbers the model's (removing a
particle), and an edit that would cut an element, or a set that cannot be renumbered,
is refused by name. The test-only angle springs (``angle_springs.py``) are the set.
"""

from __future__ import annotations

import numpy as np
import pytest

from angle_springs import AngleSprings
from funicular import solve
from funicular.elements import element_sets, with_elements
from funicular.errors import ModelError
from funicular.examples import chain


def bent(n: int = 5):
    """A chain of n springs whose inner particles carry angle springs at rest at a bend."""
    model = chain(n)
    x = np.array(model.positions)
    x[1:-1, 2] -= 0.1 * np.arange(1, n)  # a bent start, so the angles are not all π
    model = model.replace(positions=x)
    tuples = [[i - 1, i, i + 1] for i in range(1, n)]
    return with_elements(model, AngleSprings.at_rest(tuples, [5.0] * len(tuples), x))


def angles(model) -> AngleSprings:
    (s,) = [s for s in element_sets(model) if s.kind == "angle_spring"]
    return s


def test_replace_keeps_the_set_and_its_physics():
    model = bent()
    damped = model.replace(springs_damping=np.full(model.n_springs, 1.0))
    assert [s.kind for s in element_sets(damped)] == ["spring", "angle_spring"]
    assert angles(damped) is angles(model)
    heavier = model.replace(masses=2 * model.masses)
    direct = with_elements(chain(5).replace(positions=model.positions, masses=2 * model.masses),
                           angles(model))  # fmt: skip
    np.testing.assert_array_equal(solve(heavier).positions, solve(direct).positions)


def test_replace_with_too_few_particles_for_the_set_is_refused_by_name():
    model = bent()
    with pytest.raises(ModelError) as error:
        model.replace(
            positions=model.positions[:5],
            masses=model.masses[:5],
            fixed=model.fixed[:5],
            loads=model.loads[:5],
            springs_ends=model.springs_ends[:4],
            springs_stiffness=model.springs_stiffness[:4],
            springs_EA=model.springs_EA[:4],
            springs_force_density=model.springs_force_density[:4],
            springs_rest_lengths=model.springs_rest_lengths[:4],
            springs_damping=model.springs_damping[:4],
            springs_behavior=model.springs_behavior[:4],
            springs_groups=model.springs_groups[:4],
        )
    assert str(error.value) == (
        "element set 'angle_spring': element 3 names particle 5, which does not exist "
        "(the model has 5 particles)"
    )


@pytest.mark.parametrize(
    "edit",
    [
        lambda m: m.with_spring(0, 2, stiffness=10.0),
        lambda m: m.with_particle([0.0, 1.0, 0.0]),
        lambda m: m.subdivided(2, 3),
        lambda m: m.select_springs([0, 1, 2]),
        lambda m: m.with_fixed(2),
        lambda m: m.with_load(2, [0.0, 0.0, -1.0]),
    ],
)
def test_the_edits_that_keep_the_numbering_keep_the_set(edit):
    model = bent()
    out = edit(model)
    np.testing.assert_array_equal(angles(out).particles, angles(model).particles)


def test_removing_a_particle_renumbers_the_set_and_keeps_each_angle():
    # elements away from particle 0, which is removed: every number above it shifts down
    x = bent().positions
    tuples = [[2, 3, 4], [3, 4, 5]]
    set_ = AngleSprings.at_rest(tuples, [5.0, 7.0], x)
    model = with_elements(chain(5).replace(positions=x), set_)
    out = model.without_particle(0)
    np.testing.assert_array_equal(angles(out).particles, [[1, 2, 3], [2, 3, 4]])
    np.testing.assert_array_equal(angles(model).particles, tuples)  # the source as it was
    moved = x + 0.05 * np.random.default_rng(3).normal(size=x.shape)
    assert angles(out).energy(moved[1:]) == pytest.approx(angles(model).energy(moved), rel=1e-14)


def test_removing_a_particle_an_element_meets_is_refused_by_name():
    model = bent()
    with pytest.raises(ModelError) as error:
        model.without_particle(2)
    assert str(error.value) == (
        "without_particle 2: particle 2 is in element 0 of the 'angle_spring' set added by "
        "with_elements, which an edit does not cut; remove it from the set first"
    )


class ReadOnlyAngles(AngleSprings):
    """Angle springs whose particles cannot be set (and no ``renumbered`` of their own)."""

    def __init__(self, particles, k, c0) -> None:
        self._particles = np.asarray(particles, np.int64).reshape(-1, 3)
        self.k, self.c0 = np.asarray(k, float), np.asarray(c0, float)

    @property
    def particles(self):  # type: ignore[override]
        return self._particles


class RenumberingAngles(AngleSprings):
    """Angle springs that renumber themselves (and count the calls)."""

    calls = 0

    def renumbered(self, mapping):
        RenumberingAngles.calls += 1
        return RenumberingAngles(mapping[self.particles], self.k, self.c0)


def test_a_set_that_cannot_be_renumbered_is_refused_and_one_that_can_renumbers_itself():
    x = chain(5).positions
    frozen = with_elements(chain(5), ReadOnlyAngles([[2, 3, 4]], [1.0], [0.5]))
    with pytest.raises(ModelError) as error:
        frozen.without_particle(0)
    assert str(error.value) == (
        "without_particle 0: the 'angle_spring' set cannot be renumbered (its particles "
        "cannot be set; give it a renumbered(mapping) method)"
    )
    own = with_elements(chain(5).replace(positions=x), RenumberingAngles([[2, 3, 4]], [1.0], [0.5]))
    out = own.without_particle(0)
    assert RenumberingAngles.calls == 1
    assert isinstance(angles(out), RenumberingAngles)
    np.testing.assert_array_equal(angles(out).particles, [[1, 2, 3]])
