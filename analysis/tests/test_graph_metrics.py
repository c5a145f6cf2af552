"""The communication-graph metrics (dmpc_analysis.graph): components by union-find and
lambda_2 by sparse Lanczos against the dense eigendecomposition, on random graphs."""
import os
import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import graph  # noqa: E402

TOL = 1e-9  # |lambda_2 - dense| on these graphs (the Lanczos residual bound is 1e-10)


def erdos_renyi(rng, n, p):
    a = np.triu(rng.random((n, n)) < p, 1)
    return [(int(i), int(j)) for i, j in zip(*np.nonzero(a))]


def geometric(rng, n, side, r):
    p = rng.random((n, 2)) * side
    d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
    return [(int(i), int(j)) for i, j in zip(*np.nonzero(np.triu(d < r, 1)))]


def ring(n, k=2):
    return sorted({(min(i, (i + m) % n), max(i, (i + m) % n)) for i in range(n) for m in range(1, k + 1)})


def bfs_components(n, edges):
    adj = [[] for _ in range(n)]
    for i, j in edges:
        adj[i].append(j)
        adj[j].append(i)
    seen, count = [False] * n, 0
    for s in range(n):
        if seen[s]:
            continue
        count += 1
        stack = [s]
        seen[s] = True
        while stack:
            for v in adj[stack.pop()]:
                if not seen[v]:
                    seen[v] = True
                    stack.append(v)
    return count


CASES = [(n, p, seed) for seed in range(4) for n, p in [(2, 1.0), (7, 0.5), (30, 0.15), (120, 0.05), (250, 0.02)]]


@pytest.mark.parametrize("n,p,seed", CASES)
def test_lambda2_equals_the_dense_result_on_random_graphs(n, p, seed):
    edges = erdos_renyi(np.random.default_rng(seed), n, p)
    lam, _ = graph.algebraic_connectivity(n, edges)
    assert abs(lam - graph.dense_lambda2(n, edges)) <= TOL


@pytest.mark.parametrize("seed", range(3))
def test_lambda2_equals_the_dense_result_on_random_geometric_graphs(seed):
    edges = geometric(np.random.default_rng(seed), 400, 10.0, 1.4)
    lam, vec = graph.algebraic_connectivity(400, edges)
    assert vec is not None, "connected, and Lanczos converged (no dense fallback)"
    assert abs(lam - graph.dense_lambda2(400, edges)) <= TOL


def test_components_equal_a_breadth_first_search_and_lambda2_is_zero_exactly_when_disconnected():
    rng = np.random.default_rng(7)
    for n, p in [(1, 0.0), (10, 0.05), (60, 0.03), (200, 0.01), (200, 0.04)]:
        edges = erdos_renyi(rng, n, p)
        labels, count = graph.components(n, edges)
        assert count == bfs_components(n, edges)
        for i, j in edges:
            assert labels[i] == labels[j]
        lam, _ = graph.algebraic_connectivity(n, edges)
        assert (lam > 0) == (count == 1 and n > 1)


def test_lanczos_alone_reaches_the_dense_result_on_a_ring_where_it_needs_every_step(monkeypatch):
    monkeypatch.setattr(graph, "DENSE_MAX", 0)  # no dense fallback: Lanczos to n - 1 steps
    edges = ring(150)
    lam, vec = graph.algebraic_connectivity(150, edges)
    assert vec is not None
    assert abs(lam - graph.dense_lambda2(150, edges)) <= TOL


def test_a_warm_start_from_the_previous_graph_gives_the_same_lambda2():
    rng = np.random.default_rng(3)
    edges = geometric(rng, 300, 8.0, 1.3)
    _, vec = graph.algebraic_connectivity(300, edges)
    changed = [e for e in edges if rng.random() > 0.02]
    lam, _ = graph.algebraic_connectivity(300, changed, start=vec)
    assert abs(lam - graph.dense_lambda2(300, changed)) <= TOL
