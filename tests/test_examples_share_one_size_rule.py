"""Every example builder obeys one size rule, with one message.

A model of more than :data:`funicular.examples.MAX_PARTICLES` particles or
:data:`funicular.examples.MAX_SPRINGS` springs is refused before it is built,
whichever builder and size parameter makes it: the rule sees exactly the counts
the model would have.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_process import funicular
from funicular.errors import ModelError
from funicular.examples import MAX_PARTICLES, MAX_SPRINGS, _common, build

_TOO_LARGE = (
    "funicular: error: the example would have 1,002,001 particles and 2,002,000 springs; "
    "examples are bounded to 1,000,000 particles and 4,000,000 springs\n"
)


@pytest.mark.parametrize("name", ["cable-net", "grid-25", "compression-grid"])
def test_n_1001_is_refused_the_same_way_by_every_grid(tmp_path, name):
    assert funicular(["example", name, "--n", "1001", "-o", "m.json"], tmp_path) == (
        2,
        _TOO_LARGE,
    )
    assert list(tmp_path.iterdir()) == []


# (example, size parameters and the values to draw them from)
_SIZES = [
    ("chain-40", {"n": st.integers(1, 40)}),
    ("catenary-7", {"masses": st.integers(1, 40)}),
    ("chains", {"segments": st.integers(1, 12)}),
    ("cone-dome", {"rings": st.integers(2, 6), "radials": st.integers(3, 12)}),
    ("grid-25", {"n": st.integers(9, 14)}),
    ("gridshell", {"n": st.integers(16, 20)}),
    (
        "cathedral",
        {
            "bays": st.integers(1, 4),
            "segments": st.sampled_from([2, 4, 6, 10]),
            "longitudinal": st.booleans(),
            "towers": st.booleans(),
        },
    ),
    ("cable-net", {"n": st.integers(3, 12)}),
    ("compression-grid", {"n": st.integers(3, 12)}),
    ("three-bar", {}),
]


@st.composite
def _example(draw):
    name, sizes = draw(st.sampled_from(_SIZES))
    return name, {key: draw(values) for key, values in sizes.items()}


@settings(max_examples=60, deadline=None)
@given(example=_example(), over=st.sampled_from(["particles", "springs"]))
def test_the_rule_sees_exactly_the_counts_of_the_model(example, over):
    name, params = example
    model = build(name, **params)
    limits = {"MAX_PARTICLES": model.n_particles, "MAX_SPRINGS": model.n_springs}
    with pytest.MonkeyPatch.context() as patch:
        for key, value in limits.items():
            patch.setattr(_common, key, value)
        assert build(name, **params).n_particles == model.n_particles  # at the limit: built
        key = "MAX_PARTICLES" if over == "particles" else "MAX_SPRINGS"
        patch.setattr(_common, key, limits[key] - 1)
        with pytest.raises(ModelError) as caught:
            build(name, **params)
    bounds = {**limits, key: limits[key] - 1}
    assert str(caught.value) == (
        f"the example would have {model.n_particles:,} particles and {model.n_springs:,} "
        f"springs; examples are bounded to {bounds['MAX_PARTICLES']:,} particles and "
        f"{bounds['MAX_SPRINGS']:,} springs"
    )


@pytest.mark.parametrize(
    ("name", "params"),
    [
        ("chain-40", {"n": 10**9}),
        ("chains", {"segments": 10**9}),
        ("cone-dome", {"rings": 2, "radials": 10**9}),
        ("cathedral", {"bays": 10**9}),
        ("gridshell", {"n": 10**5}),
    ],
)
def test_a_slip_of_any_size_parameter_is_refused_before_anything_is_built(name, params):
    with pytest.raises(ModelError, match="^the example would have .* particles and .* springs; "):
        build(name, **params)


def test_the_bounds_are_the_sweeps():
    from funicular import sweep

    assert (MAX_PARTICLES, MAX_SPRINGS) == (sweep.MAX_PARTICLES, sweep.MAX_SPRINGS)
