"""The gallery draws the forms in parameter order and frames the best; the plot stars it."""

import numpy as np
import pytest
from matplotlib.image import imread

from funicular.cli import main
from funicular.errors import ModelError
from funicular.examples import chain
from funicular.io.model_file import write_model
from funicular.plots.sweep import gallery, gallery_rows, metrics_plot
from funicular.sweep import best_variant, plan_sweep, run_sweep


@pytest.fixture(scope="module")
def sweep_folder(tmp_path_factory):
    plan = plan_sweep(
        "grid-25",
        ["rest_length_scale=1.0:1.2:3", "stiffness_scale=0,1"],  # scale 0: a failed variant
        fixed={"n": 6, "inset": 1},
    )
    directory = tmp_path_factory.mktemp("figs") / "s"
    run_sweep(plan, directory, fmt="csv")
    return directory


def test_gallery_and_metric_plot_are_written_as_pictures(sweep_folder):
    g = gallery(sweep_folder, sweep_folder / "gallery.png")
    m = metrics_plot(sweep_folder, sweep_folder / "metrics.png", metrics=["load_path", "sag"])
    for path in (g, m):
        image = imread(path)
        assert image.ndim == 3 and min(image.shape[:2]) > 200
        assert np.ptp(image[..., :3]) > 0.5  # something is drawn, not a blank canvas


def test_gallery_keeps_the_best_variant_when_it_thins_out_panels():
    rows = [{"variant": k, "converged": True, "load_path": float((k - 13) ** 2)} for k in range(40)]
    best = best_variant(rows)
    picked = gallery_rows(rows, 6, best)
    assert len(picked) == 6 and best in picked
    assert picked[0]["variant"] == 0 and picked[-1]["variant"] == 39
    assert gallery_rows(rows[:5], 6, best) == rows[:5]


def test_best_variant_is_the_least_metric_among_converged_rows():
    rows = [
        {"variant": 0, "converged": True, "load_path": 5.0},
        {"variant": 1, "converged": False, "load_path": 1.0},
        {"variant": 2, "converged": True, "load_path": float("nan")},
        {"variant": 3, "converged": True, "load_path": 4.0},
        {"variant": 4, "converged": True, "load_path": 4.0},
    ]
    assert best_variant(rows)["variant"] == 3
    assert best_variant(rows[1:3]) is None


def test_figures_refuse_a_folder_that_is_not_a_sweep(tmp_path):
    with pytest.raises(ModelError, match="is not a sweep folder"):
        gallery(tmp_path, tmp_path / "g.png")
    with pytest.raises(ModelError, match="'iterations_total' is not a numeric metric"):
        metrics_plot(tmp_path, tmp_path / "m.png", metrics=["iterations_total"])


def test_command_draws_both_figures(tmp_path, capsys):
    model = tmp_path / "chain.json"
    write_model(model, chain(6, rest_length=2.0))
    out = tmp_path / "s"
    code = main(
        [
            "sweep",
            str(model),
            "--vary",
            "load.3=0:20:3",
            "-o",
            str(out),
            "--figures",
            "--format",
            "csv",
            "--plot",
            "max_tension",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert f"wrote {out / 'gallery.png'}" in text and f"wrote {out / 'metrics.png'}" in text
    assert "best load_path" in text and "at variant 0 (load.3=0.0)" in text
