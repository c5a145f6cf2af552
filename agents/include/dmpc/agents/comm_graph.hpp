#pragma once
// Metrics of an undirected communication graph on nodes 0..n-1 that stay cheap at
// thousands of nodes: connected components by union-find (O(E alpha(n))) and the
// algebraic connectivity lambda_2 of the Laplacian L = D - A by Lanczos on the sparse
// matrix (O(k E + k^2 n) for k Lanczos steps, k <= n - 1), instead of a dense n x n
// eigendecomposition (O(n^3)) per cycle.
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
// Otherwise Lanczos with full reorthogonalization in the complement of the constant
// vector (the kernel of L), from a fixed start vector, stopped when the Ritz residual is
// <= rel_tol * ||L||_inf (so |lambda2 - an eigenvalue| <= that) or the Krylov space is
// exhausted (then exact up to rounding).
AlgebraicConnectivity algebraic_connectivity(int n, std::span<const GraphEdge> edges, double rel_tol = 1e-10);

}  // namespace dmpc::agents
