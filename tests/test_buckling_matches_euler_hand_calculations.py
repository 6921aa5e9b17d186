"""Euler loads π²EI/(KL)² and utilisations of the standing form's compression members."""

import math

import numpy as np
import pytest

from funicular import ModelError, solve
from funicular.examples import three_bar
from funicular.statics.buckling import (
    Section,
    buckling,
    buckling_colors,
    euler_load,
    parse_section,
    second_moment,
)


def test_euler_loads_by_hand():
    # EI = 100, L = 2: π² 100 / 4
    assert euler_load(Section(EI=100.0), 2.0) == pytest.approx(246.7401100272339, rel=1e-14)
    # fixed-free (K = 2) is a quarter of that
    assert euler_load(Section(EI=100.0, K=2.0), 2.0) == pytest.approx(61.68502750680847)
    # steel tube 100 x 5 mm, 3 m long, in kN and m: E = 210e6 kN/m²
    inertia = math.pi * (0.1**4 - 0.09**4) / 64
    assert second_moment("tube", d=0.1, t=0.005) == pytest.approx(inertia, rel=1e-14)
    tube = Section(E="steel", shape="tube", d=0.1, t=0.005)
    expected = math.pi**2 * 210e6 * inertia / 9.0
    assert euler_load(tube, 3.0, {"force": "kN", "length": "m"}) == pytest.approx(expected)
    # the same in N and mm
    in_n_mm = euler_load(
        Section(E="steel", shape="tube", d=100, t=5), 3000.0, {"force": "N", "length": "mm"}
    )
    assert in_n_mm == pytest.approx(expected * 1e3, rel=1e-12)
    # rectangle 50 x 200: the weak axis
    assert second_moment("rectangle", b=0.05, h=0.2) == pytest.approx(0.2 * 0.05**3 / 12)


def test_standing_three_bar_utilisation_is_force_over_euler_load():
    model = three_bar()
    r = solve(model)
    report = buckling(model, r.positions, {"*": Section(EI=2.0)})
    np.testing.assert_allclose(report.forces, -r.forces)  # the inverted form
    expected = math.pi**2 * 2.0 / r.lengths**2
    np.testing.assert_allclose(report.euler_loads, expected, rtol=1e-14)
    np.testing.assert_allclose(report.utilisation, r.forces / expected, rtol=1e-14)
    assert report.flagged == np.flatnonzero(r.forces / expected > 1).tolist()
    colours = buckling_colors(report)
    assert colours.shape == (3, 4)
    over = np.asarray(report.flagged)
    np.testing.assert_allclose(colours[over], [[0.55, 0.0, 0.65, 1.0]] * len(over))
    # the hanging form has no compression to check
    hanging = buckling(model, r.positions, {}, standing=False)
    assert np.all(np.isnan(hanging.utilisation)) and hanging.flagged == []


def test_sections_per_group():
    model = three_bar()
    r = solve(model)
    stiff = {"BC": Section(EI=1e6), "CD": Section(EI=1e-3), "AD": Section(EI=1e6)}
    report = buckling(model, r.positions, stiff)
    assert report.flagged == [1]
    d = report.to_dict()
    assert d["form"] == "standing" and len(d["compression_members"]) == 3


def test_missing_or_bad_sections_are_named():
    model = three_bar()
    r = solve(model)
    with pytest.raises(ModelError, match="spring 0 \\(group 'BC'\\) is in compression"):
        buckling(model, r.positions, {"CD": Section(EI=1.0)})
    with pytest.raises(ModelError, match="unknown material 'unobtainium'"):
        Section(E="unobtainium", shape="circle", d=1.0).bending_stiffness()
    with pytest.raises(ModelError, match="wall t = 0.6"):
        second_moment("tube", d=1.0, t=0.6)
    with pytest.raises(ModelError, match="unknown dimension 'r'"):
        parse_section("*=steel,circle,r=3")
    with pytest.raises(ModelError, match="needs force in"):
        Section(E="steel", shape="circle", d=1.0).bending_stiffness({"force": "lbf"})
    assert parse_section("ribs=E:1e7,rectangle,b=0.1,h=0.3,K=0.7")[1].K == 0.7
