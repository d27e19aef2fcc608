// The config loader against the schema: defaults from the code, the bundled sim.yaml, and every
// kind of error with file, key and reason in the message.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "daemon/config/load_config.hpp"
#include "daemon/config/schema.hpp"
#include "tests/support/onnx_models.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

namespace fs = std::filesystem;

// A folder with the two files every sim config needs, and a way to write configs into it.
class ConfigLoader : public ::testing::Test {
 protected:
  void SetUp() override {
    write("world.yaml", "image: world.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n");
    write("map.cmap", "not parsed by the loader");
  }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  // The required keys plus `extra` (YAML text appended at top level).
  // `sim_extra`: more keys of hal.sim (four spaces in).
  std::string minimal(const std::string& extra = "", const std::string& sim_extra = "") const {
    return "hal:\n  kind: sim\n  sim:\n    world: world.yaml\n" + sim_extra + "map:\n  coarse: map.cmap\n" + extra;
  }
  DaemonConfig load_text(const std::string& text) { return load_config(write("x.yaml", text)); }
  // The message of the ConfigError that loading `text` throws ("" when it loads).
  std::string error_of(const std::string& text) {
    try {
      load_text(text);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  }
  std::string file() const { return (dir_ / "x.yaml").string(); }

  testing::TempDir dir_{"cmn_config"};
};

// Dotted keys and their values as nested YAML mappings (keys sorted within a mapping).
struct YamlTree {
  std::map<std::string, YamlTree> children;
  std::string value;
};

void emit(const YamlTree& t, const std::string& indent, std::string& out) {
  for (const auto& [name, child] : t.children) {
    if (child.children.empty()) {
      out += indent + name + ": " + child.value + "\n";
    } else {
      out += indent + name + ":\n";
      emit(child, indent + "  ", out);
    }
  }
}

std::string yaml_of(const std::vector<std::pair<std::string, std::string>>& key_values) {
  YamlTree root;
  for (const auto& [key, value] : key_values) {
    YamlTree* t = &root;
    for (std::size_t start = 0;;) {
      const std::size_t dot = key.find('.', start);
      t = &t->children[key.substr(start, dot == std::string::npos ? std::string::npos : dot - start)];
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    t->value = value;
  }
  std::string out;
  emit(root, "", out);
  return out;
}

TEST_F(ConfigLoader, KeysNotGivenKeepTheCodesDefaults) {
  const DaemonConfig c = load_text(minimal());
  const NavigatorParams nav;
  EXPECT_EQ(c.navigation.filter.gamma, nav.filter.gamma);
  EXPECT_EQ(c.navigation.filter.patch_cells, nav.filter.patch_cells);
  EXPECT_EQ(c.navigation.filter.subcells, nav.filter.subcells);
  EXPECT_EQ(c.navigation.policy.heading_trim_max_rad, nav.policy.heading_trim_max_rad);
  EXPECT_EQ(c.navigation.policy.explore_below_p, nav.policy.explore_below_p);
  // The scale is estimated: the step starts at the search range's geometric mean.
  EXPECT_DOUBLE_EQ(c.navigation.step_m, std::sqrt(c.map.scale_min_m_per_cell * c.map.scale_max_m_per_cell));
  EXPECT_DOUBLE_EQ(c.navigation.grid.m_per_px, nav.filter.patch_cells * c.navigation.step_m / nav.grid.size_px);
  EXPECT_EQ(c.hal.sim.params.noise.pivot_sigma_rad, SimParams{}.noise.pivot_sigma_rad);
  EXPECT_EQ(c.control.rate_hz, 100.0);
  EXPECT_EQ(c.status.socket, "/run/cmnd/cmnd.sock");
  EXPECT_EQ(c.supervisor.rate_hz, 5.0);
  EXPECT_FALSE(c.hal.sim.start.has_value());
  EXPECT_EQ(c.hal.sim.world, dir_ / "world.yaml");  // relative to the config's folder
  EXPECT_EQ(c.source, dir_ / "x.yaml");
}

TEST_F(ConfigLoader, GivenValuesReachTheirFields) {
  const DaemonConfig c = load_text(minimal(
      "control:\n  rate_hz: 250\n  pivot_tolerance_deg: 2\n"
      "navigation:\n  filter:\n    gamma: 4.5\n    binarize: no\n  policy:\n    arrival_confirmations: 2\n"
      "robot:\n  radius_m: 0.2\n"));
  EXPECT_EQ(c.control.rate_hz, 250.0);
  EXPECT_DOUBLE_EQ(c.control.pivot_tolerance_rad, 2.0 * std::numbers::pi / 180.0);  // degrees in the file
  EXPECT_EQ(c.navigation.filter.gamma, 4.5);
  EXPECT_FALSE(c.navigation.filter.binarize);
  EXPECT_EQ(c.navigation.policy.arrival_confirmations, 2);
  // One footprint for the navigator and the simulated robot.
  EXPECT_EQ(c.navigation.robot_radius_m, 0.2);
  EXPECT_EQ(c.hal.sim.params.robot_radius_m, 0.2);
}

TEST_F(ConfigLoader, StartPoseAndScaleHint) {
  const DaemonConfig c = load_text(
      "hal:\n  sim:\n    world: world.yaml\n    start: [1.5, -2, 0.25]\n"
      "map:\n  coarse: map.cmap\n  cell_size_hint_m: 0.5\n  scale: known\n");
  ASSERT_TRUE(c.hal.sim.start.has_value());
  EXPECT_EQ(c.hal.sim.start->x(), 1.5);
  EXPECT_EQ(c.hal.sim.start->y(), -2.0);
  EXPECT_EQ(c.hal.sim.start->yaw_rad, 0.25);
  EXPECT_EQ(c.navigation.step_m, 0.5);
  EXPECT_EQ(c.navigation.assumed_cell_m, 0.5);
  EXPECT_DOUBLE_EQ(c.navigation.grid.m_per_px, c.navigation.filter.patch_cells * 0.5 / c.navigation.grid.size_px);
  EXPECT_EQ(c.navigation.scale.min_m_per_cell, ScaleBankParams::kUnsetScale) << "known: one filter";
}

TEST_F(ConfigLoader, TheScaleIsEstimatedByDefaultAndAHintIsItsPrior) {
  const DaemonConfig none = load_text("hal:\n  sim:\n    world: world.yaml\nmap:\n  coarse: map.cmap\n");
  EXPECT_EQ(none.map.scale, "estimate");
  EXPECT_EQ(none.navigation.scale.min_m_per_cell, 0.2);
  EXPECT_EQ(none.navigation.scale.max_m_per_cell, 1.0);
  EXPECT_EQ(none.navigation.scale.prior_m_per_cell, ScaleBankParams::kUnsetScale);
  EXPECT_NEAR(none.navigation.step_m, std::sqrt(0.2), 1e-12) << "the range's geometric mean to start";
  const DaemonConfig hint = load_text(
      "hal:\n  sim:\n    world: world.yaml\nmap:\n  coarse: map.cmap\n  cell_size_hint_m: 0.5\n"
      "  scale_hint_spread: 1.5\n  scale_per_axis: true\n");
  EXPECT_NEAR(hint.navigation.scale.min_m_per_cell, 0.5 / 1.5, 1e-12);
  EXPECT_NEAR(hint.navigation.scale.max_m_per_cell, 0.75, 1e-12);
  EXPECT_EQ(hint.navigation.scale.prior_m_per_cell, 0.5);
  EXPECT_TRUE(hint.navigation.scale.per_axis);
  EXPECT_EQ(hint.navigation.step_m, 0.5);
}

// A map's own nominal cell size (e.g. learned on an earlier run, cmn-map set-scale) is the prior
// when the config gives none; a configured hint or a known scale wins over it.
TEST_F(ConfigLoader, TheMapsOwnCellSizeIsThePriorWhenTheConfigHasNone) {
  const std::string head = "hal:\n  sim:\n    world: world.yaml\nmap:\n  coarse: map.cmap\n";
  CoarseMap map(3, 3);
  std::string why;
  const NavigatorParams plain = navigation_for_map(load_text(head), map, &why);
  EXPECT_EQ(plain.scale.min_m_per_cell, 0.2);
  EXPECT_EQ(plain.scale.max_m_per_cell, 1.0);
  EXPECT_THAT(why, HasSubstr("(no hint)"));
  map.metadata().nominal_cell_size_m = 0.5;
  const NavigatorParams learned = navigation_for_map(load_text(head), map, &why);
  EXPECT_DOUBLE_EQ(learned.scale.min_m_per_cell, 0.25);
  EXPECT_DOUBLE_EQ(learned.scale.max_m_per_cell, 1.0);
  EXPECT_EQ(learned.scale.prior_m_per_cell, 0.5);
  EXPECT_EQ(learned.step_m, 0.5);
  EXPECT_THAT(why, HasSubstr("its own nominal cell size of 0.5"));
  const NavigatorParams hinted = navigation_for_map(load_text(head + "  cell_size_hint_m: 0.3\n"), map, &why);
  EXPECT_EQ(hinted.scale.prior_m_per_cell, 0.3) << "the config's hint wins";
  const NavigatorParams known =
      navigation_for_map(load_text(head + "  cell_size_hint_m: 0.3\n  scale: known\n"), map, &why);
  EXPECT_EQ(known.scale.min_m_per_cell, ScaleBankParams::kUnsetScale);
  EXPECT_EQ(known.step_m, 0.3);
}

TEST_F(ConfigLoader, BadScaleSettingsAreRejectedWithTheKey) {
  const std::string head = "hal:\n  sim:\n    world: world.yaml\nmap:\n  coarse: map.cmap\n";
  EXPECT_THAT(error_of(head + "  scale: guess\n"), HasSubstr("map.scale"));
  EXPECT_THAT(error_of(head + "  scale: known\n"), HasSubstr("map.cell_size_hint_m (the known cell size) is not given"));
  EXPECT_THAT(error_of(head + "  scale_min_m_per_cell: 0.8\n  scale_max_m_per_cell: 0.5\n"),
              HasSubstr("map.scale_min_m_per_cell: must be below"));
  EXPECT_THAT(error_of(head + "navigation:\n  step_m: 0.3\n"), HasSubstr("map.scale: is estimate"));
}

TEST_F(ConfigLoader, OutOfRangeNamesFileKeyAndRange) {
  EXPECT_EQ(error_of(minimal("control:\n  rate_hz: 5000\n")),
            file() + ": control.rate_hz: 5000 is out of range [50, 1000] Hz (line 8)");
  // Ranges a robot can live with: a scan older than 1 s, or a blind scan, never authorises motion.
  EXPECT_THAT(error_of(minimal("safety:\n  max_scan_age_s: 5\n")),
              HasSubstr("safety.max_scan_age_s: 5 is out of range (0, 1] s"));
  EXPECT_THAT(error_of(minimal("safety:\n  min_covered_fraction: 0\n")),
              HasSubstr("safety.min_covered_fraction: 0 is out of range [0.1, 1]"));
  EXPECT_THAT(error_of(minimal("safety:\n  min_valid_returns: 0\n")),
              HasSubstr("safety.min_valid_returns: 0 is out of range [1, 2048]"));
  // The deadman must outlast two control periods, and stay within what a robot can live with.
  const auto with_timeout = [](const std::string& t) {
    return "hal:\n  kind: sim\n  twist_timeout_s: " + t + "\n  sim:\n    world: world.yaml\nmap:\n  coarse: map.cmap\n";
  };
  EXPECT_THAT(error_of(with_timeout("2")), HasSubstr("hal.twist_timeout_s: 2 is out of range [0.02, 0.5] s"));
  EXPECT_THAT(error_of(with_timeout("0.03") + "control:\n  rate_hz: 50\n"),
              HasSubstr("hal.twist_timeout_s: must span at least two control periods"));
  EXPECT_EQ(error_of(with_timeout("0.03")), "");  // at 100 Hz, 30 ms spans three periods
  // The area test is the navigator's wall-ahead, no longer a safety key.
  EXPECT_THAT(error_of(minimal("safety:\n  obstacle_fraction: 0.25\n")), HasSubstr("safety.obstacle_fraction"));
  EXPECT_THAT(error_of(minimal("supervisor:\n  rate_hz: 1\n")),
              HasSubstr("supervisor.rate_hz: 1 is out of range [2, 10] Hz"));
  EXPECT_THAT(error_of(minimal("control:\n  rate_hz: .nan\n")), HasSubstr("control.rate_hz: .nan is not a finite number"));
}

TEST_F(ConfigLoader, ErrorCarriesItsParts) {
  try {
    load_text(minimal("navigation:\n  filter:\n    subcells: 9\n"));
    FAIL() << "loaded";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), file());
    EXPECT_EQ(e.key(), "navigation.filter.subcells");
    EXPECT_THAT(e.reason(), StartsWith("9 is out of range [1, 4]"));
  }
}

TEST_F(ConfigLoader, UnknownKeysSuggestTheClosest) {
  EXPECT_THAT(error_of(minimal("control:\n  rate: 100\n")),
              HasSubstr(": control.rate: unknown key (did you mean control.rate_hz?) (line 8)"));
  EXPECT_THAT(error_of(minimal("control:\n  rat_hz: 100\n")), HasSubstr("did you mean control.rate_hz?"));
  EXPECT_THAT(error_of(minimal("contrl:\n  rate_hz: 100\n")), HasSubstr("contrl: unknown key (did you mean control?)"));
  const std::string far = error_of(minimal("frobnicate: 1\n"));
  EXPECT_THAT(far, HasSubstr("frobnicate: unknown key"));
  EXPECT_THAT(far, ::testing::Not(HasSubstr("did you mean")));
}

TEST_F(ConfigLoader, WrongTypes) {
  EXPECT_THAT(error_of(minimal("control:\n  rate_hz: fast\n")), HasSubstr("control.rate_hz: expected number, got 'fast'"));
  EXPECT_THAT(error_of(minimal("navigation:\n  filter:\n    patch_cells: 5.5\n")),
              HasSubstr("navigation.filter.patch_cells: expected integer, got '5.5'"));
  EXPECT_THAT(error_of(minimal("navigation:\n  filter:\n    binarize: maybe\n")),
              HasSubstr("expected boolean, got 'maybe'"));
  EXPECT_THAT(error_of(minimal("control:\n  rate_hz: [1, 2]\n")), HasSubstr("expected number, got a sequence"));
  EXPECT_THAT(error_of(minimal("control: 100\n")), HasSubstr("control: is a section: expected a mapping"));
  EXPECT_THAT(error_of(minimal("control:\n  rate_hz:\n")), HasSubstr("control.rate_hz: has no value"));
  EXPECT_THAT(error_of(minimal("hal:\n  seed: 1\n")), HasSubstr("given twice"));
  EXPECT_THAT(error_of("hal:\n  kind: roomba\n"), HasSubstr("hal.kind: 'roomba' is not one of sim | devices"));
  EXPECT_THAT(error_of("hal:\n  sim:\n    seed: -1\n"), HasSubstr("hal.sim.seed: expected integer >= 0, got '-1'"));
  EXPECT_THAT(error_of("hal:\n  sim:\n    start: [1, 2]\n"), HasSubstr("hal.sim.start: expected [x_m, y_m, yaw_rad]"));
  EXPECT_THAT(error_of("- a\n- b\n"), HasSubstr(": the file must be a YAML mapping"));
}

TEST_F(ConfigLoader, ContinuousModeKeysLoadAndBadOnesAreNamed) {
  const DaemonConfig c = load_text(minimal("navigation:\n  mode: continuous\n  continuous:\n    period_s: 0.1\n"
                                      "    tracker: thesis\n    max_particles: 30000\n    update_min_a_deg: 10\n"
                                      "    filter_threads: 2\n    rival_window_scans: 0\n"));
  EXPECT_EQ(c.continuous.mode, "continuous");
  EXPECT_EQ(c.continuous.filter_threads, 2);
  EXPECT_EQ(c.continuous.tracker, "thesis");
  EXPECT_EQ(c.continuous.max_particles, 30000);
  EXPECT_NEAR(c.continuous.update_min_a_rad, 10.0 * std::numbers::pi / 180.0, 1e-12);
  const ContinuousNavigatorParams p = continuous_for(c, c.navigation);
  EXPECT_EQ(p.tracker.kind, TrackerKind::kThesis);
  EXPECT_EQ(p.filter.max_particles, 30000u);
  EXPECT_EQ(p.filter.initial_particles, 30000u);
  EXPECT_EQ(p.filter.rival_window_scans, 0);
  EXPECT_EQ(continuous_for(load_text(minimal("")), c.navigation).filter.rival_window_scans, 8);
  // The scale prior is the discrete navigator's: estimated over 0.2-1.0 m by default.
  EXPECT_DOUBLE_EQ(p.filter.scale_min_m_per_cell, 0.2);
  EXPECT_DOUBLE_EQ(p.filter.scale_max_m_per_cell, 1.0);
  EXPECT_THAT(error_of(minimal("navigation:\n  mode: warp\n")),
              HasSubstr("navigation.mode: 'warp' is not one of discrete, continuous"));
  EXPECT_THAT(error_of(minimal("navigation:\n  continuous:\n    tracker: pid\n")),
              HasSubstr("navigation.continuous.tracker: 'pid' is not one of rpp, thesis"));
  EXPECT_THAT(error_of(minimal("navigation:\n  continuous:\n    period_s: 5\n")),
              HasSubstr("navigation.continuous.period_s"));
  EXPECT_THAT(error_of(minimal("navigation:\n  continuous:\n    filter_threads: 0\n")),
              HasSubstr("navigation.continuous.filter_threads"));
  EXPECT_THAT(error_of(minimal("navigation:\n  continuous:\n    rival_window_scans: 65\n")),
              HasSubstr("navigation.continuous.rival_window_scans"));
  EXPECT_THAT(error_of(minimal("navigation:\n  continuous:\n    min_particles: 2000\n    max_particles: 1000\n")),
              HasSubstr("navigation.continuous.min_particles: must not exceed navigation.continuous.max_particles"));
}

TEST_F(ConfigLoader, PerceptionKeysLoadAndNeedACamera) {
  EXPECT_EQ(load_text(minimal("")).perception.mode, "lidar");
  EXPECT_EQ(perception_for(load_text(minimal(""))), Perception::kLidar);
  const DaemonConfig c = load_text(minimal("perception:\n  mode: depth\n  corner_fill: false\n  max_depth_m: 2.5\n"
                                            "  min_height_m: 0.1\n  frame_timeout_s: 0.5\n",
                                            "    depth_camera: true\n    camera_height_m: 0.4\n"));
  EXPECT_EQ(perception_for(c), Perception::kDepth);
  EXPECT_FALSE(c.navigation.depth_corner_fill);
  EXPECT_TRUE(c.hal.sim.depth_camera);
  EXPECT_DOUBLE_EQ(c.hal.sim.camera_height_m, 0.4);
  const DepthOccupancyParams band = depth_band_for(c);
  EXPECT_DOUBLE_EQ(band.max_depth_m, 2.5);
  EXPECT_DOUBLE_EQ(band.min_height_m, 0.1);
  EXPECT_EQ(band.decimation, 1);  // the simulated camera's frames come decimated
  EXPECT_DOUBLE_EQ(c.perception.frame_timeout_s, 0.5);
  EXPECT_THAT(error_of(minimal("perception:\n  mode: sonar\n")),
              HasSubstr("perception.mode: 'sonar' is not one of lidar, depth, fused, rgb"));
  EXPECT_THAT(error_of(minimal("perception:\n  mode: fused\n")),
              HasSubstr("perception.mode: is fused, but there is no depth camera: set hal.sim.depth_camera true"));
  EXPECT_THAT(error_of(minimal("perception:\n  mode: depth\nnavigation:\n  mode: continuous\n", "    depth_camera: true\n")),
              HasSubstr("the depth panorama is the discrete mode's"));
  EXPECT_THAT(error_of(minimal("perception:\n  min_height_m: 0.9\n  max_height_m: 0.5\n")),
              HasSubstr("perception.min_height_m: must be below perception.max_height_m"));
}

// perception.mode rgb: the model is checked against the contract when the config loads, and the
// mode needs a colour camera and the model; a model without the mode is a mistake too.
TEST_F(ConfigLoader, RgbPerceptionChecksItsModelAndNeedsAColourCamera) {
  const fs::path good = testing::make_onnx_model("crop", dir_.path());
  (void)testing::make_onnx_model("wrong_input", dir_.path());
  write("corrupt.onnx", "not a protobuf at all");
  const std::string camera = "    color_camera: true\n";
  const DaemonConfig c = load_text(minimal("perception:\n  mode: rgb\n  rgb_model: crop.onnx\n", camera));
  EXPECT_EQ(perception_for(c), Perception::kRgb);
  EXPECT_EQ(c.perception.rgb_model, good);
  EXPECT_TRUE(c.hal.sim.color_camera);
  EXPECT_THAT(error_of(minimal("perception:\n  mode: rgb\n  rgb_model: crop.onnx\n")),
              HasSubstr("perception.mode: is rgb, but there is no colour camera: set hal.sim.color_camera true"));
  EXPECT_THAT(error_of(minimal("perception:\n  mode: rgb\n", camera)),
              HasSubstr("perception.rgb_model: is not given, and perception.mode rgb needs it"));
  EXPECT_THAT(error_of(minimal("perception:\n  mode: rgb\n  rgb_model: none.onnx\n", camera)),
              HasSubstr("perception.rgb_model: " + (dir_.path() / "none.onnx").string() + " is not a readable file"));
  const std::string wrong = error_of(minimal("perception:\n  mode: rgb\n  rgb_model: wrong_input.onnx\n", camera));
  EXPECT_THAT(wrong, HasSubstr("perception.rgb_model: "));
  EXPECT_THAT(wrong, HasSubstr("wrong_input.onnx"));
  EXPECT_THAT(wrong, HasSubstr("1x3x224x896"));
  EXPECT_THAT(error_of(minimal("perception:\n  mode: rgb\n  rgb_model: corrupt.onnx\n", camera)),
              HasSubstr("corrupt.onnx"));
  EXPECT_THAT(error_of(minimal("perception:\n  rgb_model: crop.onnx\n")),
              HasSubstr("perception.rgb_model: is given, but perception.mode is lidar, not rgb"));
  EXPECT_THAT(error_of(minimal("perception:\n  mode: rgb\n  rgb_model: crop.onnx\nnavigation:\n  mode: continuous\n", camera)),
              HasSubstr("the RGB panorama is the discrete mode's"));
  EXPECT_THAT(error_of("hal:\n  kind: devices\nmap:\n  coarse: map.cmap\nperception:\n  mode: rgb\n  rgb_model: crop.onnx\n"),
              HasSubstr("set hal.realsense.color true"));
}

TEST_F(ConfigLoader, RepeatedKeyNamesBothLines) {
  EXPECT_THAT(error_of(minimal("control:\n  rate_hz: 100\n  rate_hz: 200\n")),
              HasSubstr("control.rate_hz: given twice (first on line 8) (line 9)"));
}

TEST_F(ConfigLoader, MissingRequiredKeys) {
  EXPECT_EQ(error_of("hal:\n  sim:\n    world: world.yaml\n"), file() + ": map.coarse: is required but missing");
  EXPECT_EQ(error_of("map:\n  coarse: map.cmap\n"), file() + ": hal.sim.world: is required with hal.kind sim but missing");
  EXPECT_THAT(error_of(""), HasSubstr("map.coarse: is required"));
  // A real-robot HAL needs no simulated world.
  EXPECT_EQ(load_text("hal:\n  kind: devices\nmap:\n  coarse: map.cmap\n").hal.kind, HalKind::kDevices);
  EXPECT_THAT(error_of("hal:\n  kind: kobuki\nmap:\n  coarse: map.cmap\n"),
              HasSubstr("hal.kind: 'kobuki' is not one of sim | devices"));
}

TEST_F(ConfigLoader, DeviceSectionsLoadWithTheirDefaultsAndRelativePortsResolve) {
  const DaemonConfig c = load_text(
      "hal:\n  kind: devices\n  base: odrive_can\n  kobuki:\n    port: emulated/kobuki\n"
      "  rplidar:\n    port: /dev/ttyUSB1\n    mount_yaw_deg: 180\n    baud: 256000\n"
      "  odrive_can:\n    interface: unix:emulated/odrive.sock\n    left_node: 3\n    right_node: 4\n"
      "map:\n  coarse: map.cmap\n");
  EXPECT_EQ(c.hal.base, "odrive_can");
  EXPECT_EQ(c.hal.kobuki.port, (dir_ / "emulated/kobuki").lexically_normal().string());
  EXPECT_EQ(c.hal.rplidar.port, "/dev/ttyUSB1");
  EXPECT_NEAR(c.hal.rplidar.mount_yaw_rad, std::numbers::pi, 1e-12);
  EXPECT_EQ(c.hal.rplidar.baud, 256000);
  EXPECT_EQ(c.hal.odrive_can.interface, "unix:" + (dir_ / "emulated/odrive.sock").lexically_normal().string());
  EXPECT_EQ(c.hal.odrive_can.left_node, 3);
  EXPECT_NEAR(c.hal.kobuki.ticks_per_m, 11724.41658, 1e-9);  // kobuki_core's figure
  EXPECT_EQ(load_text("hal:\n  kind: devices\nmap:\n  coarse: map.cmap\n").hal.odrive_can.interface, "can0");
}

TEST_F(ConfigLoader, DeviceValuesThatCannotWorkAreRefusedByKey) {
  const std::string head = "hal:\n  kind: devices\n";
  const std::string tail = "map:\n  coarse: map.cmap\n";
  EXPECT_THAT(error_of(head + "  base: roomba\n" + tail), HasSubstr("hal.base: 'roomba' is not one of kobuki, odrive_can"));
  EXPECT_THAT(error_of(head + "  rplidar:\n    baud: 9600\n" + tail),
              HasSubstr("hal.rplidar.baud: 9600 is not 0, 115200, 256000 or 1000000"));
  EXPECT_THAT(error_of(head + "  rplidar:\n    scan_mode: boost\n" + tail),
              HasSubstr("hal.rplidar.scan_mode: 'boost' is not one of auto, standard, express"));
  EXPECT_THAT(error_of(head + "  odrive_can:\n    left_node: 1\n" + tail),
              HasSubstr("hal.odrive_can.right_node: is the same node as hal.odrive_can.left_node"));
  EXPECT_THAT(error_of(head + "  odrive_can:\n    left_node: 64\n" + tail), HasSubstr("hal.odrive_can.left_node"));
  EXPECT_THAT(error_of(head + "  kobuki:\n    max_linear_mps: 2\n" + tail), HasSubstr("hal.kobuki.max_linear_mps"));
  EXPECT_THAT(error_of(head + "  kobuki:\n    port: ''\n" + tail), HasSubstr("hal.kobuki.port: is empty"));
  EXPECT_THAT(error_of(head + "  emulator:\n    rplidar_model: a9\n" + tail),
              HasSubstr("hal.emulator.rplidar_model: 'a9' is not one of a1, a2m8, a3, s1"));
  EXPECT_THAT(error_of(head + "  kobuki:\n    prot: /dev/x\n" + tail), HasSubstr("did you mean hal.kobuki.port"));
}

TEST_F(ConfigLoader, PathsMustExist) {
  EXPECT_EQ(error_of("hal:\n  sim:\n    world: nowhere.yaml\nmap:\n  coarse: map.cmap\n"),
            file() + ": hal.sim.world: " + (dir_ / "nowhere.yaml").string() + " is not a readable file (line 3)");
}

TEST_F(ConfigLoader, CombinationsThatCannotWork) {
  EXPECT_THAT(error_of(minimal("navigation:\n  filter:\n    patch_cells: 4\n")),
              HasSubstr("navigation.filter.patch_cells: 4 is not 3, 5 or 7"));
  EXPECT_THAT(error_of(minimal("navigation:\n  filter:\n    patch_cells: 7\n")),
              HasSubstr("navigation.filter.subcells: more than 1 needs"));
  EXPECT_THAT(error_of(minimal("control:\n  min_linear_mps: 0.3\n  max_linear_mps: 0.1\n")),
              HasSubstr("control.min_linear_mps: is above control.max_linear_mps"));
  EXPECT_THAT(error_of("hal:\n  sim:\n    world: world.yaml\nmap:\n  coarse: map.cmap\n  cell_size_hint_m: 0.4\n"
                       "navigation:\n  step_m: 0.3\n"),
              HasSubstr("map.cell_size_hint_m: sets navigation.step_m"));
  EXPECT_THAT(error_of(minimal("status:\n  socket: \"\"\n")), HasSubstr("status.socket: is empty"));
  EXPECT_THAT(error_of(minimal("status:\n  socket: /" + std::string(200, 's') + "\n")),
              HasSubstr("status.socket: is 201 bytes long; a Unix socket path holds at most 107"));
}

// Owner-only motion (root and cmnd's own user): what a developer's checkout and the demo use.
TEST_F(ConfigLoader, AnEmptyStatusGroupMeansOwnerOnlyMotion) {
  EXPECT_EQ(error_of(minimal("status:\n  group: \"\"\n")), "");
  EXPECT_EQ(load_text(minimal("status:\n  group: \"\"\n")).status.group, "");
}

TEST_F(ConfigLoader, ARelativeStatusSocketIsRelativeToTheConfigsFolder) {
  EXPECT_EQ(load_text(minimal("status:\n  socket: run/../cmnd.sock\n")).status.socket,
            fs::absolute(dir_ / "cmnd.sock").string());
}

TEST_F(ConfigLoader, UnreadableFileAndBadYaml) {
  const fs::path missing = dir_ / "missing.yaml";
  try {
    load_config(missing);
    FAIL() << "loaded";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), missing.string() + ": cannot read: No such file or directory");
  }
  EXPECT_EQ(error_of("control:\n  rate_hz: [1, 2\n"), file() + ": bad YAML at line 3, column 1: end of sequence flow not found");
  EXPECT_THAT(error_of("a: b: c\n"), StartsWith(file() + ": bad YAML at line 1, column 5: "));
}

// Every key: its default is inside its own range and, written into a file as the docs show it,
// loads back to the same value. This exercises each key's binding, type and range.
TEST_F(ConfigLoader, EveryDefaultRoundTripsThroughTheFile) {
  DaemonConfig defaults;
  int checked = 0;
  for (const KeySpec& k : config_schema()) {
    const std::string shown = value_text(k, defaults);
    if (k.required || shown == "unset") continue;
    SCOPED_TRACE(std::string(k.key) + ": " + shown);
    std::vector<std::pair<std::string, std::string>> keys = {
        {"hal.sim.world", "world.yaml"}, {"map.coarse", "map.cmap"}, {std::string(k.key), shown}};
    // With the scale estimated (the default) the step follows the estimate: the step keys hold
    // only with a known scale.
    const std::string key(k.key);
    if (key == "navigation.step_m" || key == "navigation.assumed_cell_m") {
      keys.push_back({"map.scale", "known"});
      if (key == "navigation.step_m") keys.push_back({"navigation.assumed_cell_m", std::to_string(defaults.navigation.assumed_cell_m)});
    }
    DaemonConfig loaded = load_text(yaml_of(keys));
    EXPECT_EQ(value_text(k, loaded), shown);
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

// Two keys bound to one field would silently override each other.
TEST(ConfigSchema, EveryKeyHasItsOwnField) {
  DaemonConfig c;
  std::set<const void*> fields;
  std::set<std::string_view> keys;
  for (const KeySpec& k : config_schema()) {
    const void* field = std::visit([&](auto f) -> const void* { return &f(c); }, k.field);
    EXPECT_TRUE(fields.insert(field).second) << k.key;
    EXPECT_TRUE(keys.insert(k.key).second) << k.key;
    EXPECT_FALSE(k.description.empty()) << k.key;
  }
}

TEST(ConfigSim, BundledSimConfigLoads) {
  const fs::path file = fs::path(CMN_SOURCE_DIR) / "configs" / "sim.yaml";
  const DaemonConfig c = load_config(file);
  EXPECT_EQ(c.hal.kind, HalKind::kSim);
  EXPECT_TRUE(fs::is_regular_file(c.hal.sim.world));
  EXPECT_TRUE(fs::is_regular_file(c.map.coarse));
  EXPECT_EQ(c.map.coarse.extension(), ".cmap");
  EXPECT_FALSE(c.map.cell_size_hint_m.has_value()) << "the bundled config lets the robot find the scale";
  EXPECT_EQ(c.map.scale, "estimate");
  EXPECT_EQ(c.status.socket, "/run/cmnd/cmnd.sock");
  EXPECT_EQ(c.status.group, "cmn");
}

// The demo runs as any user: no group to chown the socket to, and no socket in world-writable /tmp.
TEST(ConfigSim, BundledDemoConfigNeedsNoGroupAndKeepsItsSocketOutOfTmp) {
  const fs::path file = fs::path(CMN_SOURCE_DIR) / "configs" / "demo.yaml";
  const DaemonConfig c = load_config(file);
  EXPECT_EQ(c.status.group, "");
  EXPECT_TRUE(fs::path(c.status.socket).is_absolute()) << c.status.socket;
  // Not a fixed name in world-writable /tmp (the checkout itself may live under /tmp: CI's does).
  EXPECT_NE(fs::path(c.status.socket).parent_path(), fs::path("/tmp")) << c.status.socket;
  EXPECT_EQ(fs::path(c.status.socket), (fs::path(CMN_SOURCE_DIR) / "build" / "demo" / "cmnd.sock").lexically_normal());
}

// The hardware configs the repository ships load as they are, and say what they drive.
TEST(ConfigSim, BundledHardwareConfigsLoad) {
  const fs::path dir = fs::path(CMN_SOURCE_DIR) / "configs";
  const DaemonConfig locobot = load_config(dir / "locobot.yaml");
  EXPECT_EQ(locobot.hal.kind, HalKind::kDevices);
  EXPECT_EQ(locobot.hal.base, "kobuki");
  EXPECT_EQ(locobot.hal.kobuki.port, "/dev/kobuki");
  EXPECT_EQ(locobot.hal.rplidar.port, "/dev/rplidar");
  EXPECT_TRUE(locobot.hal.realsense.enabled);
  const DaemonConfig can = load_config(dir / "odrive_can.yaml");
  EXPECT_EQ(can.hal.base, "odrive_can");
  EXPECT_EQ(can.hal.odrive_can.interface, "can0");
  for (const char* name : {"emulated_locobot.yaml", "emulated_odrive.yaml"}) {
    const DaemonConfig e = load_config(dir / name);
    EXPECT_EQ(e.hal.kind, HalKind::kDevices) << name;
    EXPECT_FALSE(e.hal.emulator.world.empty()) << name;
    // The emulated devices live beside the build, never at a fixed name in /tmp.
    EXPECT_EQ(fs::path(e.hal.rplidar.port), (dir / "../build/emulated/rplidar").lexically_normal()) << name;
  }
  const DaemonConfig fused = load_config(dir / "demo_fused.yaml");
  EXPECT_EQ(fused.perception.mode, "fused");
  EXPECT_TRUE(fused.hal.sim.depth_camera);
  EXPECT_DOUBLE_EQ(fused.hal.sim.params.invisible_fraction, 0.5);
  EXPECT_EQ(load_config(dir / "emulated_odrive.yaml").hal.odrive_can.interface,
            "unix:" + (dir / "../build/emulated/odrive.sock").lexically_normal().string());
}

}  // namespace
}  // namespace cmn
