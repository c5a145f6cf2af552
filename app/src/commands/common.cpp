#include <cerrno>
#include <cstdlib>
#include <filesystem>

#include "command.hpp"

extern const char* const dmpc_git_revision;  // generated at build time (cmake/git_revision.cmake)

namespace dmpc::cli {

std::string dmpcsim_version() { return DMPC_VERSION; }
std::string dmpcsim_revision() { return dmpc_git_revision; }

namespace {
volatile std::sig_atomic_t g_interrupted = 0;
void on_signal(int) { g_interrupted = 1; }
}  // namespace

bool interrupted() { return g_interrupted != 0; }

void catch_interrupts(bool restart) {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = restart ? SA_RESTART : 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

std::uint64_t parse_unsigned(const std::string& opt, const std::string& v, const char* what) {
  char* end = nullptr;
  errno = 0;
  const std::uint64_t x = std::strtoull(v.c_str(), &end, 10);
  if (v.empty() || *end || errno || v.find_first_not_of("0123456789") != std::string::npos)
    throw UsageError(opt + ": '" + v + "' is not " + what);
  return x;
}

std::string self_binary() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the dmpcsim binary (/proc/self/exe): " + ec.message());
  return p.string();
}

}  // namespace dmpc::cli
