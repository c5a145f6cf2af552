#include "dmpc/agents/robot.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <google/protobuf/arena.h>

#include "dmpc/core/trace_kinds.hpp"

namespace dmpc::agents {

namespace {
void put(wire::Vec2* w, const Vec2& v) {
  w->set_x(v.x());
  w->set_y(v.y());
}
Vec2 get(const wire::Vec2& w) { return {w.x(), w.y()}; }
// Sets the update's entries, reusing the entries (and their Vec2s) of the last one.
void put_entries(wire::Envelope& up, const std::vector<UpdateEntry>& entries) {
  if (entries.empty()) {  // as a fresh envelope without add_entries(): no body
    up.clear_body();
    return;
  }
  auto* pes = up.mutable_update()->mutable_entries();
  while (pes->size() > static_cast<int>(entries.size())) pes->RemoveLast();
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const UpdateEntry& e = entries[i];
    auto* pe = static_cast<int>(i) < pes->size() ? pes->Mutable(static_cast<int>(i)) : pes->Add();
    pe->set_about(static_cast<std::uint32_t>(e.about));
    put(pe->mutable_theta(), e.theta);
    put(pe->mutable_y(), e.y);
  }
}

// Parsing allocates every sub-message (an update of 5 entries: 16 allocations). On this
// thread's arena, emptied before each parse, the first block serves them all. The receivers
// of one broadcast get the same bytes one after the other, so the last parse is kept and
// reused for the same bytes: a parse is a function of the bytes alone.
class ParseArena {
 public:
  ParseArena() : arena_(options(block_, sizeof block_)) {}
  // The parse of `bytes` (nullptr if they do not parse); valid until the next call.
  const wire::Envelope* parse(const std::string& bytes) {
    if (cached_ && bytes == bytes_) return ok_ ? env_ : nullptr;
    arena_.Reset();
    env_ = google::protobuf::Arena::CreateMessage<wire::Envelope>(&arena_);
    ok_ = env_->ParseFromString(bytes);
    cached_ = bytes.size() <= kCachedBytes;  // no copy kept of an outsized message
    if (cached_) bytes_ = bytes;
    return ok_ ? env_ : nullptr;
  }

 private:
  static google::protobuf::ArenaOptions options(char* block, std::size_t size) {
    google::protobuf::ArenaOptions o;
    o.initial_block = block;
    o.initial_block_size = size;
    return o;
  }
  alignas(16) char block_[8192];
  google::protobuf::Arena arena_;
  static constexpr std::size_t kCachedBytes = 4096;
  wire::Envelope* env_ = nullptr;
  bool ok_ = false, cached_ = false;
  std::string bytes_;  // what env_ was parsed from
};
}  // namespace

Robot::Robot(Simulation& sim, netsim::Transport& medium, TraceSink& trace, int id, const Curve& curve,
             const ControllerConfig& cfg, SolverFactory solver, const RobotTiming& timing, Vec2 start)
    : sim_(sim), medium_(medium), trace_(trace), id_(id), curve_(curve), cfg_(cfg), make_solver_(std::move(solver)),
      timing_(timing), ctl_(std::make_unique<RobotController>(id, curve, cfg, make_solver_())),
      node_(medium.add_node({start.x(), start.y()}, *this)), inbox_(sim), x_(start), applied_(cfg.weights.theta_d),
      phi_(curve.phi(start)) {
  if (node_ != id_) throw std::logic_error("Robot: robots must be added to the medium in id order");
  // What a run records per cycle, reserved once (growing by doubling kept up to twice this,
  // and a copy at every growth: at 10 000 robots a few hundred MB).
  const auto cycles = static_cast<std::size_t>(std::clamp(timing_.cycles, 0, 1 << 16));  // longer runs grow
  states_.reserve(cycles + 1);
  stats_.solve_wall_s.reserve(cycles * static_cast<std::size_t>(std::max(cfg_.n_max, 0)));
  stats_.final_residuals.reserve(cycles);
  stats_.iterations_completed.reserve(cycles);
}

namespace {
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}
}  // namespace

// A state or an applied theta that is NaN or infinite ends the run (its process fails, and
// the run with it): nothing computed from it would mean anything, convergence least.
void Robot::fail_non_finite(Time t, const char* what, const std::string& detail) const {
  char at[64];
  std::snprintf(at, sizeof at, "%.6f", t.seconds());
  throw std::runtime_error("robot " + std::to_string(id_) + " went non-finite at t = " + at + " s: " + what +
                           " is not finite (" + detail + ")");
}

template <class Kind>
void Robot::emit(const Kind& k) {
  trace_.record(trace::to_record(k, sim_.now()));
}

void Robot::advance_plant(Time t) {
  const Duration seg = t - plant_t_;
  if (seg.ns() <= 0) return;
  // A full period uses the configured dt in seconds, exactly as the ideal team loop does;
  // a partial one (theta changed mid-period) gets proportionally fewer substeps.
  const bool full = seg == timing_.dt;
  const double len = full ? timing_.dt_s : seg.seconds();
  const int sub = full ? timing_.plant_substeps
                       : std::max(1, static_cast<int>(std::lround(timing_.plant_substeps * len / timing_.dt_s)));
  x_ = integrate_plant(curve_, cfg_.field, timing_.plant_integrator, x_, applied_, len, sub);
  phi_ = curve_.phi(x_);
  if (!std::isfinite(x_.x()) || !std::isfinite(x_.y()) || !std::isfinite(phi_))
    fail_non_finite(t, "its state", "x = (" + num(x_.x()) + ", " + num(x_.y()) + "), phi = " + num(phi_) +
                           " after integrating theta = (" + num(applied_.x()) + ", " + num(applied_.y()) + ")");
  plant_t_ = t;
  medium_.set_position(node_, {x_.x(), x_.y()});
  trace_plant();
}

void Robot::trace_plant() {
  emit(trace::PlantStep{.robot = id_, .x = x_.x(), .y = x_.y(), .theta1 = applied_.x(), .theta2 = applied_.y(), .phi = phi_});
}

void Robot::record_state(Time t) { states_.push_back({t.seconds(), id_, x_, applied_, phi_}); }

// Sending: the three envelopes are members, refilled field by field, so that their
// sub-messages are reused (every field is set each time, so the bytes are those of a fresh
// message). The encoding goes into a buffer that no pending delivery holds any more: on an
// ideal network every delivery is made within broadcast(), and one buffer serves.
void Robot::send(wire::Envelope& env) { transmit(env, encode(env)); }

std::shared_ptr<std::string> Robot::encode(wire::Envelope& env) {
  env.set_schema_version(kSchemaVersion);
  env.set_sender(static_cast<std::uint32_t>(id_));
  constexpr std::size_t kKeptBuffers = 8;
  std::shared_ptr<std::string>* buf = nullptr;
  for (auto& b : tx_bytes_)
    if (b.use_count() == 1) {
      buf = &b;
      break;
    }
  std::shared_ptr<std::string> fresh;
  if (!buf && tx_bytes_.size() < kKeptBuffers) buf = &tx_bytes_.emplace_back(std::make_shared<std::string>());
  if (!buf) buf = &(fresh = std::make_shared<std::string>());
  env.SerializeToString(buf->get());
  return *buf;
}

void Robot::transmit(const wire::Envelope& env, std::shared_ptr<std::string> bytes) {
  medium_.broadcast(node_, std::move(bytes), {static_cast<std::uint32_t>(env.kind()), env.cycle(), env.iteration()});
}

std::shared_ptr<std::string> Robot::encode_update(std::uint32_t k) {
  wire::Envelope& up = tx_update_;
  up.set_kind(wire::Envelope::UPDATE);
  up.set_cycle(cycle_);
  up.set_iteration(k);
  put_entries(up, ctl_->update_entries());
  return encode(up);
}

// The receive path refuses, before anything is kept, what honest robots never send (a
// decode_error) and what lies outside the inbox window (msg.future), so that a robot's
// memory is bounded whatever arrives (docs/ROBUSTNESS.md, "Bounded robots").
void Robot::on_receive(const netsim::Delivery& d) {
  InboxMessage in;
  if (!decode(d, in)) {
    ++stats_.decode_errors;
    medium_.report(d.src, d.dst, d.message_id, d.meta, d.bytes.size(), netsim::Fate::decode_error, d.t_sent);
    return;
  }
  if (crashed_) return;
  const bool beyond = in.cycle > clock_cycle() + kInboxWindowCycles;
  if (beyond || inbox_.size() >= inbox_capacity()) {
    ++stats_.future_messages;
    emit(trace::MsgFuture{.robot = id_, .sender = in.sender, .cycle = in.cycle, .iteration = in.iteration,
                          .inbox_full = beyond ? 0 : 1});
    return;
  }
  inbox_.send(in);
}

// Parses and checks a delivery (a decode_error if it fails) and keeps what absorb needs:
// of an update, only the entry about this robot (contributions() reads no other).
bool Robot::decode(const netsim::Delivery& d, InboxMessage& m) const {
  thread_local ParseArena arena;
  const wire::Envelope* parsed = arena.parse(d.bytes);
  if (!parsed) return false;
  const wire::Envelope& env = *parsed;
  if (env.schema_version() != kSchemaVersion || env.sender() != static_cast<std::uint32_t>(d.src) || !well_formed(env))
    return false;
  m.sender = static_cast<int>(env.sender());
  m.cycle = env.cycle();
  m.iteration = env.iteration();
  switch (env.kind()) {
    case wire::Envelope::BEACON:
      m.kind = InboxMessage::Kind::beacon;
      m.a = get(env.beacon().x());
      m.b = get(env.beacon().theta());
      break;
    case wire::Envelope::UPDATE:
      m.kind = InboxMessage::Kind::update;
      for (const auto& e : env.update().entries())
        if (e.about() == static_cast<std::uint32_t>(id_)) {
          m.about_me = true;
          m.a = get(e.theta());
          m.b = get(e.y());
        }
      break;
    default:  // CONSENSUS: well_formed admits no other kind
      m.kind = InboxMessage::Kind::consensus;
      m.a = get(env.consensus().z());
      break;
  }
  return true;
}

// The cycle that the clock is in: floor(now / dt). A robot's cycle_ is at most this.
std::uint64_t Robot::clock_cycle() const {
  return static_cast<std::uint64_t>(sim_.now().ns() / std::max<std::int64_t>(timing_.dt.ns(), 1));
}

// Messages that may wait in the queue between two collection phases: per sender, a beacon
// and n_max updates and consensus values for each cycle of the window, and as many again
// for late messages of earlier cycles. Honest traffic stays far below it.
std::size_t Robot::inbox_capacity() const {
  const std::size_t team = std::max<std::size_t>(team_size(), 1);
  const std::size_t per_cycle = 1 + 2 * static_cast<std::size_t>(std::max(cfg_.n_max, 1));
  return 2 * team * per_cycle * (kInboxWindowCycles + 1);
}

// What an honest robot sends: a known kind with its body; finite numbers; an iteration
// below n_max; an update naming only team robots, each at most once.
bool Robot::well_formed(const wire::Envelope& env) const {
  const auto finite = [](const wire::Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); };
  const std::size_t team = team_size();
  switch (env.kind()) {
    case wire::Envelope::BEACON:
      return env.has_beacon() && env.iteration() == 0 && finite(env.beacon().x()) && finite(env.beacon().theta());
    case wire::Envelope::UPDATE: {
      if (!env.has_update() || env.iteration() >= static_cast<std::uint32_t>(std::max(cfg_.n_max, 0))) return false;
      const auto& entries = env.update().entries();
      if (static_cast<std::size_t>(entries.size()) > team) return false;
      thread_local std::vector<std::uint32_t> about;
      about.clear();
      for (const auto& e : entries) {
        if (e.about() >= team || !finite(e.theta()) || !finite(e.y())) return false;
        about.push_back(e.about());
      }
      std::sort(about.begin(), about.end());
      return std::adjacent_find(about.begin(), about.end()) == about.end();
    }
    case wire::Envelope::CONSENSUS:
      return env.has_consensus() && env.iteration() < static_cast<std::uint32_t>(std::max(cfg_.n_max, 0)) &&
             finite(env.consensus().z());
    default:
      return false;
  }
}

// The team's size: the scenario's, or (a robot built without it) the medium's nodes. A
// re-driven robot's medium holds only placeholders up to its own id, so it must be given.
std::size_t Robot::team_size() const { return timing_.team ? timing_.team : medium_.nodes(); }

std::size_t Robot::inbox_size() const { return inbox_.size() + cycles_.size(); }

void Robot::absorb(const InboxMessage& m) {
  if (m.cycle < cycle_) {
    ++stats_.stale_messages;
    emit(trace::MsgStale{.robot = id_, .sender = m.sender, .cycle = m.cycle, .iteration = m.iteration});
    return;
  }
  cycles_.absorb(m);
}

// Absorbs messages until `done()` or the deadline. One deadline timer serves the whole
// phase, so it keeps its place in the event queue: with a zero window on an ideal network
// the phase ends after every message sent at this instant *before* the phase began, and
// messages that had arrived by the deadline are still taken.
template <class Pred>
Task<void> Robot::collect_until(Time deadline, Pred done) {
  TimerOp timer(sim_, deadline);
  while (!done()) {
    auto rx = inbox_.receive();
    if (co_await any_of(rx, timer) == 0) {
      absorb(*rx.value());
      continue;
    }
    while (!done()) {
      auto m = inbox_.try_receive();
      if (!m) break;
      absorb(*m);
    }
    break;
  }
}

std::vector<NeighbourInfo> Robot::neighbour_set(int c) {
  for (const NeighbourInfo& info : cycles_.beacons(static_cast<std::uint32_t>(c))) heard_[info.id] = Heard{c, info};
  std::vector<NeighbourInfo> out;
  for (auto it = heard_.begin(); it != heard_.end();) {
    const int age = c - it->second.cycle;
    if (age > static_cast<int>(timing_.neighbor_hold_cycles)) {
      it = heard_.erase(it);
      continue;
    }
    NeighbourInfo n = it->second.info;
    if (age > 0)  // predicted from its last beacon under its last theta
      n.x = integrate_plant(curve_, cfg_.field, timing_.plant_integrator, n.x, n.theta, age * timing_.dt_s,
                            age * timing_.plant_substeps);
    out.push_back(n);
    ++it;
  }
  return out;
}

Duration Robot::compute_delay(double wall_s) const {
  switch (timing_.compute) {
    case ComputeTime::zero: return Duration{};
    case ComputeTime::fixed: return timing_.compute_fixed;
    case ComputeTime::measured: return Duration::from_seconds(wall_s * timing_.compute_factor);
  }
  return Duration{};
}

void Robot::crash() {
  crashed_ = true;
  cycle_live_ = false;
  medium_.set_node_up(node_, false);
  advance_plant(sim_.now());
  applied_ = Vec2::Zero();
  inbox_.clear();
  cycles_.clear();
  heard_.clear();
  emit(trace::RobotCrash{.robot = id_, .x = x_.x(), .y = x_.y()});
}

void Robot::restart() {
  crashed_ = false;
  medium_.set_node_up(node_, true);
  ctl_ = std::make_unique<RobotController>(id_, curve_, cfg_, make_solver_());
  emit(trace::RobotRestart{.robot = id_, .x = x_.x(), .y = x_.y()});
}

// One MPC cycle per period: plant sampled at t0, beacon phase, ADMM iterations, apply.
// A crash at any suspension point ends the cycle's remaining phases.
Task<void> Robot::run() {
  trace_plant();  // the initial state
  for (int c = 0; c < timing_.cycles; ++c) {
    const Time t0 = Time{} + timing_.dt * c;
    const Time t_end = t0 + timing_.dt;
    co_await sim_.sleep_until(t0);
    advance_plant(t0);
    record_state(t0);
    // Yield once at this instant: every robot's plant is sampled at t0 before any robot
    // transmits, so range decisions see the positions at t0, as the beacons say.
    co_await sim_.sleep_for(Duration{});
    if (crashed_) continue;
    // A crash ends the cycle; a restart within it does not revive it: the robot, with its
    // fresh controller, joins at the next cycle's beacon phase.
    cycle_live_ = true;
    cycle_ = static_cast<std::uint32_t>(c);
    cycles_.drop_before(cycle_);
    co_await beacon_phase(t0, t_end);
    if (!cycle_live_) continue;
    begin_cycle(c);
    const CycleOutcome out = co_await iterate(c, t_end);
    if (!cycle_live_) continue;
    apply(c, out);
  }
  co_await sim_.sleep_until(Time{} + timing_.dt * timing_.cycles);
  advance_plant(sim_.now());
  record_state(sim_.now());
}

// Broadcasts (x_i(t0), theta_ii) and collects the neighbours' beacons until the window ends.
Task<void> Robot::beacon_phase(Time t0, Time t_end) {
  wire::Envelope& beacon = tx_beacon_;
  beacon.set_kind(wire::Envelope::BEACON);
  beacon.set_cycle(cycle_);
  put(beacon.mutable_beacon()->mutable_x(), x_);
  put(beacon.mutable_beacon()->mutable_theta(), ctl_->theta_self());
  send(beacon);
  co_await collect_until(std::min(t0 + timing_.beacon_window, t_end), [] { return false; });
}

// Xi_i(c) from the beacons heard (and held), and the controller's cycle set-up.
void Robot::begin_cycle(int c) {
  const std::vector<NeighbourInfo> nbrs = neighbour_set(c);
  xi_.clear();
  for (const auto& n : nbrs) xi_.push_back(n.id);
  cycles_.set_neighbours(xi_);
  ctl_->begin_cycle(x_, nbrs);
  emit(trace::CycleBegin{.robot = id_, .cycle = c, .neighbours = static_cast<std::int64_t>(xi_.size())});
}

// ADMM iterations while time remains before t_end (and n_max is not reached); ends with
// the cycle.end record that says why they ended.
Task<Robot::CycleOutcome> Robot::iterate(int c, Time t_end) {
  CycleOutcome out;
  std::string_view ran_out = trace::cycle_end::window_beacon;  // which phase reached t_end
  for (int k = 0; k < cfg_.n_max && sim_.now() < t_end && cycle_live_; ++k) {
    // The solve is offloaded: it runs with the other robots' solves of this instant, once
    // the instant has no other event, on the run's threads (docs/DETERMINISM.md,
    // "Multi-core runs"). It touches only ctl_; everything else happens after resuming.
    // The update it yields is encoded in the same job (it depends on ctl_ alone).
    SolveResult sr;
    double wall = 0;
    std::shared_ptr<std::string> update;
    co_await sim_.offload(
        [this, &sr, &wall, &update, k] {
          const auto w0 = std::chrono::steady_clock::now();
          sr = ctl_->solve();
          wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
          update = encode_update(static_cast<std::uint32_t>(k));
        },
        ctl_->solver_thread_safe() ? Simulation::On::any_thread : Simulation::On::engine_thread);
    stats_.solve_wall_s.push_back(static_cast<float>(wall));
    stats_.solve_failures += !sr.ok();
    const Duration cd = compute_delay(wall);
    if (cd.ns() > 0) co_await sim_.sleep_for(cd);
    if (sim_.now() >= t_end || !cycle_live_) {  // the solve overran the cycle, or a crash ended it
      ran_out = trace::cycle_end::solve_overrun;
      break;
    }
    const auto uk = static_cast<std::uint32_t>(k);
    co_await exchange_updates(uk, t_end, std::move(update));
    if (!cycle_live_) break;
    const bool updates_ran_out = sim_.now() >= t_end;
    co_await exchange_z(uk, t_end);
    if (!cycle_live_) break;
    if (sim_.now() >= t_end) ran_out = updates_ran_out ? trace::cycle_end::window_update : trace::cycle_end::window_z;
    out.residuals = ctl_->update_duals();
    ++out.iterations;
    emit(trace::AdmmIter{.robot = id_, .cycle = c, .iteration = k, .solver_iterations = sr.iterations,
                         .primal_residual = out.residuals.primal, .dual_residual = out.residuals.dual, .cost = sr.cost,
                         .status = static_cast<std::int64_t>(sr.status), .solve_time_s = wall});
  }
  // n_max reached counts as n_max even if the last iteration ended at t_end.
  const std::string_view reason = !cycle_live_                    ? trace::cycle_end::crashed
                                  : out.iterations >= cfg_.n_max ? trace::cycle_end::n_max
                                                                  : ran_out;
  if (reason == trace::cycle_end::crashed) ++stats_.cycles_crashed;
  else if (reason == trace::cycle_end::n_max) ++stats_.cycles_n_max;
  else if (reason == trace::cycle_end::solve_overrun) ++stats_.solve_overruns;
  else ++stats_.windows_exhausted;
  // Every cycle that began counts, a crashed one too (its iterations completed before the
  // crash are in the log's admm rows and robot_cycles): not only those that applied theta.
  stats_.iterations_completed.push_back(out.iterations);
  if (out.iterations > 0) stats_.final_residuals.push_back(out.residuals);
  emit(trace::CycleEnd{.robot = id_, .cycle = c, .iterations = out.iterations, .reason = reason});
  co_return out;
}

// Broadcasts the update (theta_ij, y_ij) of iteration k and waits for the neighbours'
// updates until all arrived, the update window passed, or t_end.
Task<void> Robot::exchange_updates(std::uint32_t k, Time t_end, std::shared_ptr<std::string> update) {
  transmit(tx_update_, std::move(update));
  co_await collect_until(std::min(sim_.now() + timing_.update_window, t_end),
                         [&] { return cycles_.have_all_updates(cycle_, k); });
}

// Computes z_i from the updates received, broadcasts it, and takes the neighbours' z of
// iteration k as they arrive (until the z window passed, or t_end).
Task<void> Robot::exchange_z(std::uint32_t k, Time t_end) {
  wire::Envelope& ze = tx_consensus_;
  ze.set_kind(wire::Envelope::CONSENSUS);
  ze.set_cycle(cycle_);
  ze.set_iteration(k);
  put(ze.mutable_consensus()->mutable_z(), ctl_->compute_z(contributions(k)));
  send(ze);
  co_await collect_until(std::min(sim_.now() + timing_.z_window, t_end),
                         [&] { return cycles_.have_all_z(cycle_, k); });
  if (!cycle_live_) co_return;
  for (int j : xi_)  // z_j of iteration k; if it is missing the last value stays
    if (const Vec2* z = cycles_.z(cycle_, j, k)) ctl_->set_neighbour_z(j, *z);
}

// Per sender, the latest update of this cycle with iteration <= k (a sender that timed
// out may already be at k + 1; its newer values must not enter z_i^k), its entries about i.
const std::vector<Contribution>& Robot::contributions(std::uint32_t k) {
  contrib_.clear();
  cycles_.contributions(cycle_, k, contrib_);
  return contrib_;
}

// Applies theta at once; the plant integrates the old theta until now.
void Robot::apply(int c, const CycleOutcome& out) {
  advance_plant(sim_.now());
  applied_ = ctl_->applied_theta();
  if (!std::isfinite(applied_.x()) || !std::isfinite(applied_.y()))
    fail_non_finite(sim_.now(), "its applied theta", "theta = (" + num(applied_.x()) + ", " + num(applied_.y()) +
                                                        ") in cycle " + std::to_string(c) + " after " +
                                                        std::to_string(stats_.solve_failures) + " failed solves");
  states_.back().theta = applied_;
  emit(trace::ThetaApply{.robot = id_, .cycle = c, .iterations = out.iterations, .theta1 = applied_.x(), .theta2 = applied_.y()});
}

}  // namespace dmpc::agents
