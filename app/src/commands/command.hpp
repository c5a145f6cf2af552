#pragma once
// The pieces every command of dmpcsim shares: how a command is added to the command line
// (CLI11), the exit statuses, usage errors and the interrupt flag.
//
// Exit statuses (README.md): 0 ok, 1 run failed or mismatch, 2 bad input or usage,
// 130 interrupted. Every error message starts with "dmpcsim CMD: error:".
#include <csignal>
#include <functional>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

namespace dmpc::cli {

enum Exit : int { kOk = 0, kFailed = 1, kBadInput = 2, kInterrupted = 130 };

// Bad usage found after parsing (e.g. two options that exclude each other): exit 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// A command's body, run after its options parsed; returns the exit status.
using Runner = std::function<int()>;

// Each command adds its subcommand (options, help) to `root` and returns its body.
Runner add_run_command(CLI::App& root);
Runner add_replay_command(CLI::App& root);
Runner add_export_command(CLI::App& root);
Runner add_sweep_command(CLI::App& root);
Runner add_merge_command(CLI::App& root);
Runner add_report_command(CLI::App& root);
Runner add_live_command(CLI::App& root);  // commands/live.cpp: links dmpc::live (Asio)
Runner add_traffic_command(CLI::App& root);  // commands/traffic.cpp: the channel alone, on an ns-3 workload

// Set by SIGINT and SIGTERM once a command installs the handler.
bool interrupted();
// Installs the handler; `restart`: SA_RESTART (interrupted system calls resume).
void catch_interrupts(bool restart);

// A non-negative decimal integer; throws UsageError "OPT: 'V' is not ...".
std::uint64_t parse_unsigned(const std::string& opt, const std::string& v, const char* what);

// The running dmpcsim binary (for child processes).
std::string self_binary();

// This build's version (CMake's project version) and git revision (git describe at build
// time, cmake/git_revision.cmake): what --version prints and a summary records.
std::string dmpcsim_version();
std::string dmpcsim_revision();

}  // namespace dmpc::cli
