// dmpcsim.Scenario and dmpcsim.ScenarioError: a scenario loaded, overridden and checked by
// the very functions the command uses (study/scenario: load_scenario_text with the --set
// overrides), so that every error is the command's, word for word.
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>

#include <pybind11/stl.h>

#include "module.hpp"

namespace dmpc::python {

namespace {

// dmpcsim.ScenarioError, created once at import; kept for the process (never freed, so that
// no destructor touches Python after the interpreter ended).
PyObject* g_scenario_error = nullptr;

bool all_digits(const std::string& s, std::size_t from, std::size_t to) {
  if (from >= to) return false;
  for (std::size_t i = from; i < to; ++i)
    if (s[i] < '0' || s[i] > '9') return false;
  return true;
}

// The location at the start of `what` ("SOURCE:LINE:COL: ...", "SOURCE: ..."), if any.
struct Where {
  bool file = false;
  long line = -1, col = -1;
};
Where location(const std::string& what, const std::string& source) {
  Where w;
  if (source.empty() || what.compare(0, source.size() + 1, source + ":") != 0) return w;
  w.file = true;
  const std::size_t a = source.size() + 1, b = what.find(':', a), c = b == std::string::npos ? b : what.find(':', b + 1);
  if (c != std::string::npos && all_digits(what, a, b) && all_digits(what, b + 1, c) && c - a < 20) {
    w.line = std::stol(what.substr(a, b - a));
    w.col = std::stol(what.substr(b + 1, c - b - 1));
  }
  return w;
}

// The text of a --set value from a Python value, as the command's VALUE would be written:
// bool as true/false, an int (or any integer with __index__) in decimal, a float (or
// anything with __float__) in Python's repr (the shortest text that reads
// back as the same double; inf and nan as such, for the checks to refuse), str as given,
// None as nothing (PATH=: clears the field).
std::string value_text(const py::handle& v) {
  if (v.is_none()) return "";
  if (PyBool_Check(v.ptr())) return v.ptr() == Py_True ? "true" : "false";
  if (PyUnicode_Check(v.ptr())) return utf8(v);
  const PyNumberMethods* num = Py_TYPE(v.ptr())->tp_as_number;
  const bool integer = PyIndex_Check(v.ptr()), real = PyFloat_Check(v.ptr()) || (num && num->nb_float);  // numpy's too
  if (integer || real) {
    PyObject* x = integer ? PyNumber_Index(v.ptr()) : PyNumber_Float(v.ptr());
    if (!x) throw py::error_already_set();
    return py::repr(py::reinterpret_steal<py::object>(x)).cast<std::string>();
  }
  throw py::type_error("Scenario.set: the value must be an int, float, str, bool or None (clears the field), not " +
                       std::string(Py_TYPE(v.ptr())->tp_name));
}

std::string str_argument(const py::handle& v, const char* what) {
  if (!PyUnicode_Check(v.ptr())) throw py::type_error(std::string(what) + " must be a str, not " + Py_TYPE(v.ptr())->tp_name);
  return utf8(v);
}

Scenario make(std::string text, std::string source, bool allow_large) {
  Scenario s;
  s.text = std::move(text);
  s.source = std::move(source);
  s.options.allow_large = allow_large;
  try {
    s.config = std::make_shared<const study::RunConfig>(s.load({}, nullptr));
  } catch (const study::ScenarioError& e) {
    raise_scenario_error(e, s.source);
  }
  return s;
}

}  // namespace

Scenario load_scenario_file(const py::handle& path_obj, bool allow_large) {
  const std::string path = path_argument(path_obj, "Scenario.load: path");
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (st.type() == std::filesystem::file_type::not_found) {
    errno = ENOENT;
    PyErr_SetFromErrnoWithFilenameObject(PyExc_FileNotFoundError, path_obj.ptr());
    throw py::error_already_set();
  }
  std::string text;
  study::LoadOptions o;
  o.allow_large = allow_large;
  try {
    text = study::read_scenario_file(path, o);
  } catch (const study::ScenarioError& e) {
    raise_scenario_error(e, study::scenario_source(path));
  }
  return make(std::move(text), study::scenario_source(path), allow_large);
}

namespace {

// Applies PATH=VALUE pairs, in order, as one group of --set arguments: the scenario is
// checked once, after the last, as the command checks it after all its --set.
void set_all(Scenario& s, const std::vector<std::pair<std::string, std::string>>& pairs) {
  std::vector<study::Override> ov = s.overrides;
  std::vector<std::string> sets = s.sets;
  try {
    for (const auto& [path, value] : pairs) {
      if (path.find('\0') != std::string::npos || value.find('\0') != std::string::npos)
        throw py::value_error("Scenario.set: embedded null character in " + std::string(path.find('\0') != std::string::npos ? "the path" : "the value"));
      sets.push_back(path + "=" + value);
      ov.push_back(study::parse_override(sets.back()));  // the command's split at the first '='
    }
    auto rc = std::make_shared<const study::RunConfig>(s.load(ov, nullptr));
    s.overrides = std::move(ov);
    s.sets = std::move(sets);
    s.config = std::move(rc);
  } catch (const study::ScenarioError& e) {
    raise_scenario_error(e, s.source);  // the scenario is left as it was
  }
}

}  // namespace

study::RunConfig Scenario::load(const std::vector<study::Override>& ov, const std::uint64_t* seed) const {
  return study::load_scenario_text(text, source, ov, seed, options);
}

void raise_scenario_error(const study::ScenarioError& e, const std::string& source) {
  const std::string what = e.what();
  py::object err = py::reinterpret_borrow<py::object>(g_scenario_error)(text(what));
  const Where w = location(what, source);
  if (w.file) err.attr("file") = path_text(source);
  if (w.line >= 0) err.attr("line") = w.line, err.attr("column") = w.col;
  if (!e.field().empty()) err.attr("field") = text(e.field());
  err.attr("sets") = py::tuple(text_list(e.blamed_sets()));
  PyErr_SetObject(g_scenario_error, err.ptr());
  throw py::error_already_set();
}

std::string utf8(const py::handle& str) {
  Py_ssize_t n = 0;
  const char* p = PyUnicode_AsUTF8AndSize(str.ptr(), &n);
  if (!p) throw py::error_already_set();
  return {p, static_cast<std::size_t>(n)};
}

py::str text(const std::string& s) {
  return py::reinterpret_steal<py::str>(PyUnicode_DecodeUTF8(s.data(), static_cast<Py_ssize_t>(s.size()), "backslashreplace"));
}

py::str path_text(const std::string& s) {
  PyObject* p = PyUnicode_DecodeFSDefaultAndSize(s.data(), static_cast<Py_ssize_t>(s.size()));
  if (!p) throw py::error_already_set();
  return py::reinterpret_steal<py::str>(p);
}

py::list text_list(const std::vector<std::string>& v) {
  py::list l;
  for (const auto& s : v) l.append(text(s));
  return l;
}

std::string path_argument(const py::handle& obj, const char* what) {
  if (obj.is_none() || !(PyUnicode_Check(obj.ptr()) || PyBytes_Check(obj.ptr()) || PyObject_HasAttrString(obj.ptr(), "__fspath__")))
    throw py::type_error(std::string(what) + " must be a str or os.PathLike, not " + Py_TYPE(obj.ptr())->tp_name);
  py::object os = py::module_::import("os");
  const std::string p = os.attr("fsencode")(os.attr("fspath")(obj)).cast<std::string>();  // bytes: any
  if (p.find('\0') != std::string::npos) throw py::value_error(std::string(what) + ": embedded null character");
  if (p.empty()) throw py::value_error(std::string(what) + " is empty");
  return p;
}

void bind_scenario(py::module_& m) {
  py::dict attrs;
  attrs["__doc__"] =
      "A bad scenario or override: the message is the command's (dmpcsim run prints it after 'dmpcsim run: error: ').\n"
      "file, line, column: where the error is, when it is in the scenario text (None for an error of a set()).\n"
      "field: the scenario field at fault (e.g. 'admm.n_max'), or None. sets: the set() paths it blames.";
  attrs["file"] = py::none();
  attrs["line"] = py::none();
  attrs["column"] = py::none();
  attrs["field"] = py::none();
  attrs["sets"] = py::tuple();
  g_scenario_error = PyErr_NewException("dmpcsim.ScenarioError", PyExc_ValueError, attrs.ptr());
  if (!g_scenario_error) throw py::error_already_set();
  m.attr("ScenarioError") = py::handle(g_scenario_error);

  py::class_<Scenario>(m, "Scenario",
                       "A scenario (text-format dmpc.scenario.Scenario, proto/scenario.proto), loaded and checked as\n"
                       "`dmpcsim run` loads it. set() overrides fields as --set does; run it with dmpcsim.run().")
      .def_static("load", &load_scenario_file, py::arg("path"), py::kw_only(), py::arg("allow_large") = false,
                  "Reads the scenario file at `path` (str or os.PathLike). allow_large: as --allow-large.\n"
                  "Raises FileNotFoundError if there is no such file, ScenarioError if it is not a valid scenario.")
      .def_static(
          "from_text",
          [](const py::handle& text, const py::handle& name, bool allow_large) {
            return make(str_argument(text, "Scenario.from_text: text"), str_argument(name, "Scenario.from_text: name"),
                        allow_large);
          },
          py::arg("text"), py::kw_only(), py::arg("name") = "<text>", py::arg("allow_large") = false,
          "A scenario from its text; `name` names it in errors (as a file's path would).")
      .def(
          "set",
          [](Scenario& s, const py::handle& path, const py::handle& value) -> Scenario& {
            set_all(s, {{str_argument(path, "Scenario.set: path"), value_text(value)}});
            return s;
          },
          py::arg("path"), py::arg("value"),
          "Overrides one field, exactly as `dmpcsim run --set PATH=VALUE` (docs/SCENARIOS.md): value an int, float,\n"
          "str (text-format, e.g. '{model: \"bernoulli\" p: 0.1}'; a bare word for a string field) or bool; None clears\n"
          "the field (PATH=). The scenario is checked at once; on an error (ScenarioError, the command's message) it is\n"
          "left unchanged. Returns the scenario, for chaining.")
      .def(
          "set",
          [](Scenario& s, const py::dict& fields) -> Scenario& {
            std::vector<std::pair<std::string, std::string>> pairs;
            for (const auto& [k, v] : fields) pairs.emplace_back(str_argument(k, "Scenario.set: path"), value_text(v));
            set_all(s, pairs);
            return s;
          },
          py::arg("fields"),
          "Several overrides {PATH: VALUE, ...}, in the dict's order, checked once after the last (as several --set\n"
          "are), e.g. {'network.loss.p': 0.1, 'network.loss.model': 'bernoulli'}.")
      .def("text", [](const Scenario& s) { return text(s.config->scenario_text); },
           "The effective scenario (after every set()), in text format: what a run's log and summary record.")
      .def("copy", [](const Scenario& s) { return Scenario(s); }, "An independent copy.")
      .def("__copy__", [](const Scenario& s) { return Scenario(s); })
      .def("__deepcopy__", [](const Scenario& s, const py::handle&) { return Scenario(s); }, py::arg("memo"))
      .def_property_readonly("name", [](const Scenario& s) { return text(s.config->name); }, "The scenario's name field.")
      .def_property_readonly("source", [](const Scenario& s) { return path_text(s.source); }, "The path or name it was loaded from.")
      .def_property_readonly("seed", [](const Scenario& s) { return s.config->seed; }, "The scenario's seed.")
      .def_property_readonly("sets", [](const Scenario& s) { return text_list(s.sets); }, "The overrides applied, as PATH=VALUE.")
      .def_property_readonly("warnings", [](const Scenario& s) { return text_list(s.config->warnings); },
                             "What the checks warn about (valid but suspicious: docs/SCENARIOS.md, \"Warnings\").")
      .def("__repr__", [](const Scenario& s) {
        return text("<dmpcsim.Scenario " + s.config->name + " from " + s.source + (s.sets.empty() ? "" : ", " + std::to_string(s.sets.size()) + " set(s)") + ">");
      });
}

}  // namespace dmpc::python
