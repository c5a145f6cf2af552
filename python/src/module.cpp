// dmpcsim._core: the compiled module of the Python package dmpcsim (python/dmpcsim/ holds
// the rest: sweep() and the re-exports). docs/PYTHON.md, "The compiled module".
#include "dmpc/eventlog/sqlite.hpp"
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
  // The log writer's errors (disk full, read-only, locked): OSError, with the writer's message.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const dmpc::eventlog::SqliteError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });
}
