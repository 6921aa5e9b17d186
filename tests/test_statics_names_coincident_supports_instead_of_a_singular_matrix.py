"""Coincident supports: the statics command names them; its drawings never say "Singular matrix".

Two supports at one point leave a planar network with no form diagram (its members
meet at a point that is no particle), and its equilibrium hangs straight down, a form
of no width that matplotlib cannot frame by itself. ``--plot`` is refused naming the
two particles and where they are (exit 2, nothing written); ``--states`` draws.
"""

from __future__ import annotations

import numpy as np
import pytest

from funicular.cli import main
from funicular.errors import ModelError
from funicular.examples import build
from funicular.io.model_file import write_model
from funicular.statics.graphic import force_diagram

COINCIDE = (
    "particles 0 and 8 (both supports) coincide at x = 0, z = 0: a form diagram needs every "
    "particle at a point of its own"
)


def coincident_supports(tmp_path) -> str:
    """catenary-7 with its right support moved onto its left one (particles 0 and 8)."""
    model = build("catenary-7")
    supports = np.flatnonzero(model.fixed.all(axis=1))
    assert supports.tolist() == [0, 8]
    positions = model.positions.copy()
    positions[8] = positions[0]
    path = tmp_path / "coincident.json"
    write_model(path, model.replace(positions=positions))
    return str(path)


@pytest.mark.parametrize("drawn", [[], ["--drawn"]])
def test_plot_names_the_coincident_supports_and_writes_nothing(tmp_path, capsys, drawn):
    target = coincident_supports(tmp_path)
    out = tmp_path / "p.png"
    assert main(["statics", target, "--plot", str(out), *drawn]) == 2
    captured = capsys.readouterr()
    assert captured.err == f"funicular: error: --plot: no force diagram: {COINCIDE}\n"
    assert not out.exists()


def test_the_report_says_why_there_is_no_force_diagram(tmp_path, capsys):
    assert main(["statics", coincident_supports(tmp_path)]) == 0
    assert f"no force diagram: {COINCIDE}\n" in capsys.readouterr().out


def test_force_diagram_refuses_two_particles_at_one_point():
    model = build("catenary-7")
    positions = model.positions.copy()
    positions[8] = positions[0]
    model = model.replace(positions=positions)
    with pytest.raises(ModelError) as refused:
        force_diagram(model)
    assert str(refused.value) == COINCIDE


def test_states_of_a_form_with_no_width_are_drawn(tmp_path, capsys):
    target = coincident_supports(tmp_path)  # its equilibrium hangs straight down: no width
    out = tmp_path / "s.png"
    assert main(["statics", target, "--states", str(out)]) == 0
    captured = capsys.readouterr()
    assert "Singular matrix" not in captured.err and captured.err == ""
    assert out.read_bytes().startswith(b"\x89PNG")
