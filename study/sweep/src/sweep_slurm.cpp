// Slurm scripts for a sweep: a job array of shards and the merge job after it.
#include <filesystem>
#include <sstream>

#include "dmpc/run/runner.hpp"
#include "dmpc/sweep/sweep.hpp"
#include "sweep_dir.hpp"

namespace dmpc::study {

namespace fs = std::filesystem;

std::string shell_word(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_./-+,:=@%") == std::string::npos)
    return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::vector<std::string> write_slurm(const SweepPlan& plan, const std::string& sweep_file, const std::string& out_dir,
                                     std::size_t shards, const std::string& dmpcsim, unsigned jobs_per_task, unsigned threads) {
  if (shards < 1) throw std::invalid_argument("--emit-slurm: at least 1 shard");
  if (threads < 1) throw std::invalid_argument("--threads: at least 1");
  // A task runs jobs_per_task runs at a time, each on `threads` threads: it asks for both.
  // With one thread a run, -j follows the CPUs Slurm granted.
  const std::string jobs = threads == 1 ? "${SLURM_CPUS_PER_TASK:-" + std::to_string(jobs_per_task) + "}"
                                        : std::to_string(jobs_per_task) + " --threads " + std::to_string(threads);
  fs::create_directories(out_dir);
  const std::string abs_out = fs::absolute(out_dir).string();
  const std::string abs_sweep = fs::absolute(sweep_file).string();
  const std::string abs_bin = fs::absolute(dmpcsim).string();
  // #SBATCH lines are read by Slurm, not bash: a path there is double-quoted, which cannot
  // hold a '"' or a line break.
  for (const auto& p : {abs_out, abs_sweep, abs_bin})
    if (p.find_first_of("\"\n\r") != std::string::npos)
      throw std::invalid_argument("--emit-slurm: the path " + p + " holds a '\"' or a line break, which a Slurm script cannot carry");
  const std::string qout = shell_word(abs_out);
  std::ostringstream a;
  a << "#!/bin/bash\n"
    << "# Slurm job array for the sweep '" << plan.name << "' (" << plan.runs.size() << " runs in " << shards << " shards).\n"
    << "# Submit with the merge job after it:\n"
    << "#   jid=$(sbatch --parsable " << shell_word(abs_out + "/sweep.slurm") << ")\n"
    << "#   sbatch --dependency=afterok:$jid " << shell_word(abs_out + "/merge.slurm") << "\n"
    << "# Each task runs one deterministic shard; re-submitting resumes (finished runs are skipped).\n"
    << "#SBATCH --job-name=dmpc-" << plan.name << "\n"
    << "#SBATCH --array=1-" << shards << "\n"
    << "#SBATCH --cpus-per-task=" << jobs_per_task * threads << "\n"
    << "#SBATCH --output=\"" << abs_out << "/slurm-%A_%a.out\"\n"
    << "set -euo pipefail\n"
    << "exec " << shell_word(abs_bin) << " sweep " << shell_word(abs_sweep) << " --shard ${SLURM_ARRAY_TASK_ID}/" << shards << " -j " << jobs
    << " --out " << qout << "/shard-${SLURM_ARRAY_TASK_ID}\n";
  std::ostringstream m;
  m << "#!/bin/bash\n"
    << "# Merges the shards of the sweep '" << plan.name << "' into " << abs_out << "/merged.\n"
    << "#SBATCH --job-name=dmpc-" << plan.name << "-merge\n"
    << "#SBATCH --output=\"" << abs_out << "/slurm-merge-%j.out\"\n"
    << "set -euo pipefail\n"
    << "exec " << shell_word(abs_bin) << " merge";
  for (std::size_t i = 1; i <= shards; ++i) m << " " << qout << "/shard-" << i;
  m << " --out " << qout << "/merged\n";
  const std::string pa = (fs::path(out_dir) / "sweep.slurm").string(), pm = (fs::path(out_dir) / "merge.slurm").string();
  write_file_atomic(pa, a.str());
  write_file_atomic(pm, m.str());
  fs::permissions(pa, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  fs::permissions(pm, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  return {pa, pm};
}

}  // namespace dmpc::study
