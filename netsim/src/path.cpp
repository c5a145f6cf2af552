#include "dmpc/netsim/path.hpp"

namespace dmpc::netsim {

Path::Path(const RangeConfig& range, const LossConfig& loss, const LatencyConfig& latency)
    : range_(make_range_gate(range)), loss_(make_loss_model(loss)), latency_(make_latency_model(latency)) {}
Path::Path(Path&&) noexcept = default;
Path& Path::operator=(Path&&) noexcept = default;
Path::~Path() = default;

PathDecision Path::decide(const PathQuery& q) {
  PathDecision d;
  if (!range_->reaches(q.distance, q.key)) d.fate = Fate::out_of_range;
  else if (!q.src_up || !q.dst_up) d.fate = Fate::node_down;
  else if (!q.link_up) d.fate = Fate::link_down;
  else if (q.queue_full) d.fate = Fate::queue_full;
  else {
    std::optional<RecordedFate> rec;
    if (oracle_ && (rec = oracle_->lookup(q.src, q.dst, q.meta)) && rec->loss) {
      d.fate = *rec->loss;
      d.imposed = true;
    } else {
      d.fate = loss_->drops(q.key);
    }
    if (d.fate == Fate::delivered) d.latency = rec && rec->latency ? *rec->latency : latency_->delay(q.key);
  }
  return d;
}

}  // namespace dmpc::netsim
