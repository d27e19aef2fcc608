// cmnctl: talk to cmnd over its status socket (docs/DESIGN.md §6.4). Exit codes (§6.1): 0 ok,
// 2 bad usage or input, 1 when the daemon is unreachable or refuses the request.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <string>

#include "daemon/status/base64.hpp"
#include "estimators/map_io/atomic_file.hpp"
#include "tools/cli_main.hpp"
#include "tools/cmnctl/client.hpp"
#include "tools/cmnctl/status_text.hpp"

namespace cmn::ctl {

namespace {

using nlohmann::json;
using tools::UsageError;

constexpr const char* kDefaultSocket = "/run/cmnd/cmnd.sock";
constexpr double kReplyTimeoutS = 10.0;

volatile std::sig_atomic_t g_interrupted = 0;  // set by SIGINT / SIGTERM during --watch only

struct Options {
  std::string socket;
  bool json_out = false;
  bool line = false;
  bool watch = false;
  bool truth_cell = false;
  double interval_s = 1.0;
  int row = 0, col = 0;
  std::string out_png;
};

std::string default_socket() {
  const char* env = std::getenv("CMN_SOCKET");
  return env != nullptr && *env != '\0' ? env : kDefaultSocket;
}

json call(const Options& o, const json& request) { return StatusClient(o.socket, kReplyTimeoutS).call(request); }

void print_status(const json& status, bool json_out) {
  if (json_out) std::cout << status.dump() << "\n";
  else std::cout << format_status(status);
  std::cout.flush();
}

int run_status(const Options& o) {
  const json status = call(o, {{"cmd", "status"}}).at("status");
  if (o.line) std::cout << format_status_line(status) << "\n";
  else print_status(status, o.json_out);
  return 0;
}

void on_interrupt(int) { g_interrupted = 1; }

void catch_interrupts() {
  struct sigaction sa{};
  sa.sa_handler = on_interrupt;  // no SA_RESTART: the sleep returns early
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

void sleep_s(double s) {
  timespec ts{static_cast<time_t>(s), static_cast<long>((s - static_cast<double>(static_cast<time_t>(s))) * 1e9)};
  while (!g_interrupted && ::nanosleep(&ts, &ts) != 0) {
  }
}

// Redraws until Ctrl-C; an unreachable daemon is shown and retried, so a restart is watched through.
int run_watch(const Options& o) {
  catch_interrupts();
  const bool tty = ::isatty(STDOUT_FILENO) != 0;
  while (!g_interrupted) {
    if (tty && !o.json_out) std::cout << "\x1b[H\x1b[2J";
    try {
      print_status(call(o, {{"cmd", "status"}}).at("status"), o.json_out);
    } catch (const DaemonError& e) {
      std::cerr << "cmnctl: " << e.what() << "\n";
    }
    if (!tty && !o.json_out) std::cout << "\n";
    sleep_s(o.interval_s);
  }
  return 0;
}

int run_simple(const Options& o, const char* cmd, const char* done) {
  call(o, {{"cmd", cmd}});
  std::cout << done << "\n";
  return 0;
}

int run_goal(const Options& o) {
  call(o, {{"cmd", "goal"}, {"row", o.row}, {"col", o.col}});
  std::cout << "goal set to (" << o.row << ", " << o.col << ")\n";
  return 0;
}

int run_metrics(const Options& o) {
  const json metrics = call(o, {{"cmd", "metrics"}}).at("metrics");
  std::cout << (o.truth_cell ? format_truth_cell(metrics) : metrics.dump(2)) << "\n";
  return 0;
}

bool ends_with_png(const std::string& p) {
  return p.size() > 4 && p.compare(p.size() - 4, 4, ".png") == 0;
}

// The daemon sends the PNG bytes and cmnctl writes the file, as the caller and where the caller
// sees the file system (cmnd runs sandboxed and could not write there).
int run_snapshot(const Options& o) {
  if (!ends_with_png(o.out_png)) throw UsageError(o.out_png + ": the snapshot is a PNG; name it *.png");
  const json reply = call(o, {{"cmd", "snapshot"}});
  const auto it = reply.find("png_base64");
  if (it == reply.end() || !it->is_string()) throw DaemonError(o.socket + ": snapshot reply without PNG data");
  const auto bytes = status::base64_decode(it->get_ref<const std::string&>());
  if (!bytes) throw DaemonError(o.socket + ": snapshot reply with broken PNG data");
  write_file_atomically(o.out_png, *bytes);
  std::cout << "wrote " << o.out_png << " (" << bytes->size() << " bytes)\n";
  return 0;
}

// CLI11 would call an unknown word "a subcommand is required"; name it instead.
void check_subcommand_name(const CLI::App& app, int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--socket") {
      ++i;  // its value
      continue;
    }
    if (arg.starts_with("-")) continue;
    for (const CLI::App* sub : app.get_subcommands({}))
      if (sub->get_name() == arg) return;
    throw UsageError("unknown command '" + arg +
                     "' (status, goal, pause, resume, stop, relocalize, metrics, snapshot; see cmnctl --help)");
  }
}

int dispatch(int argc, char** argv) {
  CLI::App app{"cmnctl: control and watch cmnd through its status socket", "cmnctl"};
  Options o;
  o.socket = default_socket();
  app.add_option("--socket", o.socket, "cmnd's status socket (default: $CMN_SOCKET or /run/cmnd/cmnd.sock)");
  app.require_subcommand(1);
  app.fallthrough();

  auto* status = app.add_subcommand("status", "mode, estimate, goal, controller, devices, faults, loop timing");
  status->add_flag("--json", o.json_out, "print the status object as one JSON line");
  status->add_flag("--line", o.line, "print one line of progress: mode, iteration, estimate, confidence, last command");
  status->add_flag("--watch", o.watch, "redraw every interval until Ctrl-C");
  status->add_option("--interval-s", o.interval_s, "seconds between redraws with --watch (default 1)")
      ->check(CLI::Range(0.01, 3600.0));
  auto* goal = app.add_subcommand("goal", "drive to cell (ROW, COL) of the coarse map");
  goal->add_option("ROW", o.row, "row, 0 at the top")->required();
  goal->add_option("COL", o.col, "column, 0 at the left")->required();
  auto* pause = app.add_subcommand("pause", "hold still, keeping goal and belief");
  auto* resume = app.add_subcommand("resume", "continue, and clear a latched stop");
  auto* stop = app.add_subcommand("stop", "latched e-stop: no motion until resume");
  auto* relocalize = app.add_subcommand("relocalize", "forget the estimate: start again from a uniform belief");
  auto* metrics = app.add_subcommand("metrics", "daemon counters and timings as JSON");
  metrics->add_flag("--truth-cell", o.truth_cell,
                    "print only (row, col) of the simulated robot's true cell, or unknown (not simulated)");
  auto* snapshot = app.add_subcommand("snapshot", "write a PNG of the map, belief, estimate, path and goal");
  snapshot->add_option("OUT", o.out_png, "the PNG to write")->required();

  check_subcommand_name(app, argc, argv);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "cmnctl: " << e.what() << " (see cmnctl --help)\n";
    return 2;
  }
  if (o.socket.empty()) throw UsageError("--socket: empty path");
  if (!o.watch && status->count("--interval-s") > 0) throw UsageError("--interval-s needs --watch");
  if (o.line && (o.json_out || o.watch)) throw UsageError("--line prints one line once: not with --json or --watch");

  if (*status) return o.watch ? run_watch(o) : run_status(o);
  if (*goal) return run_goal(o);
  if (*pause) return run_simple(o, "pause", "paused");
  if (*resume) return run_simple(o, "resume", "resumed");
  if (*stop) return run_simple(o, "stop", "stopped (latched until resume)");
  if (*relocalize) return run_simple(o, "relocalize", "relocalizing from a uniform belief");
  if (*metrics) return run_metrics(o);
  if (*snapshot) return run_snapshot(o);
  throw UsageError("no command given (see cmnctl --help)");
}

}  // namespace

}  // namespace cmn::ctl

int main(int argc, char** argv) { return cmn::tools::guarded_main("cmnctl", [&] { return cmn::ctl::dispatch(argc, argv); }); }
