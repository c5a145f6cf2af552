// dmpcsim._core: the compiled module of the Python package dmpcsim (python/dmpcsim/ holds
// the rest: sweep() and the re-exports). docs/PYTHON.md, "The compiled module".
#include "module.hpp"

extern const char* const dmpc_git_revision;  // generated at build time (cmake/git_revision.cmake)

namespace dmpc::python {

std::string version() { return DMPC_VERSION; }
std::string revision() { return dmpc_git_revision; }

}  // namespace dmpc::python

PYBIND11_MODULE(_core, m) {
  namespace py = pybind11;
  m.doc() = "dmpcsim's compiled core: Scenario, run, Result, Log, ScenarioError (import them from dmpcsim).";
  m.attr("__version__") = dmpc::python::version();
  m.attr("git_revision") = dmpc::python::revision();
  dmpc::python::bind_scenario(m);
  dmpc::python::bind_run(m);
}
