"""Graph and formation (section II-A, eqs 18-19, 60-61)."""

import numpy as np
import pytest

from quadswarm.graph import (
    Formation,
    GraphError,
    adjacent_pairs,
    grid_graph,
    grid_offsets,
    paper_triangle,
    polygon_offsets,
    ring_graph,
)


def test_paper_triangle_matrices_eq60():
    f = paper_triangle()
    np.testing.assert_array_equal(f.adjacency, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(f.degree, np.diag([0, 1, 1]))
    np.testing.assert_array_equal(f.laplacian, [[0, 0, 0], [-1, 1, 0], [0, -1, 1]])
    np.testing.assert_array_equal(f.leader_matrix, np.diag([1, 0, 0]))


def test_paper_triangle_geometry_eq61():
    f = paper_triangle()
    np.testing.assert_allclose(np.linalg.norm(f.offsets_m, axis=1), np.sqrt(3))
    pairs = adjacent_pairs(f.offsets_m)
    assert pairs == [(0, 1), (0, 2), (1, 2)]
    for i, j in pairs:
        assert np.linalg.norm(f.relative_offsets_m[i, j]) == pytest.approx(3.0)


def test_sparse_rows_match_dense_adjacency():
    rng = np.random.default_rng(3)
    a = (rng.uniform(size=(8, 8)) < 0.4) * rng.uniform(0.5, 2, size=(8, 8))
    np.fill_diagonal(a, 0)
    f = Formation(a, np.ones(8), np.zeros((8, 3)))
    dense = np.zeros((8, 8))
    for i in range(8):
        for k in range(f.neighbour_ptr[i], f.neighbour_ptr[i + 1]):
            dense[i, f.neighbour_idx[k]] = f.neighbour_weight[k]
    np.testing.assert_array_equal(dense, a)
    assert f.n_edges == np.count_nonzero(a)


def test_rejects_follower_without_path_from_leader():
    # 3 listens to nobody and is not pinned
    a = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0]], float)
    with pytest.raises(GraphError, match="follower\\(s\\) 3 have no directed path"):
        Formation(a, [1, 0, 0], np.zeros((3, 3)))
    # direction matters: 1 listens to 2, but 2 does not hear the leader
    with pytest.raises(GraphError, match="2"):
        Formation(np.array([[0, 1], [0, 0]], float), [1, 0], np.zeros((2, 3)))


@pytest.mark.parametrize("a,b,d,msg", [
    (np.zeros((2, 3)), [1, 0], np.zeros((2, 3)), "square"),
    (np.zeros((2, 2)), [1], np.zeros((2, 3)), "one weight per follower"),
    (np.zeros((2, 2)), [1, 1], np.zeros((2, 2)), "one \\(x, y, z\\)"),
    (np.array([[0, -1], [1, 0]]), [1, 1], np.zeros((2, 3)), "non-negative"),
    (np.eye(2), [1, 1], np.zeros((2, 3)), "zero diagonal"),
    (np.zeros((2, 2)), [1, np.nan], np.zeros((2, 3)), "non-finite"),
    (np.array([[0, 0], [1e308, 0]]), [1, 1e308], np.zeros((2, 3)), "into follower 2 sum to inf"),
    (np.array([[0, 0], [1e-320, 0]]), [1, 0], np.zeros((2, 3)), "into follower 2 sum to 1e-320"),
])
def test_rejects_malformed_graphs(a, b, d, msg):
    with pytest.raises(GraphError, match=msg):
        Formation(a, b, d)


def test_common_shapes():
    hexagon = polygon_offsets(6, 2.0)
    assert len(adjacent_pairs(hexagon)) == 6
    ring = ring_graph(6)
    assert ring.sum(axis=1).tolist() == [2.0] * 6
    Formation(ring, np.eye(1, 6).ravel(), hexagon)  # ring + one pinned agent is valid
    grid = grid_offsets(12, 1.5, columns=4)
    assert len(adjacent_pairs(grid)) == 3 * 3 + 2 * 4  # horizontal + vertical lattice edges
    g = grid_graph(12, columns=4)
    assert np.count_nonzero(g) == 2 * 17 and np.allclose(g, g.T)
