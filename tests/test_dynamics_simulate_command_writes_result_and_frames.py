"""`funicular simulate`: JSON summary, the result file of the final state, frames and a GIF."""

import json

import numpy as np
import pytest

from funicular import solve
from funicular.cli import main
from funicular.examples import chain
from funicular.io.model_file import write_model
from funicular.io.result import read_result
from funicular.plots.animation import read_frames


def test_simulate_settles_and_writes_the_result_like_solve(tmp_path, capsys):
    write_model(tmp_path / "m.json", chain(8))
    code = main(
        [
            "simulate",
            str(tmp_path / "m.json"),
            "--drag",
            "3",
            "--damping",
            "2",
            "--until-still",
            "1e-7",
            "--until-residual",
            "1e-9",
            "-o",
            str(tmp_path / "r.json"),
            "--json",
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    summary = json.loads(out)
    assert set(summary) >= {"stop_reason", "time", "steps", "max_speed", "relative_residual"}
    assert summary["stop_reason"].startswith("settled: max speed")
    assert summary["max_speed"] <= 1e-7 and summary["relative_residual"] <= 1e-9
    model, positions, doc = read_result(tmp_path / "r.json")
    assert doc["converged"] is True and doc["iterations"] == summary["steps"]
    assert doc["dynamics"]["integrator"] == "implicit"
    assert np.all(model.springs_damping == 2.0)
    assert np.abs(positions - solve(chain(8)).positions).max() < 1e-6
    assert len(doc["springs"]) == 8 and {s["state"] for s in doc["springs"]} == {"tension"}


def test_a_model_that_never_settles_exits_1(tmp_path, capsys):
    model = chain(3).with_particle([1.0, 1.0, 0.0])
    write_model(tmp_path / "loose.json", model)
    code = main(["simulate", str(tmp_path / "loose.json"), "--max-time", "0.5"])
    out, _ = capsys.readouterr()
    assert code == 1
    start, report = out.split("\n", 1)  # what runs first, then how it ended
    assert start == "simulating chain of 3 springs: 5 particles, 3 springs [implicit, dt 0.03333 s]"
    assert report.startswith(
        "NOT settled: time limit of 0.5 s reached after 15 steps; never settled"
    )
    assert "free-falling (no support holds them): particles 4" in out


def test_record_and_gif_of_a_short_run(tmp_path, capsys):
    code = main(
        [
            "simulate",
            "chain-40",
            "--integrator",
            "rk4",
            "--max-time",
            "0.2",
            "--record",
            str(tmp_path / "f.npz"),
            "--record-every",
            "2",
            "--gif",
            str(tmp_path / "a.gif"),
        ]
    )
    out, _ = capsys.readouterr()
    assert code == 1  # not settled after 0.2 s
    frames, extra = read_frames(tmp_path / "f.npz")
    assert frames.positions.shape == (4, 42, 3)
    assert np.allclose(frames.times, [0, 2 / 30, 4 / 30, 0.2])
    assert extra["springs_ends"].shape == (41, 2) and extra["name"] == "chain-40"
    assert (tmp_path / "a.gif").read_bytes()[:6] == b"GIF89a"
    assert f"wrote {tmp_path / 'a.gif'}" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--dt", "0"], "--dt must be a finite number > 0, got 0.0"),
        (["--until-still", "-1"], "--until-still must be a finite number > 0, got -1.0"),
        (["--drag", "nan"], "--drag must be a finite number >= 0, got nan"),
        (["--record", "x.json"], "--record must end in .npz, got 'x.json'"),
        (["--gif", "x.png"], "--gif must end in .gif, got 'x.png'"),
        (["--max-steps", "0"], "--max-steps must be a whole number >= 1, got 0"),
    ],
)
def test_bad_options_exit_2_and_write_nothing(tmp_path, capsys, args, message):
    code = main(["simulate", "chain-40", "-o", str(tmp_path / "r.json"), *args])
    _, err = capsys.readouterr()
    assert code == 2
    assert err.strip() == f"funicular: error: {message}"
    assert list(tmp_path.iterdir()) == []
