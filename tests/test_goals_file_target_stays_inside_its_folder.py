"""A goals file's target file must lie inside the goals file's folder once links are
resolved: a relative name through a symlinked folder that leads elsewhere is refused."""

import json

import numpy as np
import pytest

from funicular.cli import main
from funicular.design import read_goals
from funicular.errors import ModelError
from funicular.examples import grid


def goals_document(target):
    return {"format": "funicular-goals", "version": 1,
            "parameters": [{"kind": "rest_length", "springs": "all"}],
            "goals": [{"kind": "position", "particles": [5, 6], "axes": "z",
                       "target": target}]}  # fmt: skip


@pytest.fixture
def folders(tmp_path):
    here, elsewhere = tmp_path / "goals", tmp_path / "elsewhere"
    here.mkdir()
    elsewhere.mkdir()
    (elsewhere / "out.json").write_text(json.dumps([-1.0, -2.0]))
    (here / "sub").symlink_to(elsewhere, target_is_directory=True)
    return here


def test_a_link_out_of_the_folder_is_refused(folders):
    path = folders / "goals.json"
    path.write_text(json.dumps(goals_document("sub/out.json")))
    message = (
        f"{path}: goal 1 (position): target file 'sub/out.json' leads outside the goals "
        "file's folder (through a link); it must lie inside it"
    )
    with pytest.raises(ModelError) as caught:
        read_goals(path, grid(4, inset=0))
    assert str(caught.value) == message


def test_the_command_refuses_it_with_exit_2_and_writes_nothing(folders, capsys):
    path = folders / "goals.json"
    path.write_text(json.dumps(goals_document("sub/out.json")))
    out = folders / "result.json"
    code = main(["optimize", "grid-25", "--goals", str(path), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert "target file 'sub/out.json' leads outside the goals file's folder" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_link_that_stays_inside_is_read(folders):
    (folders / "inner").mkdir()
    (folders / "inner" / "heights.json").write_text(json.dumps([-3.0, -4.0]))
    (folders / "alias").symlink_to(folders / "inner", target_is_directory=True)
    path = folders / "goals.json"
    path.write_text(json.dumps(goals_document("alias/heights.json")))
    design = read_goals(path, grid(4, inset=0))
    assert np.array_equal(design.goals[0].target, [[-3.0], [-4.0]])
