#pragma once
// A StatusBackend for tests of the status server and cmnctl: serves a fixed snapshot of a small
// map and records every call. Calls arrive on the status thread; the test reads from its own, so
// everything is behind a mutex.

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "daemon/status/backend.hpp"

namespace cmn::testing {

inline std::shared_ptr<const CoarseMap> small_test_map() {
  // 6 x 8, walls around, one pillar at (2, 4).
  auto map = std::make_shared<CoarseMap>(6, 8, Cell::kFree);
  for (int c = 0; c < 8; ++c) map->set({0, c}, Cell::kOccupied), map->set({5, c}, Cell::kOccupied);
  for (int r = 0; r < 6; ++r) map->set({r, 0}, Cell::kOccupied), map->set({r, 7}, Cell::kOccupied);
  map->set({2, 4}, Cell::kOccupied);
  return map;
}

// A snapshot with every field set to something recognisable.
inline status::StatusSnapshot sample_snapshot(int layers = 4) {
  status::StatusSnapshot s;
  s.mode = status::Mode::kExploring;
  s.estimate = {{2, 3}, Heading::kEast};
  s.confidence = 0.8125;
  s.hypotheses = {{{{2, 3}, Heading::kEast}, 0.8125}, {{{3, 5}, Heading::kNorth}, 0.125}};
  s.entropy_nats = 0.75;
  s.goal = CellIndex{4, 6};
  s.path = {{2, 3}, {3, 3}, {4, 3}, {4, 4}, {4, 5}, {4, 6}};
  s.last_command = {"forward", "completed"};
  s.controller = {"pivot", "yaw N", 0.5, "rad"};
  s.obstacle = {"clear", 0.75, 0.25, false, 0.125};
  s.devices = {{"base", "ok"}, {"lidar", "stale"}};
  s.faults = {false, {}};
  s.loop = {1234, 2, 1, 12.0, 40.0, 85.0, 0.01};
  s.iteration = 42;
  s.scale = {0.41, 0.375, 0.0583, 0.0488, true, 13, 3};
  s.map = small_test_map();
  const std::size_t cells = static_cast<std::size_t>(s.map->rows() * s.map->cols());
  for (int l = 0; l < layers; ++l) {
    std::vector<double> layer(cells, 0.0);
    layer[static_cast<std::size_t>(2 * 8 + 3)] = l == 0 ? 0.8125 : 0.01;
    layer[static_cast<std::size_t>(3 * 8 + 5)] = l == 1 ? 0.125 : 0.001;
    s.belief.push_back(std::move(layer));
  }
  return s;
}

class FakeStatusBackend : public status::StatusBackend {
 public:
  explicit FakeStatusBackend(status::StatusSnapshot s = sample_snapshot()) : snapshot_(std::move(s)) {}

  status::StatusSnapshot snapshot() override { return record("snapshot"), locked_snapshot(); }
  status::CommandResult set_goal(int row, int col) override {
    record("goal " + std::to_string(row) + " " + std::to_string(col));
    const status::StatusSnapshot s = locked_snapshot();
    if (!s.map || !s.map->in_bounds({row, col}))
      return status::CommandResult::failure("goal (" + std::to_string(row) + ", " + std::to_string(col) +
                                            ") is outside the map");
    return status::CommandResult::success();
  }
  status::CommandResult pause() override { return record("pause"), status::CommandResult::success(); }
  status::CommandResult resume() override { return record("resume"), status::CommandResult::success(); }
  status::CommandResult stop() override { return record("stop"), status::CommandResult::success(); }
  status::CommandResult relocalize() override { return record("relocalize"), status::CommandResult::success(); }
  nlohmann::json metrics() override {
    record("metrics");
    std::lock_guard lock(mutex_);
    return metrics_;
  }

  std::vector<std::string> calls() const {
    std::lock_guard lock(mutex_);
    return calls_;
  }
  // The calls other than snapshot (status, snapshot and metrics read; these act).
  std::vector<std::string> commands() const {
    std::vector<std::string> out;
    for (const std::string& c : calls())
      if (c != "snapshot" && c != "metrics") out.push_back(c);
    return out;
  }
  void set_snapshot(status::StatusSnapshot s) {
    std::lock_guard lock(mutex_);
    snapshot_ = std::move(s);
  }
  void set_metrics(nlohmann::json m) {
    std::lock_guard lock(mutex_);
    metrics_ = std::move(m);
  }

  // Holds the status thread: the next call named `name` waits inside the backend until
  // release(), so a test can line up other clients' requests behind it.
  void hold_next(std::string name) {
    std::lock_guard lock(mutex_);
    hold_name_ = std::move(name);
  }
  // True once the held call has arrived (false after a generous guard).
  bool wait_until_held() {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(20), [&] { return held_; });
  }
  void release() {
    std::lock_guard lock(mutex_);
    hold_name_.clear();
    released_ = true;
    changed_.notify_all();
  }

 private:
  void record(std::string call) {
    std::unique_lock lock(mutex_);
    const bool hold = !hold_name_.empty() && call == hold_name_ && !held_;
    calls_.push_back(std::move(call));
    if (!hold) return;
    held_ = true;
    changed_.notify_all();
    changed_.wait_for(lock, std::chrono::seconds(20), [&] { return released_; });
  }
  status::StatusSnapshot locked_snapshot() const {
    std::lock_guard lock(mutex_);
    return snapshot_;
  }

  mutable std::mutex mutex_;
  status::StatusSnapshot snapshot_;
  std::vector<std::string> calls_;
  nlohmann::json metrics_ = {{"iterations", 42}, {"queue_rejections", 0}};
  std::condition_variable changed_;
  std::string hold_name_;
  bool held_ = false, released_ = false;
};

}  // namespace cmn::testing
