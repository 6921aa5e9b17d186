"""Sections give the stiffnesses of their shapes; bad rods and sections are refused by name.

The rectangle's torsion constant is checked against Timoshenko & Goodier's table, the tube's
and the I-section's second moments against the sums of their parts, and the stress a rod
reports against M / W by hand.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import ModelBuilder, solve
from funicular.elements.rods import Rods, add_rod
from funicular.elements.sections import i_section, rectangle, tube
from funicular.errors import ModelError
from rod_models import straight_rod

TIMOSHENKO = {1.0: 0.141, 1.5: 0.196, 2.0: 0.229, 3.0: 0.263, 5.0: 0.291, 10.0: 0.312}
"""β of J = β a b³ for an a × b rectangle by a / b (Timoshenko & Goodier, table 6)."""


@pytest.mark.parametrize("ratio", list(TIMOSHENKO))
def test_a_rectangles_torsion_constant_is_timoshenkos(ratio):
    for b, h in ((ratio, 1.0), (1.0, ratio)):  # either way round
        s = rectangle(E=1.0, G=1.0, b=b, h=h)
        assert s.J / ratio == pytest.approx(TIMOSHENKO[ratio], abs=6e-4)


@given(b=st.floats(0.01, 1.0), h=st.floats(0.01, 1.0))
@settings(max_examples=50, deadline=None)
def test_a_rectangle_has_its_second_moments_and_torsion_constant(b, h):
    s = rectangle(E=2.0, G=1.0, b=b, h=h)
    assert s.EA == pytest.approx(2 * b * h)
    assert s.EI1 == pytest.approx(2 * b * h**3 / 12)
    assert s.EI2 == pytest.approx(2 * h * b**3 / 12)
    assert s.GJ == pytest.approx(s.J) and s.J < max(b, h) * min(b, h) ** 3 / 3
    assert s.W1 == pytest.approx(b * h**2 / 6)


@given(D=st.floats(0.01, 1.0), ratio=st.floats(0.01, 0.5))
@settings(max_examples=30, deadline=None)
def test_a_tube_is_the_difference_of_two_discs(D, ratio):
    t = ratio * D
    s = tube(E=3.0, G=1.0, D=D, t=t)
    d = D - 2 * t
    assert s.A == pytest.approx(np.pi * (D**2 - d**2) / 4)
    assert s.I1 == pytest.approx(np.pi * D**4 / 64 - np.pi * d**4 / 64)
    assert s.J == pytest.approx(2 * s.I1)


def test_an_i_section_is_its_flanges_and_web():
    h, b, tw, tf = 0.3, 0.15, 0.007, 0.01
    s = i_section(E=1.0, G=1.0, h=h, b=b, tw=tw, tf=tf)
    web = h - 2 * tf
    flanges = 2 * (b * tf**3 / 12 + b * tf * ((h - tf) / 2) ** 2)
    assert s.I1 == pytest.approx(flanges + tw * web**3 / 12)
    assert s.I2 == pytest.approx(2 * tf * b**3 / 12 + web * tw**3 / 12)
    assert s.c1 == h / 2 and s.c2 == b / 2


def test_a_rod_of_a_section_reports_its_extreme_fibre_stress():
    # a clamped lath laid flat (its width b along m1 = y) under a small tip load bends
    # the easy way, about m1: at the clamp's vertex M ≈ P times the tip's lever, σ = M / W1
    section = rectangle(E=1e7, G=4e6, b=0.05, h=0.01)
    P, L = 0.01, 1.0
    model, rod = straight_rod(
        20, L, section=section, start="clamped", load=[0, 0, -P], normal=[0, 1, 0]
    )
    result = solve(model)
    moments = rod.moments(result.positions)
    stresses = rod.stresses(result.positions)
    np.testing.assert_allclose(
        stresses, np.abs(moments[:, 0]) / section.W1 + np.abs(moments[:, 1]) / section.W2
    )
    clamp = np.argmax(np.abs(moments[:, 0]))
    lever = result.positions[rod.nodes[-1], 0] - result.positions[rod.nodes[0], 0]
    assert abs(moments[clamp, 0]) == pytest.approx(P * lever, rel=2e-3)
    assert np.argmax(stresses) == clamp


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: rectangle(E=1.0, G=1.0, b=-1.0, h=1.0),
            "section b must be a positive number, got -1.0",
        ),
        (
            lambda: tube(E=1.0, G=1.0, D=1.0, t=0.6),
            "section wall t = 0.6 is thicker than half the diameter D = 1.0",
        ),
        (
            lambda: i_section(E=1.0, G=1.0, h=0.1, b=0.1, tw=0.01, tf=0.05),
            "section flanges 2 tf = 0.1 must be thinner than h = 0.1 "
            "and the web tw = 0.01 no wider than b = 0.1",
        ),
        (
            lambda: tube(E=float("nan"), G=1.0, D=1.0, t=0.1),
            "section E must be a positive number, got nan",
        ),
    ],
)
def test_bad_sections_are_refused_naming_the_value(call, message):
    with pytest.raises(ModelError) as error:
        call()
    assert str(error.value) == message


def rod(points, **options):
    return add_rod(ModelBuilder(), points, **{"EI": 1.0, "GJ": 1.0, "EA": 1.0, **options})


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: rod([[0, 0, 0]]),
            "a rod needs at least 2 finite points (x, y, z), got shape (1, 3)",
        ),
        (lambda: rod([[0, 0, 0], [1, 0, 0], [1, 0, 0]]), "rod points 1 and 2 coincide"),
        (
            lambda: rod([[0, 0, 0], [1, 0, 0], [0.2, 0, 0]]),
            "a rod may not fold back on itself (a turn of more than 120°)",
        ),
        (
            lambda: rod([[0, 0, 0], [1, 0, 0]], start="glued"),
            "rod start must be one of free, pinned, fork, clamped, got 'glued'",
        ),
        (
            lambda: rod([[0, 0, 0], [1, 0, 0]]),
            "a rod of one edge needs a fork or clamped end to hold its frame",
        ),
        (
            lambda: rod([[0, 0, 0], [1, 0, 0], [2, 0, 0]], normal=[1, 0, 0]),
            "a rod's normal is parallel to one of its edges",
        ),
        (
            lambda: rod([[0, 0, 0], [1, 0, 0]], section=rectangle(E=1.0, G=1.0, b=1.0, h=1.0)),
            "give a rod either a section or its stiffnesses, not both",
        ),
        (
            lambda: add_rod(ModelBuilder(), [[0, 0, 0], [1, 0, 0]], EI=1.0),
            "a rod needs EI, GJ and EA (or a section)",
        ),
        (
            lambda: Rods([[0, 1, 2, 3, 4], [0, 1, 2, 3, 4]], EI=[[1, 1], [1, -2]], GJ=1, length=1),
            "rod element 1: EI must be >= 0, got [1.0, -2.0]",
        ),
        (
            lambda: Rods([[0, 1, 2, 3, 4]], EI=1, GJ=1, length=0.0),
            "rod element 0: length must be > 0, got 0.0",
        ),
        (
            lambda: Rods([[0, 1, 2, 3, 4]], EI=1, GJ=1, length=1, twist=4.0),
            "rod element 0: twist must be in (-pi, pi), got 4.0",
        ),
    ],
)
def test_bad_rods_are_refused_naming_the_item(call, message):
    with pytest.raises(ModelError) as error:
        call()
    assert str(error.value) == message
