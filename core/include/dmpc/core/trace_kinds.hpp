#pragma once
// The trace kinds: every kind of TraceRecord the simulation emits, declared once, with
// the name and unit of each of its fields, the TraceRecord slot the field travels in, and
// the event-log table that stores the kind (docs/EVENTLOG.md, "Adding a trace kind").
//
// A kind is a struct with named fields, its name (kName), its table (kTable) and its field
// table (kFields: {name, unit, slot, member, column}). Writers build records with
// to_record(kind, t) and readers read them with from<Kind>(record); neither names a slot.
// The field table is the only place where a field's position is written, so that the
// writers, the readers, the log's typed columns and the documentation cannot drift apart.
//
// Invariants:
//   * TraceRecord keeps its layout and meaning: a kind only names its slots, so the
//     fingerprint of a stream is unchanged by this header.
//   * A slot a kind does not declare keeps its "none" value (node/peer -1, a..d 0, cause
//     and blob empty, no v, wall -1). An optional field that is absent is "none" too: a v
//     slot beyond nv, or a wall time below 0.
//   * to_record() sets nv to one past the highest v slot written, and from() reads a v slot
//     at or beyond nv as absent (0 for a plain double).
//   * fits(kind, r): r is exactly what to_record(from(r)) rebuilds (doubles compared bit
//     for bit), so a table holding the declared fields holds the record without loss.
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>

#include "dmpc/core/trace.hpp"

namespace dmpc::trace {

// Where a field travels in a TraceRecord.
enum class Slot : std::uint8_t { node, peer, a, b, c, d, cause, v0, v1, v2, v3, v4, v5, wall, blob };

// The event-log table that stores a kind's records when they fit it; a record that does
// not fit its table (a field the table has no column for, a NaN) goes whole to records.
//   records     every field in its slot's column (robot, peer, a, b, c, d, detail, v0..v5)
//   broadcasts  msg.tx, one row per broadcast
//   receptions  msg.rx: the decisions of a broadcast (broadcasts.decisions) or arrivals
//   states      plant.step
//   admm        admm.iter
// A kind may also be indexed in a second table (Topology: the table topology).
enum class LogTable : std::uint8_t { records, broadcasts, receptions, states, admm, topology, none };

template <class K>
using Member = std::variant<std::int32_t K::*, std::int64_t K::*, double K::*, std::optional<double> K::*,
                            std::string_view K::*, MessageLabel K::*, Time K::*>;

template <class K>
struct Field {
  std::string_view name;    // the field's name, as in the struct
  std::string_view unit;    // SI unit; "" for ids, counts, codes, labels and dimensionless values
  Slot slot;                // where it travels in a TraceRecord
  Member<K> member;         // the struct's member
  // Its column(s) in the kind's own table (msg.*: in the view messages; Topology: in the
  // table topology); "" for a kind stored only in records, slot by slot.
  std::string_view column;
};

// ---------------------------------------------------------------------------------------
// The kinds. Robot ids are node ids (agents adds robots to the medium in id order).

// A broadcast, once per message (netsim Medium).
struct MsgTx {
  static constexpr std::string_view kName = "msg.tx";
  static constexpr LogTable kTable = LogTable::broadcasts, kAlso = LogTable::none;
  std::int32_t src = -1;
  std::int64_t id = 0;          // message id: 1, 2, ... in send order
  MessageLabel label;           // message kind, cycle, iteration
  std::int64_t size_bytes = 0;
  std::string_view payload;     // the encoding; valid only during record()
  static constexpr std::array<Field<MsgTx>, 5> kFields{{
      {"src", "", Slot::node, &MsgTx::src, "src"},
      {"id", "", Slot::a, &MsgTx::id, "id"},
      {"label", "", Slot::b, &MsgTx::label, "kind, cycle, iteration"},
      {"size_bytes", "B", Slot::c, &MsgTx::size_bytes, "size_bytes"},
      {"payload", "", Slot::blob, &MsgTx::payload, "payload"},
  }};
};

// A receiver decision on a broadcast, once per receiver within the trace radius.
struct MsgRx {
  static constexpr std::string_view kName = "msg.rx";
  static constexpr LogTable kTable = LogTable::receptions, kAlso = LogTable::none;
  std::int32_t src = -1, dst = -1;
  std::int64_t id = 0;
  MessageLabel label;
  std::int64_t size_bytes = 0;
  Time t_sent;
  std::string_view fate;          // delivered, out_of_range, random_loss, ... (see the fates table)
  std::optional<double> delay_s;  // the network's delay, if delivered
  static constexpr std::array<Field<MsgRx>, 8> kFields{{
      {"src", "", Slot::node, &MsgRx::src, "src"},
      {"dst", "", Slot::peer, &MsgRx::dst, "dst"},
      {"id", "", Slot::a, &MsgRx::id, "id"},
      {"label", "", Slot::b, &MsgRx::label, "kind, cycle, iteration"},
      {"size_bytes", "B", Slot::c, &MsgRx::size_bytes, "size_bytes"},
      {"t_sent", "ns", Slot::d, &MsgRx::t_sent, "t_sent_ns"},
      {"fate", "", Slot::cause, &MsgRx::fate, "fate"},
      {"delay_s", "s", Slot::v0, &MsgRx::delay_s, "delay_s"},
  }};
};

// The plant, sampled at every step (each MPC period, and when theta changes mid-period).
struct PlantStep {
  static constexpr std::string_view kName = "plant.step";
  static constexpr LogTable kTable = LogTable::states, kAlso = LogTable::none;
  std::int32_t robot = -1;
  double x = 0, y = 0;            // position
  double theta1 = 0, theta2 = 0;  // the applied theta (gains of the vector field's unit vectors)
  double phi = 0;                 // phi(x, y): 0 on the curve
  static constexpr std::array<Field<PlantStep>, 6> kFields{{
      {"robot", "", Slot::node, &PlantStep::robot, "robot"},
      {"x", "m", Slot::v0, &PlantStep::x, "x_m"},
      {"y", "m", Slot::v1, &PlantStep::y, "y_m"},
      {"theta1", "m/s", Slot::v2, &PlantStep::theta1, "theta1_m_s"},
      {"theta2", "m/s", Slot::v3, &PlantStep::theta2, "theta2_m_s"},
      {"phi", "", Slot::v4, &PlantStep::phi, "phi"},
  }};
};

// A robot starts an MPC cycle with its neighbour set.
struct CycleBegin {
  static constexpr std::string_view kName = "cycle.begin";
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::none;
  std::int32_t robot = -1;
  std::int64_t cycle = 0;
  std::int64_t neighbours = 0;
  static constexpr std::array<Field<CycleBegin>, 3> kFields{{
      {"robot", "", Slot::node, &CycleBegin::robot, ""},
      {"cycle", "", Slot::a, &CycleBegin::cycle, ""},
      {"neighbours", "", Slot::b, &CycleBegin::neighbours, ""},
  }};
};

// A robot completed an ADMM iteration.
struct AdmmIter {
  static constexpr std::string_view kName = "admm.iter";
  static constexpr LogTable kTable = LogTable::admm, kAlso = LogTable::none;
  std::int32_t robot = -1;
  std::int64_t cycle = 0, iteration = 0;
  std::int64_t solver_iterations = 0;
  double primal_residual = 0, dual_residual = 0;  // in theta's unit
  double cost = 0;
  std::int64_t status = 0;               // agents::SolveStatus: 0 optimal, 1 max_iterations, ...
  std::optional<double> solve_time_s;    // measured wall time: never part of the fingerprint
  static constexpr std::array<Field<AdmmIter>, 9> kFields{{
      {"robot", "", Slot::node, &AdmmIter::robot, "robot"},
      {"cycle", "", Slot::a, &AdmmIter::cycle, "cycle"},
      {"iteration", "", Slot::b, &AdmmIter::iteration, "iteration"},
      {"solver_iterations", "", Slot::c, &AdmmIter::solver_iterations, "solver_iterations"},
      {"primal_residual", "m/s", Slot::v0, &AdmmIter::primal_residual, "primal_residual_m_s"},
      {"dual_residual", "m/s", Slot::v1, &AdmmIter::dual_residual, "dual_residual_m_s"},
      {"cost", "", Slot::v2, &AdmmIter::cost, "cost"},
      {"status", "", Slot::v3, &AdmmIter::status, "status"},
      {"solve_time_s", "s", Slot::wall, &AdmmIter::solve_time_s, "solve_time_s"},
  }};
};

// A robot applies theta at the end of a cycle.
struct ThetaApply {
  static constexpr std::string_view kName = "theta.apply";
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::none;
  std::int32_t robot = -1;
  std::int64_t cycle = 0;
  std::int64_t iterations = 0;  // ADMM iterations completed in the cycle
  double theta1 = 0, theta2 = 0;
  static constexpr std::array<Field<ThetaApply>, 5> kFields{{
      {"robot", "", Slot::node, &ThetaApply::robot, ""},
      {"cycle", "", Slot::a, &ThetaApply::cycle, ""},
      {"iterations", "", Slot::b, &ThetaApply::iterations, ""},
      {"theta1", "m/s", Slot::v0, &ThetaApply::theta1, ""},
      {"theta2", "m/s", Slot::v1, &ThetaApply::theta2, ""},
  }};
};

// A robot ended a cycle's ADMM iterations, once per cycle.begin, and why (the reason by
// name, one of cycle_end::kReasons). Its time is when the iterations ended: theta is
// applied at that instant, unless the robot crashed.
namespace cycle_end {
inline constexpr std::string_view n_max = "n_max";                       // it completed n_max iterations
inline constexpr std::string_view solve_overrun = "solve_overrun";       // a solve's compute delay reached the
                                                                         // cycle's end: that iteration was abandoned
inline constexpr std::string_view window_update = "window_exhausted_update";  // the wait for updates reached the end
inline constexpr std::string_view window_z = "window_exhausted_z";            // the wait for z values reached the end
inline constexpr std::string_view window_beacon = "window_exhausted_beacon";  // the beacon window did: no iteration began
inline constexpr std::string_view crashed = "crashed";                   // it crashed (no theta is applied)
inline constexpr std::string_view converged = "converged";  // stopped on residuals before n_max (docs/ADMM.md)
inline constexpr std::array<std::string_view, 7> kReasons{n_max, solve_overrun, window_update, window_z, window_beacon, crashed,
                                                          converged};
}  // namespace cycle_end

struct CycleEnd {
  static constexpr std::string_view kName = "cycle.end";
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::none;
  std::int32_t robot = -1;
  std::int64_t cycle = 0;
  std::int64_t iterations = 0;  // ADMM iterations completed in the cycle
  std::string_view reason;      // one of cycle_end::kReasons
  static constexpr std::array<Field<CycleEnd>, 4> kFields{{
      {"robot", "", Slot::node, &CycleEnd::robot, ""},
      {"cycle", "", Slot::a, &CycleEnd::cycle, ""},
      {"iterations", "", Slot::b, &CycleEnd::iterations, ""},
      {"reason", "", Slot::cause, &CycleEnd::reason, ""},
  }};
};

// A robot discarded a message of a past cycle.
struct MsgStale {
  static constexpr std::string_view kName = "msg.stale";
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::none;
  std::int32_t robot = -1;   // the receiver
  std::int32_t sender = -1;
  std::int64_t cycle = 0, iteration = 0;  // of the discarded message
  static constexpr std::array<Field<MsgStale>, 4> kFields{{
      {"robot", "", Slot::node, &MsgStale::robot, ""},
      {"sender", "", Slot::peer, &MsgStale::sender, ""},
      {"cycle", "", Slot::a, &MsgStale::cycle, ""},
      {"iteration", "", Slot::b, &MsgStale::iteration, ""},
  }};
};

// A scripted topology change (the scenario's faults).
struct Topology {
  static constexpr std::string_view kName = "topology";
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::topology;
  std::string_view change;  // link_down, link_up, node_crash, node_restart, partition, heal
  std::int32_t a = -1, b = -1;  // the nodes it concerns (link: from, to; node: a), -1 if none
  static constexpr std::array<Field<Topology>, 3> kFields{{
      {"change", "", Slot::cause, &Topology::change, "kind"},
      {"a", "", Slot::node, &Topology::a, "a"},
      {"b", "", Slot::peer, &Topology::b, "b"},
  }};
};

// A robot crashed (stands still, silent) or restarted (afresh), where it stands.
template <const char* Name>
struct RobotEvent {
  static constexpr std::string_view kName = Name;
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::none;
  std::int32_t robot = -1;
  double x = 0, y = 0;
  static constexpr std::array<Field<RobotEvent>, 3> kFields{{
      {"robot", "", Slot::node, &RobotEvent::robot, ""},
      {"x", "m", Slot::v0, &RobotEvent::x, ""},
      {"y", "m", Slot::v1, &RobotEvent::y, ""},
  }};
};
inline constexpr char kRobotCrash[] = "robot.crash";
inline constexpr char kRobotRestart[] = "robot.restart";
using RobotCrash = RobotEvent<kRobotCrash>;
using RobotRestart = RobotEvent<kRobotRestart>;

// A robot dropped a message before keeping it: of a cycle beyond its inbox window (the
// clock's cycle + agents::kInboxWindowCycles), or arriving while its queue was full
// (inbox_full = 1). Honest traffic never does this (docs/ROBUSTNESS.md).
struct MsgFuture {
  static constexpr std::string_view kName = "msg.future";
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::none;
  std::int32_t robot = -1;   // the receiver
  std::int32_t sender = -1;
  std::int64_t cycle = 0, iteration = 0;  // of the dropped message
  std::int64_t inbox_full = 0;            // 1: dropped because the queue was full
  static constexpr std::array<Field<MsgFuture>, 5> kFields{{
      {"robot", "", Slot::node, &MsgFuture::robot, ""},
      {"sender", "", Slot::peer, &MsgFuture::sender, ""},
      {"cycle", "", Slot::a, &MsgFuture::cycle, ""},
      {"iteration", "", Slot::b, &MsgFuture::iteration, ""},
      {"inbox_full", "", Slot::c, &MsgFuture::inbox_full, ""},
  }};
};

// A frame left the shared radio channel (netsim RadioChannel, mac dcf or tdma), at the end
// of its airtime (the record's time). Level 'full' only: at 'states' the frames are
// summed in channel.sample instead.
struct AirFrame {
  static constexpr std::string_view kName = "air.frame";
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::none;
  std::int32_t src = -1;
  std::int64_t id = 0;            // the message (msg.tx id)
  MessageLabel label;             // its kind, cycle, iteration
  Time start;                     // on the air from start to the record's time
  std::int64_t bytes_on_air = 0;  // the MPDU: the message, the MAC header and the FCS
  double backoff_slots = 0;       // the backoff slots it waited out (0: immediate access or TDMA)
  double reached = 0;             // nodes its signal reached (within the interference radius, up)
  double lost_to_traffic = 0;     // neighbours that lost it to collision or preamble_missed
  static constexpr std::array<Field<AirFrame>, 8> kFields{{
      {"src", "", Slot::node, &AirFrame::src, ""},
      {"id", "", Slot::a, &AirFrame::id, ""},
      {"label", "", Slot::b, &AirFrame::label, ""},
      {"start", "ns", Slot::c, &AirFrame::start, ""},
      {"bytes_on_air", "B", Slot::d, &AirFrame::bytes_on_air, ""},
      {"backoff_slots", "", Slot::v0, &AirFrame::backoff_slots, ""},
      {"reached", "", Slot::v1, &AirFrame::reached, ""},
      {"lost_to_traffic", "", Slot::v2, &AirFrame::lost_to_traffic, ""},
  }};
};

// One node's view of the shared radio channel over one sample period (the MPC cycle in a
// run: [cycle dt, (cycle + 1) dt)), recorded at the period's end, node by node.
struct ChannelSample {
  static constexpr std::string_view kName = "channel.sample";
  static constexpr LogTable kTable = LogTable::records, kAlso = LogTable::none;
  std::int32_t node = -1;
  std::int64_t period = 0;            // the period's index (the cycle)
  std::int64_t busy_ns = 0;           // time the node sensed the medium busy (CCA, receiving, sending)
  std::int64_t frames_sent = 0;       // frames it put on the air in the period (counted at their start)
  std::int64_t frames_collided = 0;   // its frames that left the air in the period (counted at their end)
                                      // with a neighbour lost to collision or preamble_missed
  double busy_fraction = 0;           // busy_ns / the period
  double rx_lost_to_traffic = 0;      // frames of neighbours this node lost to collision or preamble_missed
  static constexpr std::array<Field<ChannelSample>, 7> kFields{{
      {"node", "", Slot::node, &ChannelSample::node, ""},
      {"period", "", Slot::a, &ChannelSample::period, ""},
      {"busy_ns", "ns", Slot::b, &ChannelSample::busy_ns, ""},
      {"frames_sent", "", Slot::c, &ChannelSample::frames_sent, ""},
      {"frames_collided", "", Slot::d, &ChannelSample::frames_collided, ""},
      {"busy_fraction", "", Slot::v0, &ChannelSample::busy_fraction, ""},
      {"rx_lost_to_traffic", "", Slot::v1, &ChannelSample::rx_lost_to_traffic, ""},
  }};
};

// Calls f(std::type_identity<K>{}) for every kind, in this order.
template <class F>
constexpr void for_each_kind(F&& f) {
  f(std::type_identity<MsgTx>{});
  f(std::type_identity<MsgRx>{});
  f(std::type_identity<PlantStep>{});
  f(std::type_identity<CycleBegin>{});
  f(std::type_identity<AdmmIter>{});
  f(std::type_identity<ThetaApply>{});
  f(std::type_identity<MsgStale>{});
  f(std::type_identity<Topology>{});
  f(std::type_identity<RobotCrash>{});
  f(std::type_identity<RobotRestart>{});
  f(std::type_identity<MsgFuture>{});
  f(std::type_identity<CycleEnd>{});
  f(std::type_identity<AirFrame>{});
  f(std::type_identity<ChannelSample>{});
}

// The table of a kind by name (records for a kind not declared here).
constexpr LogTable table_of(std::string_view kind) {
  LogTable t = LogTable::records;
  for_each_kind([&]<class K>(std::type_identity<K>) {
    if (kind == K::kName) t = K::kTable;
  });
  return t;
}

// ---------------------------------------------------------------------------------------
// Writing and reading fields by slot. Only these functions know what a slot holds.

namespace detail {
constexpr int v_index(Slot s) { return static_cast<int>(s) - static_cast<int>(Slot::v0); }
constexpr bool is_v(Slot s) { return s >= Slot::v0 && s <= Slot::v5; }

// A double read into an integer field: out of range (or NaN) gives a value that does not
// round-trip, never undefined behaviour.
constexpr std::int64_t to_int(double x) {
  return x >= -9.2e18 && x <= 9.2e18 ? static_cast<std::int64_t>(x) : std::numeric_limits<std::int64_t>::min();
}

template <class V>
constexpr void put(TraceRecord& r, Slot s, const V& v) {
  if constexpr (std::is_same_v<V, std::optional<double>>) {
    if (v) put(r, s, *v);
  } else if constexpr (std::is_same_v<V, MessageLabel>) {
    put(r, s, v.packed());
  } else if constexpr (std::is_same_v<V, Time>) {
    put(r, s, v.ns());
  } else if constexpr (std::is_same_v<V, std::string_view>) {
    (s == Slot::cause ? r.cause : r.blob) = v;
  } else {
    switch (s) {
      case Slot::node: r.node = static_cast<std::int32_t>(v); break;
      case Slot::peer: r.peer = static_cast<std::int32_t>(v); break;
      case Slot::a: r.a = static_cast<std::int64_t>(v); break;
      case Slot::b: r.b = static_cast<std::int64_t>(v); break;
      case Slot::c: r.c = static_cast<std::int64_t>(v); break;
      case Slot::d: r.d = static_cast<std::int64_t>(v); break;
      case Slot::wall: r.wall = static_cast<double>(v); break;
      default: {
        const int i = v_index(s);
        r.v[static_cast<std::size_t>(i)] = static_cast<double>(v);
        r.nv = std::max<std::uint8_t>(r.nv, static_cast<std::uint8_t>(i + 1));
      }
    }
  }
}

template <class V>
constexpr V get(const TraceRecord& r, Slot s) {
  if constexpr (std::is_same_v<V, std::optional<double>>) {
    if (s == Slot::wall) return r.wall >= 0 ? std::optional<double>(r.wall) : std::nullopt;
    return v_index(s) < r.nv ? std::optional<double>(r.v[static_cast<std::size_t>(v_index(s))]) : std::nullopt;
  } else if constexpr (std::is_same_v<V, MessageLabel>) {
    return MessageLabel::unpack(get<std::int64_t>(r, s));
  } else if constexpr (std::is_same_v<V, Time>) {
    return Time::from_ns(get<std::int64_t>(r, s));
  } else if constexpr (std::is_same_v<V, std::string_view>) {
    return s == Slot::cause ? r.cause : r.blob;
  } else {
    double x = 0;
    switch (s) {
      case Slot::node: return static_cast<V>(r.node);
      case Slot::peer: return static_cast<V>(r.peer);
      case Slot::a: return static_cast<V>(r.a);
      case Slot::b: return static_cast<V>(r.b);
      case Slot::c: return static_cast<V>(r.c);
      case Slot::d: return static_cast<V>(r.d);
      case Slot::wall: x = r.wall; break;
      default: x = v_index(s) < r.nv ? r.v[static_cast<std::size_t>(v_index(s))] : 0; break;
    }
    if constexpr (std::is_floating_point_v<V>) return x;
    else return static_cast<V>(to_int(x));
  }
}

template <class K, std::size_t I>
constexpr auto member_of() {
  return std::get<K::kFields[I].member.index()>(K::kFields[I].member);
}

template <class K, std::size_t... I>
constexpr void put_all(TraceRecord& r, const K& k, std::index_sequence<I...>) {
  (put(r, K::kFields[I].slot, k.*member_of<K, I>()), ...);
}

template <class K, std::size_t... I>
constexpr void get_all(const TraceRecord& r, K& k, std::index_sequence<I...>) {
  ((k.*member_of<K, I>() = get<std::remove_reference_t<decltype(k.*member_of<K, I>())>>(r, K::kFields[I].slot)), ...);
}
}  // namespace detail

// The record of `k` at time t.
template <class K>
constexpr TraceRecord to_record(const K& k, Time t) {
  TraceRecord r;
  r.t = t;
  r.kind = K::kName;
  detail::put_all(r, k, std::make_index_sequence<K::kFields.size()>{});
  return r;
}

// The fields of a record of kind K (its kind is not checked: compare r.kind with K::kName).
template <class K>
constexpr K from(const TraceRecord& r) {
  K k;
  detail::get_all(r, k, std::make_index_sequence<K::kFields.size()>{});
  return k;
}

// Two texts have the same bytes: their addresses compared first (a record's kind is
// nearly always its kind's kName itself), texts of 8 to 16 bytes (every fate name, most
// kind names) in two overlapping 8-byte loads, no call; others by std::string_view's ==.
// Inline: the log writer runs it for nearly every record.
inline bool same_text(std::string_view p, std::string_view q) {
  const std::size_t n = p.size();
  if (n != q.size()) return false;
  if (p.data() == q.data()) return true;
  if (n < 8 || n > 16) return p == q;
  const auto load = [](const char* c) {
    std::uint64_t w;
    std::memcpy(&w, c, sizeof w);
    return w;
  };
  return load(p.data()) == load(q.data()) && load(p.data() + n - 8) == load(q.data() + n - 8);
}

// Two records are the same, doubles compared bit for bit (texts and the blob by their
// bytes, their addresses first: a typed round trip gives back a record's own views).
// Inline: the log writer runs it for nearly every record (docs/PERFORMANCE.md, "The event
// log").
inline bool same_bits(const TraceRecord& x, const TraceRecord& y) {
  const auto same_double = [](double p, double q) { return std::bit_cast<std::uint64_t>(p) == std::bit_cast<std::uint64_t>(q); };
  if (x.t != y.t || !same_text(x.kind, y.kind) || x.node != y.node || x.peer != y.peer || x.a != y.a || x.b != y.b ||
      x.c != y.c || x.d != y.d || !same_text(x.cause, y.cause) || x.nv != y.nv || !same_double(x.wall, y.wall))
    return false;
  for (std::size_t i = 0; i < x.nv && i < x.v.size(); ++i)
    if (!same_double(x.v[i], y.v[i])) return false;
  return same_text(x.blob, y.blob);
}

// r is a record of kind K that K's fields hold exactly: to_record(from<K>(r)) == r.
template <class K>
bool fits(const TraceRecord& r) {
  return r.kind == K::kName && same_bits(r, to_record(from<K>(r), r.t));
}

}  // namespace dmpc::trace
