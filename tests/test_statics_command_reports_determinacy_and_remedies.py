"""`funicular statics`, `remedy`, `length-true`, `buckling`, and `solve --tension-only`."""

import json

from funicular.cli import main
from funicular.examples import build
from funicular.io.result import read_result


def test_statics_json_of_the_three_bar_and_the_chains(capsys):
    assert main(["statics", "three-bar", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (doc["self_stress_states"], doc["mechanisms"], doc["determinate"]) == (1, 0, False)
    labels = [m["label"] for m in doc["force_diagram"]["members"]]
    assert labels == ["BC", "CD", "AD"]
    assert main(["statics", "chains", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["self_stress_states"] == 0 and doc["determinate"] is True
    assert doc["mechanisms"] == -doc["counting_rule"]
    assert doc["mesh_pattern"]["flagged"] == []
    assert doc["force_diagram"]["closure"] < 1e-6


def test_statics_plot_with_a_lengthened_member(tmp_path, capsys):
    out = tmp_path / "fig4.png"
    assert main(["statics", "three-bar", "--plot", str(out), "--lengthen", "CD=0.002"]) == 0
    text = capsys.readouterr().out
    assert "lengthened:" in text and out.read_bytes().startswith(b"\x89PNG")
    cd = [line for line in text.splitlines() if line.strip().startswith("CD")]
    assert float(cd[0].split()[1]) > 0 > float(cd[1].split()[1])


def test_statics_of_a_spatial_net_has_no_force_diagram(capsys):
    assert main(["statics", "gridshell", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["dimension"] == 3 and doc["force_diagram"] is None
    assert "spatial" in doc["force_diagram_note"]
    assert main(["statics", "gridshell", "--plot", "x.png"]) == 2
    assert "no force diagram" in capsys.readouterr().err


def test_solve_reports_determinacy_and_tension_only_slack(capsys):
    assert main(["solve", "gridshell", "--tension-only"]) == 0
    out = capsys.readouterr().out
    assert "as drawn, network: indeterminate (spatial;" in out
    assert "warning:" in out and "inextensional mechanism" in out
    slack = [line for line in out.splitlines() if line.startswith("tension-only:")]
    assert slack and "slack" in slack[0]


def test_remedy_length_true_and_buckling_commands(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["remedy", "gridshell", "--subdivide", "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["after"]["compression"] == 0 and doc["rounds"] == len(doc["subdivided"])
    model, positions, _ = read_result(out)
    assert model.n_particles == build("gridshell").n_particles + doc["rounds"]
    assert main(["length-true", "catenary-7", "--lengths", "rest", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["converged"] and doc["length_error"] <= 1e-9
    assert main(["buckling", "three-bar", "--section", "*=EI:2"]) == 1  # members buckle
    text = capsys.readouterr().out
    assert "BUCKLES" in text and "3 compression member(s) in the standing form" in text
    assert main(["buckling", "three-bar", "--section", "*=EI:1e4", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["flagged"] == []
    assert main(["buckling", "three-bar", "--section", "*=steel"]) == 2
    assert "needs EI, or E and a shape" in capsys.readouterr().err


def test_statics_of_a_result_file_analyses_its_positions(tmp_path, capsys):
    out = tmp_path / "tb.json"
    assert main(["solve", "three-bar", "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["statics", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["self_stress_states"] == 1 and doc["force_diagram"]["closure"] < 1e-6
    assert main(["statics", str(out), "--lengthen", "EF=1"]) == 2
    assert "no spring, single-spring group or Bow's name 'EF'" in capsys.readouterr().err
