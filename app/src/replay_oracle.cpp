// The network realisation recorded in a log, imposed on a re-run
// (replay --network-from-log).
#include "dmpc/app/replay.hpp"
#include "log_file.hpp"

namespace dmpc::app {

using eventlog::Statement;

RecordedNetwork::RecordedNetwork(const std::string& db_path) {
  const auto log = open_log(db_path);
  eventlog::Database& db = log->db;
  Statement q(db, "SELECT src, dst, kind, cycle, iteration, fate, t_sent_ns, t_recv_ns FROM messages WHERE dst IS NOT NULL "
                  "ORDER BY event_seq");
  while (q.step()) {
    const std::string fate = q.get_text(5);
    netsim::Fate f = netsim::Fate::delivered;
    bool known = false;
    for (std::size_t i = 0; i < netsim::kFateCount; ++i)
      if (netsim::kFateNames[i] == fate) {
        f = static_cast<netsim::Fate>(i);
        known = true;
      }
    if (!known) throw eventlog::SqliteError(db_path + ": messages.fate '" + fate + "' is not a known fate");
    if (f == netsim::Fate::decode_error) continue;  // decided by the receiver; the 'delivered' row stands
    const Duration delay = q.is_null(7) ? Duration{} : Duration::nanoseconds(q.get_int(7) - q.get_int(6));
    fates_[{static_cast<int>(q.get_int(0)), static_cast<int>(q.get_int(1)), static_cast<std::uint32_t>(q.get_int(2)),
            static_cast<std::uint32_t>(q.get_int(3)), static_cast<std::uint32_t>(q.get_int(4))}] = {f, delay};
  }
}

std::optional<netsim::RecordedFate> RecordedNetwork::do_lookup(netsim::NodeId src, netsim::NodeId dst,
                                                               netsim::MessageMeta m) const {
  auto it = fates_.find({src, dst, m.kind, m.cycle, m.iteration});
  if (it == fates_.end()) return std::nullopt;
  return it->second;
}

}  // namespace dmpc::app
