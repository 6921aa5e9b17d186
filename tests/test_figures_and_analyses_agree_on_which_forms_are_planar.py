"""One planarity test: the analyses and the figures call the same forms planar.

A form drawn in the x-z plane and then solved or read back from a file keeps
round-off across the plane; a designer's spatial form leaves it by far more.
Determinacy, graphic statics and the figures must draw the line at the same
place (:data:`~funicular.statics.determinacy.PLANE_RTOL`), or a form would be
analysed in 3D and drawn in 2D.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from funicular import Model, solve
from funicular.errors import ModelError
from funicular.plots.figures import planar_axes
from funicular.statics.determinacy import PLANE_RTOL, determinacy, plane_axes
from funicular.statics.graphic import force_diagram


def v_model(off_plane: float) -> Model:
    """A mass hung by two springs in the x-z plane, the mass moved ``off_plane`` along y."""
    return Model(
        positions=[[-1, 0, 1], [0, off_plane, 0], [1, 0, 1]],
        masses=[0, 1, 0],
        fixed=[[1, 1, 1], [0, 1, 0], [1, 1, 1]],
        springs_ends=[[0, 1], [1, 2]],
        springs_stiffness=[1e6, 1e6],
        gravity=(0, 0, -2),
    )


@given(fraction=st.floats(0.0, 0.99) | st.floats(1.01, 1e6))
def test_plane_axes_and_planar_axes_agree_either_side_of_the_tolerance(fraction):
    x = v_model(0.0).positions.copy()
    x[1, 1] = fraction * PLANE_RTOL * 2.0  # the form's size is 2 (x from -1 to 1)
    planar = fraction < 1.0
    assert plane_axes(x) == ((0, 2) if planar else (0, 1, 2))
    assert planar_axes(x) == ((0, 2) if planar else None)


def test_a_nearly_planar_form_is_planar_to_every_analysis_and_figure():
    model = v_model(1e-12)  # round-off across the plane
    x = solve(model).positions
    assert plane_axes(x) == (0, 2) and planar_axes(x) == (0, 2)
    assert determinacy(model, x).axes == (0, 2)
    assert sorted(force_diagram(model, x).member_labels) == ["AC", "BC"]


def test_a_form_off_its_plane_by_more_than_the_tolerance_is_spatial_to_all():
    model = v_model(1e-6)
    x = model.positions
    assert plane_axes(x) == (0, 1, 2) and planar_axes(x) is None
    assert determinacy(model, x).axes == (0, 1, 2)
    with pytest.raises(ModelError, match="a force diagram needs a planar network"):
        force_diagram(model, x)


def test_a_straight_line_lies_in_the_x_z_plane_for_both():
    x = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    assert plane_axes(x) == (0, 2) and planar_axes(x) == (0, 2)
