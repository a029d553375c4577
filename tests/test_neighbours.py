"""Near point pairs and connected components without scipy, against scipy's k-d tree and csgraph."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from barcli.model.neighbours import components, point_pairs_within


def _clouds():
    rng = np.random.default_rng(7)
    yield "uniform", rng.uniform(-1.0, 3.0, (800, 3)), 0.15
    yield "clusters", np.concatenate([c + rng.normal(0, 0.01, (60, 3)) for c in rng.uniform(0, 10, (12, 3))]), 0.02
    dup = rng.uniform(0, 1, (50, 3))
    yield "duplicates", np.concatenate([dup, dup, dup[:10] + 1e-9]), 1e-6
    yield "line", np.stack([np.linspace(0, 5, 400), np.zeros(400), np.zeros(400)], axis=1), 5 / 399 * 1.5
    yield "radius zero", np.concatenate([dup, dup[:7]]), 0.0
    yield "radius larger than the cloud", rng.uniform(0, 1, (120, 3)), 5.0
    # a tiny radius in a large cloud: cells are bounded by the key's 20 bits per axis, not by r
    yield "tiny radius", np.concatenate([rng.uniform(0, 100, (300, 3)), [[50.0, 50.0, 50.0], [50.0, 50.0, 50.0 + 1e-7]]]), 2e-7
    yield "negative coordinates", rng.uniform(-30, -20, (300, 3)), 0.9
    # bars as 6-vectors (both ends), as the duplicate-bar check asks: near in the first three coordinates
    # is not enough
    ends = rng.uniform(0, 1, (200, 3))
    yield "six coordinates", np.concatenate([np.hstack([ends, ends + 0.1]), np.hstack([ends, ends + 0.1005]),
                                             np.hstack([ends, ends - 0.1])]), 0.001
    yield "two coordinates", rng.uniform(0, 1, (500, 2)), 0.03


@pytest.mark.parametrize("name,points,r", list(_clouds()), ids=[c[0] for c in _clouds()])
def test_point_pairs_are_the_k_d_tree_pairs(name, points, r) -> None:
    got = point_pairs_within(points, r)
    want = cKDTree(points).query_pairs(r, output_type="ndarray")
    want = want[np.lexsort((want[:, 1], want[:, 0]))] if len(want) else want.reshape(0, 2)
    assert got.dtype == np.int64 and got.shape[1] == 2
    assert len(want) > 0  # every cloud has close pairs
    np.testing.assert_array_equal(got, want)


def test_point_pairs_of_too_few_points_or_no_radius_are_none() -> None:
    assert point_pairs_within(np.zeros((1, 3)), 1.0).shape == (0, 2)
    assert point_pairs_within(np.zeros((0, 3)), 1.0).shape == (0, 2)
    assert point_pairs_within(np.zeros((3, 3)), float("nan")).shape == (0, 2)


@pytest.mark.parametrize("seed", range(6))
def test_components_are_scipys_numbered_by_lowest_vertex(seed) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 400))
    edges = rng.integers(0, n, (int(rng.integers(0, n)), 2))
    got = components(n, edges)
    g = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n)) if len(edges) else coo_matrix((n, n))
    # scipy's labels, numbering included (the callers' messages name components in this order)
    np.testing.assert_array_equal(got, connected_components(g, directed=False)[1])
    # vertex 0's component is 0 and labels appear in increasing order of their lowest vertex
    assert got[0] == 0 and list(dict.fromkeys(got.tolist())) == list(range(got.max() + 1))
    assert got.max() + 1 >= n - len(edges)  # m edges join at most m pairs of components


def test_components_of_a_long_chain_and_of_no_edges() -> None:
    n = 5000
    chain = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)[::-1]  # joined from the far end first
    assert set(components(n, chain).tolist()) == {0}
    np.testing.assert_array_equal(components(4, np.zeros((0, 2), dtype=int)), [0, 1, 2, 3])
