#pragma once
// Solver backends for the box-constrained local problems. Lifecycle (after OSQP):
//   setup(problem) -> solve(problem, theta) -> solve(problem', theta) ...
// `theta` is the primal start on entry (the warm start) and the solution on exit. A
// backend keeps whatever dual information it can reuse (Ipopt's bound multipliers) while
// the problem size is unchanged; setup() with a new size, or reset(), drops it.
// Backends never print.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>

#include "dmpc/agents/problem.hpp"

namespace dmpc::agents {

enum class SolveStatus { optimal, max_iterations, numerical_error, invalid_problem };
const char* to_string(SolveStatus s);

struct SolveResult {
  SolveStatus status = SolveStatus::invalid_problem;
  int iterations = 0;
  double cost = 0;
  double kkt = 0;  // inf-norm of the projected gradient at the returned point
  bool ok() const { return status == SolveStatus::optimal; }
};

struct SolverOptions {
  double tol = 1e-9;       // on the inf-norm of the projected gradient
  int max_iterations = 100;
  double max_seconds = 1.0;  // Ipopt only (max_cpu_time); wall-clock never enters results
};

class Solver {
 public:
  virtual ~Solver() = default;
  virtual std::string_view name() const = 0;
  virtual void setup(const Problem& p) = 0;
  virtual SolveResult solve(const Problem& p, Eigen::Ref<Eigen::VectorXd> theta) = 0;
  virtual void reset() = 0;
  // True if different instances may solve at the same time on different threads (one
  // instance is only ever used by one thread at a time). False by default: the solves of
  // such a backend run one at a time, on the thread that runs the simulation.
  virtual bool thread_safe() const { return false; }
};

// "newton" (projected Newton on the exact Hessian) or "ipopt".
std::unique_ptr<Solver> make_solver(const std::string& name, const SolverOptions& opt = {});

// inf-norm of theta - P(theta - g), P the projection on the box. Zero iff KKT holds.
double projected_gradient_norm(const Eigen::VectorXd& theta, const Eigen::VectorXd& g, double theta_max);

}  // namespace dmpc::agents
