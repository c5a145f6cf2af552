// Writes the seed corpus of the wire_receive target (fuzz/corpus/wire_receive/): real
// Envelopes of each kind, framed as that target reads its input (wire_receive.cpp).
//   cmake --build build --target fuzz_make_wire_seeds && build/fuzz/fuzz_make_wire_seeds fuzz/corpus/wire_receive
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "wire.pb.h"

namespace {

using dmpc::wire::Envelope;

struct Message {
  std::uint8_t route, when;
  std::string bytes;
};

void put(dmpc::wire::Vec2* v, double x, double y) {
  v->set_x(x);
  v->set_y(y);
}

Envelope envelope(std::uint32_t sender, std::uint32_t cycle, std::uint32_t iteration, Envelope::Kind kind) {
  Envelope e;
  e.set_schema_version(1);
  e.set_sender(sender);
  e.set_cycle(cycle);
  e.set_iteration(iteration);
  e.set_kind(kind);
  return e;
}
std::string beacon(std::uint32_t sender, std::uint32_t cycle, double x, double y) {
  Envelope e = envelope(sender, cycle, 0, Envelope::BEACON);
  put(e.mutable_beacon()->mutable_x(), x, y);
  put(e.mutable_beacon()->mutable_theta(), 0.5, 0.5);
  return e.SerializeAsString();
}
std::string update(std::uint32_t sender, std::uint32_t cycle, std::uint32_t iteration, std::vector<std::uint32_t> about) {
  Envelope e = envelope(sender, cycle, iteration, Envelope::UPDATE);
  for (std::uint32_t a : about) {
    auto* entry = e.mutable_update()->add_entries();
    entry->set_about(a);
    put(entry->mutable_theta(), 0.4, 0.6);
    put(entry->mutable_y(), 0.01, -0.02);
  }
  return e.SerializeAsString();
}
std::string consensus(std::uint32_t sender, std::uint32_t cycle, std::uint32_t iteration) {
  Envelope e = envelope(sender, cycle, iteration, Envelope::CONSENSUS);
  put(e.mutable_consensus()->mutable_z(), 0.45, 0.55);
  return e.SerializeAsString();
}

// route: receiver = route % 2, the other robot the sender (wire_receive.cpp's team).
std::uint8_t route(int dst, int) { return static_cast<std::uint8_t>(dst); }

void write(const std::string& dir, const std::string& name, const std::vector<Message>& ms) {
  std::string out;
  for (const Message& m : ms) {
    out += static_cast<char>(m.route);
    out += static_cast<char>(m.when);
    out += static_cast<char>(m.bytes.size() & 0xff);
    out += static_cast<char>(m.bytes.size() >> 8);
    out += m.bytes;
  }
  std::ofstream(dir + "/" + name, std::ios::binary) << out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string d = argv[1];
  write(d, "beacon", {{route(0, 1), 16, beacon(1, 1, 4.0, 0.0)}});
  write(d, "update", {{route(1, 0), 17, update(0, 1, 0, {0, 1})}});
  write(d, "consensus", {{route(1, 0), 24, consensus(0, 1, 1)}});
  write(d, "future_cycle", {{route(0, 1), 5, beacon(1, 1000000, 4.0, 0.7)}});
  write(d, "stale", {{route(0, 1), 30, update(1, 0, 0, {0})}});
  std::string bad_version = beacon(1, 1, 4.0, 0.0);
  bad_version[1] = 9;  // schema_version 9
  write(d, "bad_schema", {{route(0, 1), 16, bad_version}});
  write(d, "wrong_sender", {{route(0, 1), 16, beacon(0, 1, 4.0, 0.0)}});
  write(d, "odd_entries", {{route(0, 1), 17, update(1, 1, 1, {0, 0, 7, 4000000000u})}});
  write(d, "mixed", {{route(0, 1), 16, beacon(1, 1, 4.0, 0.1)},
                     {route(0, 1), 17, update(1, 1, 0, {0, 1})},
                     {route(0, 1), 18, consensus(1, 1, 0)},
                     {route(1, 0), 31, consensus(0, 2, 7)}});
  write(d, "garbage", {{route(1, 0), 20, std::string("\xff\xff\xff\xff\x0f\x32\x80", 7)}});
  return 0;
}
