// dmpcsim merge: the output directories of a sweep's shards combined into one.
#include <cstdio>
#include <memory>

#include "command.hpp"
#include "dmpc/sweep/sweep.hpp"

namespace dmpc::cli {

namespace {

constexpr const char* kMergeHelp = R"(
Combines the output directories of the shards of one sweep (dmpcsim sweep --shard I/N)
into one directory with the same results.sqlite and results.csv as an unsharded sweep.
The inputs must hold the same sweep. Exit status 1 if runs of the sweep are missing
from every input (the results then cover the runs present).

examples:
  dmpcsim sweep app/examples/sweep_small.textproto --shard 1/2 --out small_1 --quiet
  dmpcsim sweep app/examples/sweep_small.textproto --shard 2/2 --out small_2 --quiet
  dmpcsim merge small_1 small_2 --out small_merged

A stored sweep.textproto or base.textproto that does not load is named as the copy in
its directory (DIR/sweep.textproto), not as the sweep file it was copied from.

Exit status: 0 ok, 1 runs missing from every input, 2 bad input or usage (e.g. the
inputs hold different sweeps, or a directory's stored sweep does not load).
)";

struct MergeArgs {
  std::vector<std::string> dirs;
  std::string out;
};

int merge_main(const MergeArgs& a) {
  const std::size_t missing = study::merge_sweeps(a.dirs, a.out);
  const study::SweepPlan plan = study::stored_plan(a.out);
  std::printf("merged %zu director%s into %s: %zu of %zu runs present\n  results: %s/results.sqlite, %s/results.csv\n",
              a.dirs.size(), a.dirs.size() == 1 ? "y" : "ies", a.out.c_str(), plan.runs.size() - missing, plan.runs.size(), a.out.c_str(), a.out.c_str());
  if (missing) {
    std::fprintf(stderr, "dmpcsim merge: error: %zu runs of the sweep are in none of the inputs (run their shards to the end)\n",
                 missing);
    return kFailed;
  }
  return kOk;
}

}  // namespace

Runner add_merge_command(CLI::App& root) {
  auto a = std::make_shared<MergeArgs>();
  CLI::App* sub = root.add_subcommand("merge", "combine the output directories of sweep shards");
  sub->add_option("DIR", a->dirs, "the shards' output directories")->required();
  sub->add_option("-o,--out", a->out, "the merged output directory")->type_name("DIR")->required();
  sub->footer(kMergeHelp);
  return [a] { return merge_main(*a); };
}

}  // namespace dmpc::cli
