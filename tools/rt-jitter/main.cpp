// cmn-rt-jitter: how late the control loop wakes up on this machine. Runs rt::PeriodicLoop on
// the real clock with the daemon's real-time set-up (mlockall, the control thread's SCHED_FIFO 80
// row, if the process may have them), optionally with CPU burners at SCHED_OTHER beside it (the
// worker being busy), and prints the wake-up latency percentiles and missed deadlines.
//
// A benchmark, not a test: the numbers depend on the machine and its load. tools/jitter-bench
// runs it beside cyclictest under the same load for comparison.
//
// Output: the real-time set-up summary on stderr; on stdout one markdown row
//   | label | rate Hz | seconds | busy threads | samples | p50 us | p99 us | p99.9 us | max us |
//   missed |
// (--header adds the table header). "missed" = ticks that ended after the next deadline
// (overruns), with the periods they skipped in brackets.
// Exit codes (docs/DESIGN.md §6.1): 0 success, 2 bad usage, 1 anything else.

// GCC 12 at -O2 reports a "potential null pointer dereference" inside CLI11's own
// CLI::detail::split (a false positive in library code, not in this file).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "rt/clock.hpp"
#include "rt/periodic_loop.hpp"
#include "rt/rt_setup.hpp"
#include "rt/thread_table.hpp"
#include "tools/cli_main.hpp"

namespace {

using namespace cmn::rt;

struct Options {
  double rate_hz = kControlRateDefaultHz;
  double seconds = 60.0;
  int busy_threads = 0;
  int cpu = -1;  // pin the loop to this CPU (-1: the table's choice)
  bool no_mlock = false;
  bool header = false;
  std::string label = "cmn-rt-jitter";
};

// A worker that never sleeps: the load the control loop must preempt. Spins on its own thread at
// the worker's row (SCHED_OTHER) until `stop`.
void burn(const std::atomic<bool>& stop) {
  LinuxRtSystem system;
  (void)apply_thread_spec(thread_spec(ThreadRole::kWorker), system, 0);
  std::uint64_t x = 1;
  while (!stop.load(std::memory_order_relaxed)) {
    for (int i = 0; i < 1000; ++i) x = x * 6364136223846793005ull + 1442695040888963407ull;
  }
  if (x == 0) std::fputc('\0', stderr);  // keeps the arithmetic from being optimised away
}

// The control thread: its row of the table, then ticks for the whole duration (ticks run plus
// ticks skipped), so an overrun shortens nothing.
LoopStats run_loop(const Options& o, RtReport& report) {
  ThreadSpec spec = thread_spec(ThreadRole::kControl);
  if (o.cpu >= 0) spec.cpu = o.cpu;
  LinuxRtSystem system;
  report.merge(apply_thread_spec(spec, system, 64));

  MonotonicClock clock;
  const auto period_ns = static_cast<TimeNs>(1e9 / o.rate_hz);
  PeriodicLoop loop(clock, period_ns);
  const auto ticks = static_cast<std::uint64_t>(o.seconds * o.rate_hz);
  loop.rt_start();
  while (loop.rt_stats().iterations + loop.rt_stats().skipped_periods < ticks) {
    loop.rt_step([](auto& tick) { tick.rt_end_phase(LoopPhase::kCompute); });
  }
  return loop.rt_stats();
}

std::string us(TimeNs ns) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", static_cast<double>(ns) / 1000.0);
  return buf;
}

int run(int argc, char** argv) {
  Options o;
  CLI::App app{
      "Measures the wake-up latency of the control loop (rt::PeriodicLoop) on this machine"};
  app.add_option("--rate-hz", o.rate_hz, "loop rate")
      ->check(CLI::Range(1.0, 10000.0))
      ->capture_default_str();
  app.add_option("--seconds", o.seconds, "how long to run")
      ->check(CLI::Range(0.1, 86400.0))
      ->capture_default_str();
  app.add_option("--busy-threads", o.busy_threads,
                 "SCHED_OTHER CPU burners running beside the loop")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  app.add_option("--cpu", o.cpu, "pin the loop to this CPU (-1: any)")
      ->check(CLI::Range(-1, 1023))
      ->capture_default_str();
  app.add_flag("--no-mlock", o.no_mlock, "skip mlockall");
  app.add_flag("--header", o.header, "print the markdown table header first");
  app.add_option("--label", o.label, "first column of the row")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "cmn-rt-jitter: " << e.what() << " (see cmn-rt-jitter --help)\n";
    return 2;
  }

  LinuxRtSystem system;
  RtReport report =
      setup_process({.lock_memory = !o.no_mlock, .stack_prefault_kib = 256}, system);

  std::atomic<bool> stop{false};
  std::vector<std::thread> burners;
  for (int i = 0; i < o.busy_threads; ++i) burners.emplace_back([&stop] { burn(stop); });
  LoopStats stats;
  std::thread control([&] { stats = run_loop(o, report); });
  control.join();
  stop.store(true);
  for (std::thread& b : burners) b.join();

  std::cerr << "cmn-rt-jitter: " << report.summary() << "\n";
  if (o.header) {
    std::cout
        << "| measured by | rate Hz | s | busy threads | samples | p50 us | p99 us | p99.9 us | "
           "max us | missed |\n|---|---|---|---|---|---|---|---|---|---|\n";
  }
  std::cout << "| " << o.label << " | " << o.rate_hz << " | " << o.seconds << " | "
            << o.busy_threads << " | " << stats.iterations << " | "
            << us(stats.wake_latency_p50_ns()) << " | " << us(stats.wake_latency_p99_ns()) << " | "
            << us(stats.wake_latency_p999_ns()) << " | " << us(stats.wake_latency_max_ns()) << " | "
            << stats.overruns << " (" << stats.skipped_periods << " skipped) |\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cmn::tools::guarded_main("cmn-rt-jitter", [&] { return run(argc, argv); });
}
