// dmpcsim: the command. The only target that sees every module. Each command is one
// file under commands/; this file parses the command line (CLI11) and maps errors to the
// exit statuses (commands/command.hpp, README.md).
#include <cstdio>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "commands/command.hpp"
#include "dmpc/scenario/scenario.hpp"

namespace {

using namespace dmpc::cli;

constexpr const char* kMainFooter = R"(
dmpcsim <command> --help describes the command's options, with examples.

Exit status: 0 success, 1 run failed or mismatch, 2 bad input or usage, 130 interrupted.
)";

std::string version_text() {
  return "dmpcsim " + dmpcsim_version() + " (git " + dmpcsim_revision() + ", " + DMPC_BUILD_TYPE + " build)";
}

// "dmpcsim run" for the command being run, "dmpcsim" before one is known.
std::string who(int argc, char** argv, const CLI::App& root) {
  if (argc >= 2)
    for (const CLI::App* sub : root.get_subcommands([](const CLI::App*) { return true; }))
      if (sub->get_name() == argv[1]) return "dmpcsim " + sub->get_name();
  return "dmpcsim";
}

// A parse error: help and version print and exit 0; anything else is one line, exit 2.
int parse_failure(const CLI::App& root, const CLI::ParseError& e, const std::string& cmd, const std::string& first) {
  if (e.get_exit_code() == 0) return root.exit(e);
  std::string what = e.what();
  if (dynamic_cast<const CLI::ExtrasError*>(&e)) {  // "The following argument(s) was/were not expected: A B"
    const std::string extras = what.substr(what.find(": ") + 2);
    what = (extras[0] == '-' ? "unknown option '" : "unexpected argument '") + extras.substr(0, extras.find(' ')) + "'";
  }
  if (dynamic_cast<const CLI::ArgumentMismatch*>(&e) && what.find(": At Most 1 required but received ") != std::string::npos)
    what = what.substr(0, what.find(':')) + " is given " + what.substr(what.rfind(' ') + 1) + " times; give it once";  // --seed 7 --seed 8
  if (dynamic_cast<const CLI::RequiredError*>(&e) && what.find("subcommand") != std::string::npos)
    what = cmd == "dmpcsim" && !first.empty() && first[0] != '-' ? "unknown command '" + first + "'"
          : !first.empty() ? "unknown option '" + first + "'" : "no command given";
  std::fprintf(stderr, "%s: error: %s; see %s --help\n", cmd.c_str(), what.c_str(), cmd.c_str());
  return kBadInput;
}

// Runs a command's body; its exceptions become one error line and an exit status.
int guarded(const std::string& cmd, const Runner& run) {
  try {
    return run();
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: error: %s; see %s --help\n", cmd.c_str(), e.what(), cmd.c_str());
    return kBadInput;
  } catch (const dmpc::study::ScenarioError& e) {
    std::fprintf(stderr, "%s: error: %s\n", cmd.c_str(), e.what());
    return kBadInput;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: error: %s\n", cmd.c_str(), e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", cmd.c_str(), e.what());
    return kFailed;
  }
}

}  // namespace

int main(int argc, char** argv) {
  // Our errors name file, line and field themselves; protobuf's log lines would repeat them.
  google::protobuf::SetLogHandler(nullptr);
  CLI::App root("dmpcsim - distributed MPC of robot teams over a simulated network", "dmpcsim");
  root.set_version_flag("--version", version_text(), "prints the version, git revision and build type");
  root.require_subcommand(1);
  root.footer(kMainFooter);
  const std::vector<Runner> runners{add_run_command(root),   add_replay_command(root), add_export_command(root),
                                    add_sweep_command(root), add_merge_command(root),  add_report_command(root),
                                    add_live_command(root),  add_traffic_command(root)};
  const std::string cmd = who(argc, argv, root);
  try {
    root.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return parse_failure(root, e, cmd, argc >= 2 ? argv[1] : "");
  }
  const auto subs = root.get_subcommands([](const CLI::App*) { return true; });
  for (std::size_t i = 0; i < subs.size() && i < runners.size(); ++i)
    if (subs[i]->parsed()) return guarded("dmpcsim " + subs[i]->get_name(), runners[i]);
  return parse_failure(root, CLI::CallForHelp(), cmd, "");
}
