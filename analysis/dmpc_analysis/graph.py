"""Metrics of an undirected communication graph on robots 0..n-1, given as an edge list,
with numpy only and in time about linear in the edges (docs/EVENTLOG.md, "Log levels"):

- ``components``: the connected components, by union-find;
- ``algebraic_connectivity``: lambda_2 of the graph Laplacian L (0 for a disconnected
  graph), by Lanczos iteration on L restricted to the vectors orthogonal to the constant
  vector (L's null vector, deflated), with matrix-vector products on the edge list and full
  reorthogonalization. It stops once the smallest Ritz pair's residual ||L v - theta v||
  is at most ``tol``; theta is then within ``tol`` of an eigenvalue, and since the smallest
  Ritz value is never below lambda_2 (interlacing), of lambda_2 itself, unless the start
  vector missed lambda_2's eigenvectors (a random component in every start rules that out
  in practice). A warm start (the previous graph's Fiedler vector) converges in a few
  steps when the graph changed little.

The dense eigendecomposition that this replaces costs O(n^3) per graph: about 0.3 s of CPU
at 1000 robots, per MPC cycle.
"""
import numpy as np


def components(n, edges):
    """Component label per robot (the smallest robot of its component), and the count."""
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in edges:
        a, b = find(i), find(j)
        if a != b:
            parent[max(a, b)] = min(a, b)
    labels = np.array([find(i) for i in range(n)], dtype=np.int64)
    return labels, len(set(labels.tolist()))


def laplacian_matvec(n, edges):
    """x -> L x for the graph's Laplacian, from its edge list (each undirected edge once)."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    i, j = e[:, 0], e[:, 1]
    deg = (np.bincount(i, minlength=n) + np.bincount(j, minlength=n)).astype(float)

    def mv(x):
        return deg * x - np.bincount(i, weights=x[j], minlength=n) - np.bincount(j, weights=x[i], minlength=n)
    return mv, deg


def _lanczos_smallest(mv, n, v0, tol, steps):
    """The smallest eigenvalue of L on the complement of the constant vector, its Ritz
    vector, and whether it converged within `steps`: Lanczos with full reorthogonalization
    (against the basis and the constant vector), at most n - 1 steps (the exact answer). The
    tridiagonal matrix's eigenproblem is solved at steps growing by a quarter, so that its
    cost stays about that of the last."""
    m_max = min(n - 1, steps)
    q = v0 - v0.mean()
    q /= np.linalg.norm(q)
    basis = np.zeros((m_max, n))
    alpha, beta = [], []
    theta, s = 0.0, np.ones(1)
    check = min(m_max, 16)
    for k in range(m_max):
        basis[k] = q
        w = mv(q)
        alpha.append(float(q @ w))
        for _ in range(2):  # twice is enough (Kahan, Parlett)
            w -= basis[:k + 1].T @ (basis[:k + 1] @ w)
            w -= w.mean()
        b = float(np.linalg.norm(w))
        if k + 1 >= check or b < 1e-14:
            t = np.diag(alpha) + np.diag(beta, 1) + np.diag(beta, -1)
            ev, vec = np.linalg.eigh(t)
            theta, s = float(ev[0]), vec[:, 0]
            if b * abs(s[-1]) <= tol or b < 1e-14:
                return theta, basis[:len(s)].T @ s, True
            check = min(m_max, k + 1 + max(8, (k + 1) // 4))
        beta.append(b)
        q = w / b
    return theta, basis[:len(s)].T @ s, m_max == n - 1


# Lanczos converges in a few dozen steps on well-connected graphs, but needs about n steps
# on long thin ones (a ring of n robots: lambda_2 ~ 1/n^2 and lambda_4 ~ 4 lambda_2). Up to
# DENSE_MAX robots such a graph goes to the dense eigensolver after LANCZOS_STEPS steps.
DENSE_MAX = 2000
LANCZOS_STEPS = 160


def dense_lambda2(n, edges):
    """lambda_2 by the dense eigendecomposition (O(n^3)): the reference."""
    lap = np.zeros((n, n))
    for i, j in edges:
        lap[i, j] = lap[j, i] = -1
    lap[np.diag_indices(n)] = -lap.sum(1)
    return max(0.0, float(np.linalg.eigvalsh(lap)[1])) if n > 1 else 0.0


def algebraic_connectivity(n, edges, tol=1e-10, start=None, seed=0):
    """(lambda_2 of the Laplacian, its Fiedler vector or None). lambda_2 is 0 for n < 2 or
    a disconnected graph; otherwise within `tol` of the exact value (module docstring).
    `start`: a start vector (e.g. the previous graph's Fiedler vector)."""
    if n < 2:
        return 0.0, None
    _, count = components(n, edges)
    if count > 1:
        return 0.0, None
    mv, _ = laplacian_matvec(n, edges)
    rng = np.random.default_rng(seed)
    v0 = rng.standard_normal(n)
    if start is not None and np.linalg.norm(start - np.mean(start)) > 0:
        s = start - np.mean(start)
        v0 = s / np.linalg.norm(s) + 1e-3 * v0 / np.linalg.norm(v0)
    lam, vec, converged = _lanczos_smallest(mv, n, v0, tol, LANCZOS_STEPS if n <= DENSE_MAX else n)
    if not converged:
        return dense_lambda2(n, edges), None
    return max(0.0, lam), vec
