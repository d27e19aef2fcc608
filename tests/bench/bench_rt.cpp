// Throughput of the rt/ hand-offs and the loop's own per-tick cost (jitter is not measured here:
// that is tools/jitter-bench). Single-threaded, so the numbers are the uncontended cost of each
// call on this machine.

#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>

#include "hal/types.hpp"
#include "rt/clock.hpp"
#include "rt/latest_slot.hpp"
#include "rt/periodic_loop.hpp"
#include "rt/spsc_queue.hpp"

namespace cmn::rt {
namespace {

// One push and one pop of a 32-byte command, the worker -> control hand-off.
void BM_SpscPushPop(benchmark::State& state) {
  struct Command {
    std::uint64_t id;
    double a, b, c;
  };
  auto q = std::make_unique<SpscQueue<Command, 64>>();
  Command out{};
  std::uint64_t id = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(q->try_push(Command{++id, 1.0, 2.0, 3.0}));
    benchmark::DoNotOptimize(q->try_pop(out));
  }
  benchmark::DoNotOptimize(out);
}
BENCHMARK(BM_SpscPushPop);

// Publishing and copying out one 16 KiB scan, the lidar reader -> control / worker hand-off.
void BM_LatestSlotScan(benchmark::State& state) {
  auto slot = std::make_unique<LatestSlot<hal::ScanSample>>();
  auto in = std::make_unique<hal::ScanSample>();
  auto out = std::make_unique<hal::ScanSample>();
  std::uint64_t seen = 0;
  for (auto _ : state) {
    ++in->stamp_ns;
    slot->write(*in);
    benchmark::DoNotOptimize(slot->read(*out, seen));
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(sizeof(hal::ScanSample)));
}
BENCHMARK(BM_LatestSlotScan);

// What the loop adds to a tick (histogram, phase times, stats snapshot, heartbeat) with an empty
// body, on the manual clock so no sleep is measured.
void BM_PeriodicLoopTickOverhead(benchmark::State& state) {
  ManualClock clock(0);
  auto loop = std::make_unique<PeriodicLoop<ManualClock>>(clock, 10'000'000);
  for (auto _ : state) {
    loop->rt_step([](auto& tick) { tick.rt_end_phase(LoopPhase::kCompute); });
  }
  benchmark::DoNotOptimize(loop->rt_stats().iterations);
}
BENCHMARK(BM_PeriodicLoopTickOverhead);

}  // namespace
}  // namespace cmn::rt
