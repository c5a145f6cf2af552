// The network realisation recorded in a log, imposed on a re-run
// (replay --network-from-log).
#include "dmpc/replay/replay.hpp"
#include "log_file.hpp"

#include <map>
#include <stdexcept>

#include "dmpc/netsim/transmitter.hpp"

namespace dmpc::study {

using eventlog::Statement;

namespace {
constexpr std::uint64_t kNoKey = ~std::uint64_t{0};  // a label recorded more than once
}  // namespace

RecordedNetwork::RecordedNetwork(const std::string& db_path, const LoadOptions& options) {
  const auto log = open_log(db_path, options);
  log->require_full("replay --network-from-log");  // it imposes each message's recorded fate
  eventlog::Database& db = log->db;
  // The recorded run's own transmitter settings separate each recorded delay into its
  // transmission part (queueing + serialisation, re-derived by replaying the senders'
  // transmitters over the logged broadcasts) and the latency draw, which is imposed.
  const netsim::MediumConfig recorded = log->config().medium;
  std::map<std::int64_t, netsim::Transmitter> tx;  // by sender
  std::map<std::int64_t, Time> tx_end;             // by message id
  std::map<std::int64_t, std::uint64_t> sent_by;   // broadcasts so far, by sender
  Statement q(db, LogFile::sql("SELECT id, src, dst, kind, cycle, iteration, fate, t_ns, t_sent_ns, t_recv_ns, size_bytes "
                               "FROM messages ORDER BY event_seq"));
  while (q.step()) {
    const std::int64_t id = q.get_int("id"), src = q.get_int("src");
    if (q.is_null("dst")) {  // the broadcast itself
      // Its key: the sender's message counter, which counts the sender's broadcasts.
      // A label broadcast twice by one sender (no agent does so) would give two re-run
      // frames one key, and so one set of draws: such a label gets no key at all.
      const auto [it, fresh] = keys_.try_emplace({static_cast<int>(src), static_cast<std::uint32_t>(q.get_int("kind")),
                                                  static_cast<std::uint32_t>(q.get_int("cycle")),
                                                  static_cast<std::uint32_t>(q.get_int("iteration"))},
                                                 sent_by[src]);
      if (!fresh) it->second = kNoKey;
      ++sent_by[src];
      tx_end[id] = tx[src].offer(Time::from_ns(q.get_int("t_ns")), static_cast<std::size_t>(q.get_int("size_bytes")),
                                 recorded.bandwidth_bps, recorded.queue_limit).end;
      continue;
    }
    const std::string fate = q.get_text("fate");
    std::optional<netsim::Fate> f;
    for (std::size_t i = 0; i < netsim::kFateCount; ++i)
      if (netsim::kFateNames[i] == fate) f = static_cast<netsim::Fate>(i);
    if (!f) throw std::invalid_argument(db_path + ": messages.fate '" + fate + "' is not a fate of this dmpcsim's");
    netsim::RecordedFate rf;
    switch (*f) {
      case netsim::Fate::delivered: {
        rf.loss = netsim::Fate::delivered;
        const auto end = tx_end.find(id);
        if (end == tx_end.end())
          throw std::invalid_argument(db_path + ": message " + std::to_string(id) + " delivered but never broadcast");
        rf.latency = Time::from_ns(q.get_int("t_recv_ns")) - end->second;
        break;
      }
      case netsim::Fate::random_loss:
      case netsim::Fate::burst_loss: rf.loss = *f; break;
      case netsim::Fate::decode_error: continue;  // decided by the receiver; the 'delivered' row stands
      default: break;  // decided by a deterministic stage: nothing random to impose
    }
    fates_[{static_cast<int>(src), static_cast<int>(q.get_int("dst")), static_cast<std::uint32_t>(q.get_int("kind")),
            static_cast<std::uint32_t>(q.get_int("cycle")), static_cast<std::uint32_t>(q.get_int("iteration"))}] = rf;
  }
}

std::optional<netsim::RecordedFate> RecordedNetwork::do_lookup(netsim::NodeId src, netsim::NodeId dst,
                                                               netsim::MessageMeta m) const {
  auto it = fates_.find({src, dst, m.kind, m.cycle, m.iteration});
  if (it == fates_.end()) return std::nullopt;
  return it->second;
}

std::optional<std::uint64_t> RecordedNetwork::do_recorded_key(netsim::NodeId src, netsim::MessageMeta m) const {
  auto it = keys_.find({src, m.kind, m.cycle, m.iteration});
  if (it == keys_.end() || it->second == kNoKey) return std::nullopt;
  return it->second;
}

}  // namespace dmpc::study
