// What the event log records about a run besides its events: the run metadata and the
// field grid of its curve.
#include <algorithm>
#include <cctype>

#include "dmpc/replay/replay.hpp"
#include "dmpc/run/wiring.hpp"
#include "wire.pb.h"

namespace dmpc::study {

eventlog::EventLogWriter::FieldGrid field_grid(const RunConfig& rc, const RunResult& r, int n) {
  double xmin = r.extent.x0, xmax = r.extent.x1, ymin = r.extent.y0, ymax = r.extent.y1;
  for (const auto& p : rc.start) {
    xmin = std::min(xmin, p.x());
    xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
  if (xmin > xmax) xmin = ymin = -1, xmax = ymax = 1;
  const double margin = std::max(0.5, 0.15 * std::max(xmax - xmin, ymax - ymin));
  xmin -= margin, xmax += margin, ymin -= margin, ymax += margin;
  eventlog::EventLogWriter::FieldGrid g;
  g.nx = g.ny = n;
  g.x0 = xmin;
  g.y0 = ymin;
  g.dx = (xmax - xmin) / (n - 1);
  g.dy = (ymax - ymin) / (n - 1);
  const auto curve = make_curve(rc);
  g.values.reserve(static_cast<std::size_t>(n * n));
  for (int iy = 0; iy < n; ++iy)
    for (int ix = 0; ix < n; ++ix) g.values.push_back(curve->phi(agents::Vec2(g.x0 + ix * g.dx, g.y0 + iy * g.dy)));
  return g;
}

eventlog::RunInfo run_info(const RunConfig& rc) {
  eventlog::RunInfo info;
  info.scenario_name = rc.name;
  info.scenario_text = rc.scenario_text;
  info.seed = rc.seed;
  for (const auto& p : rc.start) info.robots.emplace_back(p.x(), p.y());
  info.robot_radius = rc.robot_radius;
  const auto* d = wire::Envelope::Kind_descriptor();
  for (int i = 0; i < d->value_count(); ++i) {
    std::string n = d->value(i)->name();
    for (auto& ch : n) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    info.message_kinds.emplace_back(d->value(i)->number(), n);
  }
  for (const auto f : netsim::kFateNames) info.fates.emplace_back(f);
  return info;
}

}  // namespace dmpc::study
