#include <stdexcept>

#include "dmpc/agents/solver.hpp"

namespace dmpc::agents {

std::unique_ptr<Solver> make_newton_solver(const SolverOptions& o);
std::unique_ptr<Solver> make_ipopt_solver(const SolverOptions& o);

std::unique_ptr<Solver> make_solver(const std::string& name, const SolverOptions& opt) {
  if (name == "newton") return make_newton_solver(opt);
  if (name == "ipopt") return make_ipopt_solver(opt);
  throw std::invalid_argument("unknown solver backend '" + name + "' (newton, ipopt)");
}

}  // namespace dmpc::agents
