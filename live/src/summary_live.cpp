#include "dmpc/live/summary.hpp"

#include <stdexcept>

namespace dmpc::live {

namespace pb = google::protobuf;

void to_summary(const LiveFigures& f, summary::Live& out) {
  out.set_time_scale(f.time_scale);
  out.set_processes(f.processes);
  out.set_datagrams_sent(f.net.datagrams_sent + f.net.raw_sent);
  out.set_datagrams_read(f.net.team_datagrams_read);
  out.set_datagrams_lost(f.real_lost);
  out.set_send_errors(f.net.send_errors);
  out.set_latency_p50_s(f.latency_p50_s);
  out.set_latency_p99_s(f.latency_p99_s);
  out.set_implausible_stamps(f.net.implausible_stamps);
  out.set_robot_cycles(f.cycles);
  out.set_deadline_overruns(f.overruns);
  out.set_max_loop_lag_s(f.max_lag_s);
  // The DecodeErrors fields are the reasons after `none`, by name (kDecodeFailureNames).
  summary::DecodeErrors& d = *out.mutable_decode_errors();
  for (std::size_t i = 1; i < kDecodeFailureCount; ++i) {
    const pb::FieldDescriptor* field = d.GetDescriptor()->FindFieldByName(kDecodeFailureNames[i]);
    if (!field) throw std::logic_error(std::string("proto/summary.proto: DecodeErrors has no field ") + kDecodeFailureNames[i]);
    d.GetReflection()->SetUInt64(&d, field, f.net.refused[i]);
  }
}

summary::Summary live_summary(const LiveResult& r) {
  summary::Summary s = study::to_summary(r.run);
  to_summary(r.live, *s.mutable_live());
  return s;
}

}  // namespace dmpc::live
