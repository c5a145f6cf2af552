#include "dmpc/agents/comm_graph.hpp"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>

namespace dmpc::agents {
namespace {

void check(int n, std::span<const GraphEdge> edges) {
  if (n < 0) throw std::invalid_argument("graph: negative node count");
  for (const auto& [a, b] : edges)
    if (a < 0 || b < 0 || a >= n || b >= n)
      throw std::invalid_argument("graph: edge (" + std::to_string(a) + ", " + std::to_string(b) +
                                  ") outside nodes 0.." + std::to_string(n - 1));
}

int find_root(std::vector<int>& parent, int x) {
  while (parent[static_cast<std::size_t>(x)] != x) {
    auto& px = parent[static_cast<std::size_t>(x)];
    px = parent[static_cast<std::size_t>(px)];  // path halving
    x = px;
  }
  return x;
}

// The edge set: i < j, sorted, unique, no self-loops.
std::vector<GraphEdge> edge_set(std::span<const GraphEdge> edges) {
  std::vector<GraphEdge> e;
  e.reserve(edges.size());
  for (const auto& [a, b] : edges)
    if (a != b) e.emplace_back(std::min(a, b), std::max(a, b));
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

// A fixed start vector (splitmix64 of the index): no dependence on any RNG state.
double start_entry(std::uint64_t i) {
  std::uint64_t z = i + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1p-53 * 2.0 - 1.0;
}

}  // namespace

std::vector<int> component_labels(int n, std::span<const GraphEdge> edges) {
  check(n, edges);
  std::vector<int> parent(static_cast<std::size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  for (const auto& [a, b] : edges) {
    const int ra = find_root(parent, a), rb = find_root(parent, b);
    // The smaller root wins, so a root is always its component's smallest node.
    if (ra != rb) parent[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
  }
  std::vector<int> label(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) label[static_cast<std::size_t>(i)] = find_root(parent, i);
  return label;
}

int component_count(int n, std::span<const GraphEdge> edges) {
  const auto label = component_labels(n, edges);
  int c = 0;
  for (int i = 0; i < n; ++i) c += label[static_cast<std::size_t>(i)] == i;
  return c;
}

namespace {

// Lanczos with full reorthogonalization in 1-perp (the complement of L's kernel) on the
// symmetric operator `op`, which maps 1-perp to itself. At geometric intervals the Ritz
// vector v of the extreme Ritz value (largest when `largest`, else smallest) is formed and
// judged on L itself: lambda = v'Lv (v unit, v _|_ 1, so lambda >= lambda_2) and the
// residual ||L v - lambda v||, which bounds the distance from lambda to an eigenvalue of L
// whatever `op` is and however accurately it was applied.
template <class Op>
AlgebraicConnectivity lanczos(const Eigen::SparseMatrix<double>& L, Op op, bool largest, double tol) {
  AlgebraicConnectivity out;
  const Eigen::Index N = L.rows(), kmax = N - 1;  // dimension of 1-perp
  Eigen::MatrixXd Q(N, std::min<Eigen::Index>(kmax, 32));
  std::vector<double> alpha, beta;  // T's diagonal and off-diagonal
  Eigen::VectorXd q(N), w(N), v(N), lv(N);
  for (Eigen::Index i = 0; i < N; ++i) q[i] = start_entry(static_cast<std::uint64_t>(i));
  q.array() -= q.mean();
  q.normalize();
  const auto orthogonalize = [&](Eigen::VectorXd& x, Eigen::Index cols) {
    for (int pass = 0; pass < 2; ++pass) {  // twice is enough (Kahan-Parlett)
      x.array() -= x.mean();
      x -= Q.leftCols(cols) * (Q.leftCols(cols).transpose() * x);
    }
  };
  Eigen::Index next_check = 4;
  for (Eigen::Index k = 0; k < kmax; ++k) {
    if (k == Q.cols()) Q.conservativeResize(Eigen::NoChange, std::min(kmax, 2 * Q.cols()));
    Q.col(k) = q;
    op(q, w);
    alpha.push_back(q.dot(w));
    orthogonalize(w, k + 1);
    const double b = w.norm();
    const auto m = static_cast<Eigen::Index>(alpha.size());
    const bool exhausted = m == kmax || !(b > 1e-13 * std::abs(alpha.back()) + 1e-300);
    if (exhausted || m >= next_check) {
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es;
      es.computeFromTridiagonal(Eigen::Map<const Eigen::VectorXd>(alpha.data(), m),
                                Eigen::Map<const Eigen::VectorXd>(beta.data(), m - 1), Eigen::ComputeEigenvectors);
      v.noalias() = Q.leftCols(m) * es.eigenvectors().col(largest ? m - 1 : 0);
      v.array() -= v.mean();
      v.normalize();
      lv.noalias() = L * v;
      out.lambda2 = std::max(0.0, v.dot(lv));
      out.residual = (lv - out.lambda2 * v).norm();
      out.steps = static_cast<int>(m);
      if (exhausted || out.residual <= tol) return out;
      next_check = m + std::max<Eigen::Index>(4, m / 4);
    }
    beta.push_back(b);
    q = w / b;
  }
  return out;
}

}  // namespace

AlgebraicConnectivity algebraic_connectivity(int n, std::span<const GraphEdge> edges, double rel_tol) {
  if (n < 2 || component_count(n, edges) > 1) return {};
  const auto e = edge_set(edges);
  const auto N = static_cast<Eigen::Index>(n);
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(2 * e.size() + static_cast<std::size_t>(n));
  Eigen::VectorXd deg = Eigen::VectorXd::Zero(N);
  for (const auto& [a, b] : e) {
    trip.emplace_back(a, b, -1.0);
    trip.emplace_back(b, a, -1.0);
    deg[a] += 1;
    deg[b] += 1;
  }
  Eigen::SparseMatrix<double> L(N, N);
  for (Eigen::Index i = 0; i < N; ++i) trip.emplace_back(i, i, deg[i]);
  L.setFromTriplets(trip.begin(), trip.end());
  const double norm_inf = 2 * deg.maxCoeff();  // ||L||_inf >= ||L||_2
  const double tol = rel_tol * norm_inf;
  // Shift-invert: the largest eigenvalue of (L + sigma I)^-1 on 1-perp is 1/(lambda_2 +
  // sigma), well separated from the next even when lambda_2 is tiny next to ||L|| (long
  // rings and chains, where plain Lanczos needs hundreds of steps). sigma > 0 keeps the
  // matrix definite; its kernel direction (eigenvalue sigma) is projected out every step.
  const double sigma = 1e-6 * norm_inf;
  Eigen::SparseMatrix<double> shifted = L;
  for (Eigen::Index i = 0; i < N; ++i) shifted.coeffRef(i, i) += sigma;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(shifted);
  if (ldlt.info() == Eigen::Success)
    return lanczos(L, [&](const Eigen::VectorXd& x, Eigen::VectorXd& y) { y = ldlt.solve(x); }, true, tol);
  // NOTE: not expected for a Laplacian plus sigma I (definite); plain Lanczos still works.
  return lanczos(L, [&](const Eigen::VectorXd& x, Eigen::VectorXd& y) { y.noalias() = L * x; }, false, tol);
}

}  // namespace dmpc::agents
