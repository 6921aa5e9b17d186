"""The statics and plots modules moved into packages; their old names still import them.

For one release ``funicular.figures``, ``funicular.determinacy`` and the rest
give every name of the moved module: the same objects, not copies.
"""

import importlib

import pytest

MOVED = {
    "funicular.determinacy": "funicular.statics.determinacy",
    "funicular.statics2d": "funicular.statics.graphic",
    "funicular.remedies": "funicular.statics.remedies",
    "funicular.lengthtrue": "funicular.statics.lengthtrue",
    "funicular.buckling": "funicular.statics.buckling",
    "funicular.figures": "funicular.plots.figures",
    "funicular.figures_sweep": "funicular.plots.sweep",
    "funicular.animation": "funicular.plots.animation",
}


@pytest.mark.parametrize("old, new", sorted(MOVED.items()))
def test_the_old_name_gives_the_new_modules_objects(old, new):
    moved, kept = importlib.import_module(new), importlib.import_module(old)
    names = [n for n in vars(moved) if not n.startswith("__")]
    assert names and set(kept.__all__) == set(moved.__all__)
    for name in names:
        assert getattr(kept, name) is getattr(moved, name), name
    with pytest.raises(AttributeError):
        kept.no_such_name  # noqa: B018


def test_names_that_moved_on_again_are_still_found_at_the_old_place():
    from funicular.determinacy import plot_states
    from funicular.figures import catenary_comparison, catenary_study
    from funicular.plots import statics
    from funicular.statics import catenary
    from funicular.statics2d import force_polygon_figure, plot_statics

    assert plot_states is statics.plot_states
    assert (plot_statics, force_polygon_figure) == (
        statics.plot_statics,
        statics.force_polygon_figure,
    )
    assert (catenary_comparison, catenary_study) == (
        catenary.catenary_comparison,
        catenary.catenary_study,
    )
    with pytest.raises(ImportError, match="cannot import name 'no_such_view'"):
        from funicular.statics2d import no_such_view  # noqa: F401
