// Traffic-only runs: the ns-3 peer's workload file, and a Medium with a radio driven by it
// (traffic.hpp).
#include "dmpc/netsim/traffic.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "dmpc/core/rng.hpp"
#include "dmpc/core/simulation.hpp"

namespace dmpc::netsim {

namespace {

[[noreturn]] void fail(const std::string& name, std::size_t line, const std::string& what) {
  throw std::invalid_argument(name + ":" + std::to_string(line) + ": " + what);
}

// ns-3's Seconds(double): the nearest nanosecond.
std::int64_t to_ns(double s) { return std::llround(s * 1e9); }
// The largest duration, offset or period a workload may give (11.6 days): times in
// integer nanoseconds stay far below 2^63 whatever the arithmetic on them.
constexpr double kMaxSeconds = 1e6;
// The largest coordinate a workload may give: distances stay finite.
constexpr double kMaxMetres = 1e6;

// One value of a line; refuses text that does not parse as a whole number or decimal.
template <class T>
T field(std::istringstream& ls, const std::string& name, std::size_t line, const char* what) {
  std::string tok;
  if (!(ls >> tok)) fail(name, line, std::string("missing ") + what);
  std::istringstream ts(tok);
  T v{};
  if (!(ts >> v) || ts.peek() != std::char_traits<char>::eof())
    fail(name, line, std::string(what) + " '" + tok + "' is not a number");
  if constexpr (std::is_floating_point_v<T>)
    if (!std::isfinite(v)) fail(name, line, std::string(what) + " '" + tok + "' is not finite");
  return v;
}

void no_more(std::istringstream& ls, const std::string& name, std::size_t line) {
  std::string extra;
  if (ls >> extra) fail(name, line, "unexpected field '" + extra + "'");
}

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Counts every receiver decision per (sender, receiver, fate), from the msg.rx records the
// medium traces (node = sender, peer = receiver, cause = the fate's name), and forwards
// every record to `next`.
class PairCounter final : public TraceSink {
 public:
  PairCounter(std::size_t n, TraceSink* next) : n_(n), counts_(n * n), next_(next) {}
  const std::array<std::uint64_t, kFateCount>& at(std::size_t s, std::size_t r) const { return counts_[s * n_ + r]; }

 private:
  void do_record(const TraceRecord& r) override {
    if (next_) next_->record(r);
    if (r.kind != "msg.rx") return;
    const std::size_t f = fate_index(r.cause);
    ++counts_[static_cast<std::size_t>(r.node) * n_ + static_cast<std::size_t>(r.peer)][f];
  }
  std::size_t fate_index(std::string_view cause) {
    // The cause is one of kFateNames' views: remember the last one seen (most are
    // 'delivered'), compare by content otherwise.
    if (cause.data() == last_.data() && cause.size() == last_.size()) return last_index_;
    for (std::size_t i = 0; i < kFateCount; ++i)
      if (kFateNames[i] == cause) {
        last_ = cause;
        last_index_ = i;
        return i;
      }
    throw std::logic_error("msg.rx with unknown fate '" + std::string(cause) + "'");
  }
  std::size_t n_;
  std::vector<std::array<std::uint64_t, kFateCount>> counts_;
  TraceSink* next_;
  std::string_view last_;
  std::size_t last_index_ = 0;
};

struct Discard final : Receiver {
  void on_receive(const Delivery&) override {}
};

}  // namespace

Workload parse_workload(std::string_view text, const std::string& name) {
  Workload w;
  w.name = name;
  bool have_t = false, have_b = false, have_arrivals = false;
  std::istringstream in{std::string(text)};
  std::string raw;
  std::size_t line = 0;
  while (std::getline(in, raw)) {
    ++line;
    std::istringstream ls(raw.substr(0, raw.find('#')));
    std::string key;
    if (!(ls >> key)) continue;
    if (key == "duration_s" || key == "mpdu_bytes") {
      if (!w.nodes.empty()) fail(name, line, key + " after the first node line (headers come first)");
      if (key == "duration_s") {
        if (have_t) fail(name, line, "duration_s given twice");
        const double t = field<double>(ls, name, line, "duration_s");
        if (!(t > 0)) fail(name, line, "duration_s must be > 0");
        if (t > kMaxSeconds) fail(name, line, "duration_s must be at most 1e6 s");
        w.duration = Time::from_ns(to_ns(t));
        have_t = true;
      } else {
        if (have_b) fail(name, line, "mpdu_bytes given twice");
        const long long b = field<long long>(ls, name, line, "mpdu_bytes");
        // ns3_wifi.cc: the payload carries the sender id and a sequence number (12 bytes)
        if (b < 48 || b > 2304) fail(name, line, "mpdu_bytes must be between 48 and 2304");
        w.mpdu_bytes = static_cast<std::uint32_t>(b);
        have_b = true;
      }
      no_more(ls, name, line);
    } else if (key == "arrivals") {
      if (!w.nodes.empty()) fail(name, line, "arrivals after the first node line (headers come first)");
      if (have_arrivals) fail(name, line, "arrivals given twice");
      std::string kind;
      if (!(ls >> kind)) fail(name, line, "arrivals: missing periodic or poisson");
      if (kind != "periodic" && kind != "poisson") fail(name, line, "arrivals '" + kind + "': must be periodic or poisson");
      w.poisson = kind == "poisson";
      have_arrivals = true;
      no_more(ls, name, line);
    } else if (key == "node") {
      if (!have_t || !have_b) fail(name, line, "node line before duration_s and mpdu_bytes");
      const long long id = field<long long>(ls, name, line, "node id");
      if (id != static_cast<long long>(w.nodes.size()))
        fail(name, line, "node id " + std::to_string(id) + ", expected " + std::to_string(w.nodes.size()) + " (ids 0..n-1 in order)");
      TrafficNode nd;
      nd.pos.x = field<double>(ls, name, line, "x_m");
      nd.pos.y = field<double>(ls, name, line, "y_m");
      // Distances between nodes must stay finite (1e308 - -1e308 is not).
      if (!(std::abs(nd.pos.x) <= kMaxMetres)) fail(name, line, "x_m must be within +-1e6 m");
      if (!(std::abs(nd.pos.y) <= kMaxMetres)) fail(name, line, "y_m must be within +-1e6 m");
      const double off = field<double>(ls, name, line, "offset_s");
      const double per = field<double>(ls, name, line, "period_s");
      no_more(ls, name, line);
      if (off < 0) fail(name, line, "offset_s must be >= 0");
      if (per < 0) fail(name, line, "period_s must be >= 0 (0: never sends)");
      // Integer nanoseconds must hold every time a run computes (offset + gaps, below 2^63).
      if (off > kMaxSeconds) fail(name, line, "offset_s must be at most 1e6 s");
      if (per > kMaxSeconds) fail(name, line, "period_s must be at most 1e6 s");
      nd.offset = Time::from_ns(to_ns(off));
      nd.period = Duration::nanoseconds(to_ns(per));
      if (per > 0 && nd.period.ns() == 0) fail(name, line, "period_s is below 1 ns");
      w.nodes.push_back(nd);
    } else {
      fail(name, line, "unknown directive '" + key + "' (duration_s, mpdu_bytes, arrivals, node)");
    }
  }
  if (!have_t || !have_b || w.nodes.empty()) throw std::invalid_argument(name + ": needs duration_s, mpdu_bytes and node lines");
  return w;
}

Workload read_workload(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return parse_workload(s.str(), path);
}

MediumConfig ns3_medium_config(std::uint32_t mpdu_bytes, std::uint64_t seed) {
  (void)mpdu_bytes;  // the payload is mpdu_bytes - mac_overhead_bytes; the overhead is fixed
  MediumConfig c;
  c.seed = seed;
  // Every node is a candidate: the air decides. The grid's cell is the trace radius, so
  // keep it finite (1000 km is far beyond any workload).
  c.range.range = 1e6;
  RadioConfig& r = c.radio;
  r.mac = MacKind::dcf;
  r.standard = nullptr;  // 802.11a
  r.rate_bps = 6'000'000;
  r.phy = phy::PhyConfig{};  // ns-3's defaults: 16.0206 dBm, -101 / -82 / -62 dBm, 4 dB preamble SNR, no capture
  r.phy.tx_power_dbm = 16.0206;
  r.phy.rule = phy::DecisionRule::error_model;
  r.phy.cca_after_detection = true;  // ns-3: the MAC hears of a Wi-Fi frame at the end of its 4 us preamble window
  r.path_loss = PathLossKind::log_distance;
  r.exponent = 3.0;
  r.reference_distance_m = 1.0;
  r.reference_loss_db = 46.6777;
  r.shadowing_sigma_db = 0;
  r.fading = FadingKind::none;
  r.error_model = ErrorModelKind::table;
  r.mac_overhead_bytes = 36;  // MAC header 24 + LLC/SNAP 8 + FCS 4: the MPDU is payload + 36
  r.dcf = mac::DcfConfig{};
  r.dcf.cw = 15;
  r.dcf.eifs = true;
  r.dcf.rule = mac::AccessRule::ns3;
  r.dcf.counting = mac::SlotCounting::dcf;  // non-QoS Txop
  r.dcf.queue_limit = 500;                  // WifiMacQueue MaxSize 500p
  return c;
}

TrafficResult run_traffic(const Workload& w, const TrafficOptions& opt) {
  const double c0 = cpu_now();
  const std::size_t n = w.nodes.size();
  Simulation sim;
  PairCounter counter(n, opt.trace);
  MediumConfig mc = ns3_medium_config(w.mpdu_bytes, opt.seed);
  mc.radio.phy.cca_after_detection = opt.cca_after_detection;
  mc.radio.interference_cutoff_db = opt.interference_cutoff_db;
  mc.radio.sample_period = Duration::from_seconds(0.1);  // channel.sample every 100 ms of the workload
  mc.radio.sample_until = w.duration;
  Medium medium(sim, mc, counter);
  std::vector<Discard> boxes(n);
  for (std::size_t i = 0; i < n; ++i) medium.add_node(w.nodes[i].pos, boxes[i]);
  const Bytes payload = std::make_shared<const std::string>(w.mpdu_bytes - medium.config().radio.mac_overhead_bytes, 'x');

  std::vector<std::uint64_t> sent(n, 0);
  // Each sender is one self-rescheduling event, as ns3_wifi.cc's Send: the next send is
  // now + period while it is before T.
  struct Sender {
    Simulation* sim;
    Medium* medium;
    const Bytes* payload;
    std::uint64_t* sent;
    NodeId id;
    Duration period;
    Time end;
    bool poisson;
    RngStream gaps;  // poisson: draw k is the k-th gap
    // The next send after `from`, if it is before the end. An exponential gap can be any
    // size: it is compared with the time left as a double before it becomes nanoseconds.
    std::optional<Time> after(Time from) {
      if (!poisson) {
        const Time next = from + period;
        return next < end ? std::optional(next) : std::nullopt;
      }
      const double g = gaps.exponential(static_cast<double>(period.ns()));
      if (!(g < static_cast<double>((end - from).ns()))) return std::nullopt;
      const Time next = from + Duration::nanoseconds(std::llround(g));
      return next < end ? std::optional(next) : std::nullopt;
    }
    static void fire(void* p, bool run) {
      auto* s = static_cast<Sender*>(p);
      if (!run) return;
      s->medium->broadcast(s->id, *s->payload, {});
      ++*s->sent;
      if (const auto next = s->after(s->sim->now())) s->sim->schedule_at(*next, Action{&Sender::fire, s});
    }
  };
  std::vector<Sender> senders;
  senders.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const TrafficNode& nd = w.nodes[i];
    senders.push_back(Sender{&sim, &medium, &payload, &sent[i], static_cast<NodeId>(i), nd.period, w.duration, w.poisson,
                             RngStream(opt.seed, stream_key("traffic.poisson", i))});
    Sender& s = senders.back();
    if (nd.period.ns() <= 0 || nd.offset >= w.duration) continue;
    const std::optional<Time> first = w.poisson ? s.after(nd.offset) : std::optional(nd.offset);
    if (first) sim.schedule_at(*first, Action{&Sender::fire, &s});
  }

  const double c1 = cpu_now();
  const auto w0 = std::chrono::steady_clock::now();
  sim.run_until(w.duration + opt.drain);
  const auto w1 = std::chrono::steady_clock::now();
  const double c2 = cpu_now();

  TrafficResult r;
  r.nodes = n;
  r.events = sim.events_executed();
  r.setup_cpu_s = c1 - c0;
  r.run_cpu_s = c2 - c1;
  r.run_wall_s = std::chrono::duration<double>(w1 - w0).count();
  r.radio = medium.radio()->stats();
  for (std::size_t s = 0; s < n; ++s) r.frames += sent[s];
  for (std::size_t s = 0; s < n; ++s)
    for (std::size_t d = 0; d < n; ++d) {
      if (s == d) continue;
      TrafficPair p;
      p.src = static_cast<NodeId>(s);
      p.dst = static_cast<NodeId>(d);
      p.distance_m = distance(w.nodes[s].pos, w.nodes[d].pos);
      p.rx_dbm = medium.radio()->mean_rx_dbm(p.distance_m);
      p.in_reach = p.rx_dbm >= opt.reach_dbm;
      p.sent = sent[s];
      p.fate = counter.at(s, d);
      for (std::size_t f = 0; f < kFateCount; ++f) {
        r.fate_all[f] += p.fate[f];
        if (p.in_reach) r.fate_in_reach[f] += p.fate[f];
      }
      if (p.in_reach) {
        r.expected += p.sent;
        r.delivered += p.delivered();
      }
      r.pairs.push_back(p);
    }
  r.delivery_ratio = r.expected ? static_cast<double>(r.delivered) / static_cast<double>(r.expected) : 0.0;
  // Reach distance by bisection on the (monotone) mean power.
  double lo = 0, hi = 1;
  while (medium.radio()->mean_rx_dbm(hi) >= opt.reach_dbm && hi < 1e7) hi *= 2;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (medium.radio()->mean_rx_dbm(mid) >= opt.reach_dbm ? lo : hi) = mid;
  }
  r.reach_m = lo;
  return r;
}

}  // namespace dmpc::netsim
