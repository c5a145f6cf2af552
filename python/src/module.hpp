#pragma once
// The compiled part of the Python package dmpcsim (dmpcsim._core): what the translation
// units of python/src share. Ownership: every object Python holds owns its data by value
// or through shared_ptr<const ...>; a run copies what it reads before it lets go of the
// GIL, so nothing Python does while a run goes on (set(), del, another run) can reach it.
#include <memory>
#include <string>
#include <vector>

#include <pybind11/pybind11.h>

#include "dmpc/scenario/scenario.hpp"

namespace dmpc::python {

namespace py = pybind11;

// A scenario as Python holds it: its text, as read, and the --set overrides applied since,
// in order; `config` is the scenario loaded with them (validated, as the command would).
struct Scenario {
  std::string text;    // the file's or the string's text, before any override
  std::string source;  // names it in errors: the path, or from_text's name
  std::vector<study::Override> overrides;
  std::vector<std::string> sets;  // the overrides as PATH=VALUE, as the command records them
  study::LoadOptions options;
  std::shared_ptr<const study::RunConfig> config;

  // Loads text + overrides (+ seed); throws study::ScenarioError as the command would.
  study::RunConfig load(const std::vector<study::Override>& ov, const std::uint64_t* seed) const;
};

// Scenario.load(path): FileNotFoundError if there is no such file, else ScenarioError as
// the command's errors.
Scenario load_scenario_file(const py::handle& path, bool allow_large);

// Raises dmpcsim.ScenarioError (a ValueError) from `e`: the command's message, with the
// attributes file, line, column, field and sets when known. Never returns.
[[noreturn]] void raise_scenario_error(const study::ScenarioError& e, const std::string& source);

// Registers dmpcsim.ScenarioError, dmpcsim.Scenario (scenario.cpp), run, Result, Log
// (run.cpp).
void bind_scenario(py::module_& m);
void bind_run(py::module_& m);

// The summary message as a dict: the fields the JSON summary prints (docs/SUMMARY.md), with
// native values: 64-bit integers as int (not the JSON strings), non-finite numbers as
// float, an absent optional field left out (summary_dict.cpp).
py::dict message_to_dict(const google::protobuf::Message& msg);

// The UTF-8 text of a str; a str that has none (a lone surrogate) raises UnicodeEncodeError
// (a ValueError).
std::string utf8(const py::handle& str);

// Text for Python: UTF-8 with any invalid byte backslash-escaped (messages, names), and a
// path as os.fsdecode gives it (its bytes kept, as surrogates), so that neither can fail.
py::str text(const std::string& s);
py::str path_text(const std::string& s);
py::list text_list(const std::vector<std::string>& v);

// A path argument: str or os.PathLike (os.fspath, then os.fsencode: any bytes the OS takes). Throws
// TypeError for anything else, ValueError for an embedded NUL; `what` names the argument.
std::string path_argument(const py::handle& obj, const char* what);

// The version (CMake's project version) and git revision this module was built from.
std::string version();
std::string revision();

}  // namespace dmpc::python
