// Projected Newton for min f(theta) s.t. |theta_i| <= tmax (Bertsekas 1982), on the exact
// Hessian. Each iteration:
//   1. the eps-active set: variables at a bound whose gradient pushes outward;
//   2. a Newton step on the free variables, H_FF d_F = -g_F; where H_FF is not positive
//      definite its eigenvalues are replaced by their absolute values (with a floor), so
//      the step is a descent direction even where the problem is non-convex;
//      a diagonally scaled gradient step on the active ones;
//   3. a projected Armijo backtracking search on P(theta + alpha d).
// Stops when the projected-gradient inf-norm is below tol.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

#include "dmpc/agents/solver.hpp"

namespace dmpc::agents {
namespace {

class ProjectedNewton final : public Solver {
 public:
  explicit ProjectedNewton(const SolverOptions& o) : opt_(o) {}
  std::string_view name() const override { return "newton"; }
  void setup(const Problem& p) override {
    const int n = p.n();
    g_.resize(n);
    H_.resize(n, n);
    trial_.resize(n);
    d_.resize(n);
    ws_.rollout.clear();  // a new problem: its curve may sit where a freed one was
  }
  void reset() override {}
  // Every buffer is a member; evaluate() writes only ws_ and reads the const curve.
  bool thread_safe() const override { return true; }

  SolveResult solve(const Problem& p, Eigen::Ref<Eigen::VectorXd> theta) override {
    const int n = p.n();
    if (g_.size() != n) setup(p);
    const double tmax = p.theta_max;
    SolveResult r;
    for (int i = 0; i < n; ++i) theta[i] = std::clamp(theta[i], -tmax, tmax);
    double f = evaluate(p, ws_, theta, 2, &g_, &H_);
    for (int it = 0;; ++it) {
      r.iterations = it;
      r.cost = f;
      r.kkt = projected_gradient_norm(theta, g_, tmax);
      if (!std::isfinite(f) || !std::isfinite(r.kkt)) {
        r.status = SolveStatus::numerical_error;
        return r;
      }
      if (r.kkt <= opt_.tol) {
        r.status = SolveStatus::optimal;
        return r;
      }
      if (it >= opt_.max_iterations) {
        r.status = SolveStatus::max_iterations;
        return r;
      }
      // 1. eps-active set
      const double eps = std::min(1e-3, r.kkt);
      free_.clear();
      for (int i = 0; i < n; ++i) {
        const bool at_lo = theta[i] <= -tmax + eps && g_[i] > 0;
        const bool at_hi = theta[i] >= tmax - eps && g_[i] < 0;
        if (!(at_lo || at_hi)) free_.push_back(i);
      }
      // 2. direction
      for (int i = 0; i < n; ++i) d_[i] = -g_[i] / std::max(H_(i, i), 1e-8);
      const auto nf = static_cast<Eigen::Index>(free_.size());
      if (nf > 0) {
        Hf_.resize(nf, nf);
        gf_.resize(nf);
        for (Eigen::Index a = 0; a < nf; ++a) {
          gf_[a] = g_[free_[static_cast<std::size_t>(a)]];
          for (Eigen::Index b = 0; b < nf; ++b) Hf_(a, b) = H_(free_[static_cast<std::size_t>(a)], free_[static_cast<std::size_t>(b)]);
        }
        llt_.compute(Hf_);
        Eigen::VectorXd& df = df_;
        if (llt_.info() == Eigen::Success) {
          df = llt_.solve(-gf_);
        } else {
          // Indefinite: replace each eigenvalue by max(|lambda|, floor) (a modified Newton
          // step that keeps the curvature's scale; the problems have at most ~14 variables,
          // so the eigendecomposition is cheap and only needed away from the optimum).
          eig_.compute(Hf_);
          const double floor = 1e-8 * std::max(1.0, eig_.eigenvalues().cwiseAbs().maxCoeff());
          const Eigen::VectorXd lam = eig_.eigenvalues().cwiseAbs().cwiseMax(floor);
          df = -(eig_.eigenvectors() * ((eig_.eigenvectors().transpose() * gf_).cwiseQuotient(lam)));
          if (!df.allFinite()) {
            r.status = SolveStatus::numerical_error;
            return r;
          }
        }
        for (Eigen::Index a = 0; a < nf; ++a) d_[free_[static_cast<std::size_t>(a)]] = df[a];
      }
      // 3. projected Armijo search. Near the optimum the predicted decrease g.(trial - theta)
      // falls below the rounding of f (~1e-16 |f|) and function values can no longer rank
      // points; there the full step is accepted if it reduces the projected gradient,
      // which is still computed accurately (Newton's quadratic convergence then finishes).
      for (int i = 0; i < n; ++i) trial_[i] = std::clamp(theta[i] + d_[i], -tmax, tmax);
      const bool below_rounding = std::abs(g_.dot(trial_ - theta)) <= 1e-11 * (1 + std::abs(f));
      bool accepted = false;
      if (below_rounding) {
        const double ft = evaluate(p, ws_, trial_, 2, &gt_, &Ht_);
        if (std::isfinite(ft) && projected_gradient_norm(trial_, gt_, tmax) < r.kkt) {
          theta = trial_;
          f = ft;
          g_.swap(gt_);
          H_.swap(Ht_);
          continue;
        }
      }
      // The full step is evaluated at order 2 at once: it is accepted in nearly every
      // iteration (99.7% on the paper scenario), and its value is the order-0 value bit for
      // bit (the same rollout positions and cost terms), so the decision is the same and
      // the accepted point needs no second evaluation.
      double alpha = 1;
      bool full_step = false;
      for (int ls = 0; ls < 40; ++ls) {
        for (int i = 0; i < n; ++i) trial_[i] = std::clamp(theta[i] + alpha * d_[i], -tmax, tmax);
        const double ft = ls == 0 ? evaluate(p, ws_, trial_, 2, &gt_, &Ht_) : evaluate(p, ws_, trial_, 0);
        const double decrease = g_.dot(trial_ - theta);
        if (std::isfinite(ft) && ft <= f + 1e-4 * decrease) {
          accepted = true;
          full_step = ls == 0;
          if (full_step) f = ft;
          break;
        }
        alpha *= 0.5;
      }
      if (!accepted) {
        // No decrease representable in double precision: we are at the optimum to
        // machine accuracy if the projected gradient is tiny, else report it.
        r.status = r.kkt < 1e-6 ? SolveStatus::optimal : SolveStatus::numerical_error;
        return r;
      }
      theta = trial_;
      if (full_step) {
        g_.swap(gt_);
        H_.swap(Ht_);
      } else {
        f = evaluate(p, ws_, theta, 2, &g_, &H_);
      }
    }
  }

 private:
  SolverOptions opt_;
  ProblemWorkspace ws_;
  Eigen::VectorXd g_, gt_, trial_, d_, gf_, df_;
  Eigen::MatrixXd H_, Ht_, Hf_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig_;
  std::vector<int> free_;
};

}  // namespace

std::unique_ptr<Solver> make_newton_solver(const SolverOptions& o) { return std::make_unique<ProjectedNewton>(o); }

double projected_gradient_norm(const Eigen::VectorXd& theta, const Eigen::VectorXd& g, double tmax) {
  double m = 0;
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    const double pr = std::clamp(theta[i] - g[i], -tmax, tmax);
    m = std::max(m, std::abs(theta[i] - pr));
  }
  return m;
}

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::optimal: return "optimal";
    case SolveStatus::max_iterations: return "max_iterations";
    case SolveStatus::numerical_error: return "numerical_error";
    case SolveStatus::invalid_problem: return "invalid_problem";
  }
  return "?";
}

}  // namespace dmpc::agents
