// The Ipopt backend: the only translation unit that sees Ipopt (ifopt-style adapter).
// It delegates every evaluation to evaluate(), honours new_x (one evaluation per point),
// reuses one IpoptApplication, passes the exact Hessian, and warm-starts the primal point
// and the bound multipliers of the previous solve while the problem size is unchanged.
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <cmath>
#include <sstream>

#include "dmpc/agents/solver.hpp"

namespace dmpc::agents {
namespace {

using Ipopt::Index;
using Ipopt::Number;

class Adapter final : public Ipopt::TNLP {
 public:
  const Problem* problem = nullptr;
  Eigen::VectorXd start, x_out, zl, zu;
  bool have_multipliers = false;
  Ipopt::SolverReturn status = Ipopt::INTERNAL_ERROR;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = problem->n();
    m = 0;
    nnz_jac_g = 0;
    nnz_h_lag = n * (n + 1) / 2;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* xl, Number* xu, Index, Number*, Number*) override {
    for (Index i = 0; i < n; ++i) {
      xl[i] = -problem->theta_max;
      xu[i] = problem->theta_max;
    }
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U, Index,
                          bool init_lambda, Number*) override {
    if (init_x)
      for (Index i = 0; i < n; ++i) x[i] = start[i];
    if (init_z) {
      if (!have_multipliers) return false;
      for (Index i = 0; i < n; ++i) {
        z_L[i] = zl[i];
        z_U[i] = zu[i];
      }
    }
    (void)init_lambda;  // there are no constraints, hence no lambda to fill
    return true;
  }
  bool eval_f(Index n, const Number* x, bool new_x, Number& f) override {
    touch(n, x, new_x);
    if (!have_f_) {
      f_ = evaluate(*problem, ws_, Eigen::Map<const Eigen::VectorXd>(x, n), 0);
      have_f_ = true;
    }
    f = f_;
    return std::isfinite(f);
  }
  bool eval_grad_f(Index n, const Number* x, bool new_x, Number* g) override {
    touch(n, x, new_x);
    second_order(n, x);
    for (Index i = 0; i < n; ++i) g[i] = g_[i];
    return true;
  }
  bool eval_g(Index, const Number*, bool, Index, Number*) override { return true; }
  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index*, Index*, Number*) override { return true; }
  bool eval_h(Index n, const Number* x, bool new_x, Number obj_factor, Index, const Number*, bool, Index,
              Index* irow, Index* jcol, Number* values) override {
    Index k = 0;
    if (!values) {
      for (Index i = 0; i < n; ++i)
        for (Index j = 0; j <= i; ++j) {
          irow[k] = i;
          jcol[k] = j;
          ++k;
        }
      return true;
    }
    touch(n, x, new_x);
    second_order(n, x);
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j <= i; ++j) values[k++] = obj_factor * H_(i, j);
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn st, Index n, const Number* x, const Number* z_L, const Number* z_U, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status = st;
    x_out = Eigen::Map<const Eigen::VectorXd>(x, n);
    zl = Eigen::Map<const Eigen::VectorXd>(z_L, n);
    zu = Eigen::Map<const Eigen::VectorXd>(z_U, n);
    have_multipliers = true;
  }

 private:
  // new_x: Ipopt says x changed since the last call; otherwise the cache is valid.
  void touch(Index, const Number*, bool new_x) {
    if (new_x) have_f_ = have_2_ = false;
  }
  void second_order(Index n, const Number* x) {
    if (have_2_) return;
    f_ = evaluate(*problem, ws_, Eigen::Map<const Eigen::VectorXd>(x, n), 2, &g_, &H_);
    have_f_ = have_2_ = true;
  }
  ProblemWorkspace ws_;
  bool have_f_ = false, have_2_ = false;
  double f_ = 0;
  Eigen::VectorXd g_;
  Eigen::MatrixXd H_;
};

class IpoptSolver final : public Solver {
 public:
  explicit IpoptSolver(const SolverOptions& o) : opt_(o), app_(IpoptApplicationFactory()), nlp_(new Adapter) {
    // NOTE: Initialize() without arguments would read ./ipopt.opt from the working
    // directory, letting a stray file change results; an empty stream reads nothing.
    std::istringstream no_options;
    ok_ = app_->Initialize(no_options) == Ipopt::Solve_Succeeded;
    auto& op = *app_->Options();
    op.SetIntegerValue("print_level", 0);
    op.SetStringValue("sb", "yes");
    op.SetStringValue("hessian_approximation", "exact");
    op.SetNumericValue("tol", std::min(1e-12, o.tol));
    op.SetIntegerValue("acceptable_iter", 0);  // "optimal" means converged to tol, never "acceptable"
    op.SetIntegerValue("max_iter", o.max_iterations);
    op.SetNumericValue("max_cpu_time", o.max_seconds);
    op.SetStringValue("nlp_scaling_method", "none");  // the problems are tiny and well scaled
    op.SetStringValue("warm_start_init_point", "no");
    op.SetNumericValue("warm_start_bound_push", 1e-6);
    op.SetNumericValue("warm_start_mult_bound_push", 1e-6);
    op.SetNumericValue("warm_start_slack_bound_push", 1e-6);
    // NOTE: MUMPS 5.5 does memory bookkeeping (dmumps_compute_memory_save) on every call,
    // proportional to the workspace it reserves; the default +1000% workspace makes that
    // dominate tiny solves. 10% is ample for <= 14 variables (Ipopt enlarges it on demand).
    // Measured: 3.7-5.1 ms -> 2.6-3.2 ms per paper-scenario solve (docs/PERFORMANCE.md).
    op.SetIntegerValue("mumps_mem_percent", 10);
  }
  std::string_view name() const override { return "ipopt"; }
  void setup(const Problem& p) override {
    if (p.n() != n_) reset();
    n_ = p.n();
  }
  void reset() override { adapter().have_multipliers = false; }

  SolveResult solve(const Problem& p, Eigen::Ref<Eigen::VectorXd> theta) override {
    SolveResult r;
    if (!ok_) return r;
    setup(p);
    Adapter& a = adapter();
    a.problem = &p;
    a.start = theta;
    for (Eigen::Index i = 0; i < a.start.size(); ++i) a.start[i] = std::clamp(a.start[i], -p.theta_max, p.theta_max);
    auto& op = *app_->Options();
    op.SetStringValue("warm_start_init_point", a.have_multipliers ? "yes" : "no");
    op.SetNumericValue("mu_init", a.have_multipliers ? 1e-6 : 0.1);
    // NOTE: ReOptimizeTNLP (which keeps the algorithm objects) was measured and rejected:
    // in paper runs 3463 of 8000 warm-started solves then failed (docs/PERFORMANCE.md).
    const Ipopt::ApplicationReturnStatus st = app_->OptimizeTNLP(nlp_);
    if (a.x_out.size() == theta.size()) theta = a.x_out;
    r.iterations = Ipopt::IsValid(app_->Statistics()) ? app_->Statistics()->IterationCount() : 0;
    switch (st) {
      case Ipopt::Solve_Succeeded:
      case Ipopt::Solved_To_Acceptable_Level: r.status = SolveStatus::optimal; break;
      case Ipopt::Maximum_Iterations_Exceeded:
      case Ipopt::Maximum_CpuTime_Exceeded: r.status = SolveStatus::max_iterations; break;
      case Ipopt::Search_Direction_Becomes_Too_Small: r.status = SolveStatus::numerical_error; break;  // refined below
      default: r.status = SolveStatus::numerical_error; a.have_multipliers = false; break;
    }
    Eigen::VectorXd th = theta, g;
    r.cost = evaluate(p, ws_, th, 1, &g);
    r.kkt = projected_gradient_norm(th, g, p.theta_max);
    // Ipopt stops with Search_Direction_Becomes_Too_Small when it cannot move at machine
    // precision; that is a converged point if our own KKT measure says so.
    if (st == Ipopt::Search_Direction_Becomes_Too_Small && r.kkt <= 1e3 * opt_.tol) r.status = SolveStatus::optimal;
    return r;
  }

 private:
  Adapter& adapter() { return static_cast<Adapter&>(*Ipopt::GetRawPtr(nlp_)); }
  SolverOptions opt_;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  Ipopt::SmartPtr<Ipopt::TNLP> nlp_;
  ProblemWorkspace ws_;
  bool ok_ = false;
  int n_ = -1;
};

}  // namespace

std::unique_ptr<Solver> make_ipopt_solver(const SolverOptions& o) { return std::make_unique<IpoptSolver>(o); }

}  // namespace dmpc::agents
