#include "dmpc/eventlog/spool.hpp"

#include <algorithm>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string_view>
#include <tuple>

namespace dmpc::eventlog {

namespace {

constexpr std::string_view kMagic = "DMPCSPL1";

template <class T>
void put(std::string& b, const T& v) {
  b.append(reinterpret_cast<const char*>(&v), sizeof v);
}
void put_str(std::string& b, std::string_view s) {
  put(b, static_cast<std::uint32_t>(s.size()));
  b.append(s);
}

// A record read back: the labels and the blob owned.
struct Owned {
  TraceRecord r;
  std::string blob;
};

class Reader {
 public:
  Reader(std::string path, std::string bytes) : path_(std::move(path)), b_(std::move(bytes)) {}
  bool done() const { return p_ >= b_.size(); }
  template <class T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, b_.data() + p_, sizeof v);
    p_ += sizeof v;
    return v;
  }
  std::string_view str() {
    const auto n = get<std::uint32_t>();
    need(n);
    std::string_view s(b_.data() + p_, n);
    p_ += n;
    return s;
  }
  void need(std::size_t n) const {
    if (b_.size() - p_ < n) throw std::runtime_error(path_ + ": record spool truncated at byte " + std::to_string(p_));
  }

 private:
  std::string path_, b_;
  std::size_t p_ = kMagic.size();
};

// A record's labels must outlive the run (core/trace.hpp): a log writer keeps them in its
// label table after merge_spools() returned. NOTE: interned for the process's lifetime
// (a few dozen short strings), as the string literals they stand for.
std::string_view intern(std::string_view s) {
  static std::mutex m;
  static auto* labels = new std::set<std::string, std::less<>>();
  const std::lock_guard<std::mutex> lock(m);
  return *labels->emplace(s).first;
}

std::vector<Owned> read_spool(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the record spool");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.compare(0, kMagic.size(), kMagic) != 0) throw std::runtime_error(path + ": not a record spool (no DMPCSPL1 header)");
  Reader rd(path, std::move(bytes));
  std::vector<Owned> out;
  while (!rd.done()) {
    Owned o;
    TraceRecord& r = o.r;
    r.t = Time::from_ns(rd.get<std::int64_t>());
    r.kind = intern(rd.str());
    r.node = rd.get<std::int32_t>();
    r.peer = rd.get<std::int32_t>();
    r.a = rd.get<std::int64_t>();
    r.b = rd.get<std::int64_t>();
    r.c = rd.get<std::int64_t>();
    r.d = rd.get<std::int64_t>();
    r.cause = intern(rd.str());
    r.nv = std::min<std::uint8_t>(rd.get<std::uint8_t>(), 6);
    for (double& v : r.v) v = rd.get<double>();
    r.wall = rd.get<double>();
    o.blob = std::string(rd.str());
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace

SpoolWriter::SpoolWriter(const std::string& path) : path_(path), out_(path, std::ios::binary | std::ios::trunc) {
  if (!out_) throw std::runtime_error(path + ": cannot create the record spool");
  out_.write(kMagic.data(), static_cast<std::streamsize>(kMagic.size()));
}

void SpoolWriter::do_record(const TraceRecord& r) {
  buf_.clear();
  put(buf_, r.t.ns());
  put_str(buf_, r.kind);
  put(buf_, r.node);
  put(buf_, r.peer);
  put(buf_, r.a);
  put(buf_, r.b);
  put(buf_, r.c);
  put(buf_, r.d);
  put_str(buf_, r.cause);
  put(buf_, r.nv);
  for (double v : r.v) put(buf_, v);
  put(buf_, r.wall);
  put_str(buf_, r.blob);
  out_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
}

void SpoolWriter::close() {
  out_.flush();
  if (!out_) throw std::runtime_error(path_ + ": cannot write the record spool");
  out_.close();
}

std::uint64_t merge_spools(const std::vector<std::string>& paths, TraceSink& out) {
  std::vector<std::vector<Owned>> spools;
  for (const auto& p : paths) spools.push_back(read_spool(p));
  using Key = std::tuple<std::int64_t, std::size_t, std::size_t>;  // (t, spool, index)
  std::vector<Key> order;
  std::set<std::int64_t> tx_ids;
  for (std::size_t s = 0; s < spools.size(); ++s)
    for (std::size_t i = 0; i < spools[s].size(); ++i) {
      order.emplace_back(spools[s][i].r.t.ns(), s, i);
      if (spools[s][i].r.kind == "msg.tx") tx_ids.insert(spools[s][i].r.a);
    }
  std::sort(order.begin(), order.end());
  std::uint64_t n = 0;
  std::map<std::int64_t, std::int64_t> renumbered;  // global id -> 1, 2, ... in send order
  auto emit = [&](Owned& o) {
    if (o.r.kind == "msg.tx") renumbered.emplace(o.r.a, static_cast<std::int64_t>(renumbered.size()) + 1);
    if (o.r.kind == "msg.tx" || o.r.kind == "msg.rx") {
      const auto id = renumbered.find(o.r.a);
      // A reception of no broadcast of the team (a hostile datagram's id): id 0, which no
      // broadcast has, so that it can never be taken for a renumbered message 1, 2, ...
      o.r.a = id != renumbered.end() ? id->second : (o.r.kind == "msg.rx" && !tx_ids.count(o.r.a) ? 0 : o.r.a);
    }
    o.r.blob = o.blob;
    out.record(o.r);
    ++n;
  };
  std::set<std::int64_t> sent;
  std::map<std::int64_t, std::vector<Owned*>> waiting;  // msg.rx before its msg.tx (equal times)
  for (const auto& [t, s, i] : order) {
    Owned& o = spools[s][i];
    if (o.r.kind == "msg.rx" && tx_ids.count(o.r.a) && !sent.count(o.r.a)) {
      waiting[o.r.a].push_back(&o);
      continue;
    }
    const std::int64_t global_id = o.r.a;
    emit(o);
    if (o.r.kind != "msg.tx") continue;
    sent.insert(global_id);
    auto w = waiting.find(global_id);
    if (w == waiting.end()) continue;
    for (Owned* x : w->second) emit(*x);
    waiting.erase(w);
  }
  for (auto& [id, list] : waiting)  // a msg.tx later than its msg.rx: only from a broken clock
    for (Owned* x : list) emit(*x);
  return n;
}

}  // namespace dmpc::eventlog
