#pragma once
// Metrics of an undirected communication graph on nodes 0..n-1 that stay cheap at
// thousands of nodes: connected components by union-find (O(E alpha(n))) and the
// algebraic connectivity lambda_2 of the Laplacian L = D - A by shift-invert Lanczos on
// the sparse matrix (a sparse LDL' factorization, then k steps of O(nnz(factor) + k n);
// k is about 10 on the swarm graphs), instead of a dense n x n eigendecomposition
// (O(n^3)) per cycle: 0.5 ms instead of 180 ms at 1000 nodes (bench_swarm BM_Lambda2).
//
// Edges are unordered; duplicates and self-loops are ignored. Results depend only on the
// edge set, never on the order edges are given in.
#include <span>
#include <utility>
#include <vector>

namespace dmpc::agents {

using GraphEdge = std::pair<int, int>;

// Component label per node: the smallest node of its component.
std::vector<int> component_labels(int n, std::span<const GraphEdge> edges);
int component_count(int n, std::span<const GraphEdge> edges);

struct AlgebraicConnectivity {
  double lambda2 = 0;   // >= 0; exactly 0 for a disconnected graph or n < 2
  double residual = 0;  // ||L v - lambda2 v|| for the unit Ritz vector v (0 when exact)
  int steps = 0;        // Lanczos steps taken (0 when not needed)
};

// lambda_2 of the Laplacian. A disconnected graph gives exactly 0 (no eigensolve).
// Otherwise Lanczos with full reorthogonalization on (L + sigma I)^-1, sigma = 1e-6
// ||L||_inf, in the complement of the constant vector (the kernel of L), from a fixed
// start vector; stopped when the Ritz vector v's residual on L itself, ||L v - (v'Lv) v||,
// is <= rel_tol * ||L||_inf (so lambda2 = v'Lv is that close to an eigenvalue of L, and
// >= the true lambda_2 since v _|_ 1), or when the Krylov space is exhausted. As with
// every Krylov method, the eigenvalue found is lambda_2 unless the start vector is
// orthogonal to its eigenspace (a pseudo-random start makes that a measure-zero event).
AlgebraicConnectivity algebraic_connectivity(int n, std::span<const GraphEdge> edges, double rel_tol = 1e-10);

}  // namespace dmpc::agents
