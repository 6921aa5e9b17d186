"""The solver's own connected parts equal SciPy's connected components, numbering included."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components

from funicular.solvers.static import connected_parts


@st.composite
def graphs(draw):
    n = draw(st.integers(1, 60))
    m = draw(st.integers(0, 90))
    ends = draw(
        st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), min_size=m, max_size=m)
    )
    return n, np.array(ends, dtype=np.int64).reshape(-1, 2)


@settings(max_examples=300, deadline=None)
@given(graphs())
def test_parts_and_their_numbering_equal_scipys(graph):
    n, ends = graph
    adjacency = sp.coo_matrix((np.ones(len(ends)), (ends[:, 0], ends[:, 1])), shape=(n, n))
    expected_count, expected = connected_components(adjacency, directed=False)
    count, labels = connected_parts(n, ends)
    assert count == expected_count
    np.testing.assert_array_equal(labels, expected)


def test_a_long_shuffled_chain_is_one_part():
    n = 20000
    order = np.random.default_rng(3).permutation(n)
    ends = np.column_stack([order[:-1], order[1:]])
    count, labels = connected_parts(n, ends)
    assert count == 1 and not labels.any()
