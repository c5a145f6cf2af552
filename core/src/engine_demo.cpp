// A tiny demonstration of the engine: three processes pass a token around a ring of
// mailboxes; each waits with a timeout and reports what it saw. Deterministic output.
#include <cstdio>
#include <string>
#include <deque>

#include "dmpc/core/mailbox.hpp"
#include "dmpc/core/rng.hpp"
#include "dmpc/core/simulation.hpp"

using namespace dmpc;
using namespace dmpc::literals;

static Task<void> node(Simulation& sim, int id, std::deque<Mailbox<int>>& boxes, std::uint64_t seed) {
  RngStream rng(seed, stream_key("demo.delay", static_cast<std::uint64_t>(id)));
  for (int round = 0; round < 4; ++round) {
    auto msg = co_await boxes[id].receive(30_ms);
    if (!msg) {
      std::printf("t=%7.3f ms  node %d: timed out waiting (round %d)\n", sim.now().seconds() * 1e3, id, round);
      continue;
    }
    std::printf("t=%7.3f ms  node %d: got token %d\n", sim.now().seconds() * 1e3, id, *msg);
    co_await sim.sleep_for(Duration::from_seconds(rng.exponential(5e-3)));
    boxes[(id + 1) % boxes.size()].send(*msg + 1);
  }
}

int main() {
  Simulation sim;
  std::deque<Mailbox<int>> boxes;
  for (int i = 0; i < 3; ++i) boxes.emplace_back(sim);
  for (int i = 0; i < 3; ++i) sim.spawn(node(sim, i, boxes, 42), "node " + std::to_string(i));
  boxes[0].send(1);
  sim.run();
  std::printf("finished at t=%.3f ms after %llu events\n", sim.now().seconds() * 1e3,
              static_cast<unsigned long long>(sim.events_executed()));
}
