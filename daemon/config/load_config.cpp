#include "daemon/config/load_config.hpp"

#include <sys/un.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "daemon/config/overloaded.hpp"
#include "daemon/config/did_you_mean.hpp"
#include "daemon/config/schema.hpp"
#include "estimators/rgb/rgb_occupancy_model.hpp"

namespace cmn {

namespace {

using config_detail::Overloaded;

// Every dotted prefix of a schema key that is itself not a key: "hal", "hal.sim", ...
std::set<std::string, std::less<>> section_names() {
  std::set<std::string, std::less<>> out;
  for (const KeySpec& k : config_schema()) {
    std::string_view key = k.key;
    for (std::size_t dot = key.find('.'); dot != std::string_view::npos; dot = key.find('.', dot + 1))
      out.emplace(key.substr(0, dot));
  }
  return out;
}

std::string line_of(const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  return m.is_null() ? std::string() : " (line " + std::to_string(m.line + 1) + ")";
}

// Walks one file's YAML tree into a DaemonConfig, remembering which keys were given.
class Loader {
 public:
  explicit Loader(const std::filesystem::path& file)
      : file_(file.string()), folder_(file.parent_path()), sections_(section_names()) {
    config_.source = file;
  }

  DaemonConfig load(std::string_view text) {
    const YAML::Node root = parse(text);
    if (root.IsDefined() && !root.IsNull()) {
      if (!root.IsMap()) fail("", "the file must be a YAML mapping of keys" + line_of(root));
      walk(root, "");
    }
    check_required();
    check_combinations();
    finish();
    return config_;
  }

 private:
  [[noreturn]] void fail(const std::string& key, const std::string& reason) const {
    throw ConfigError(file_, key, reason);
  }

  YAML::Node parse(std::string_view text) const {
    try {
      return YAML::Load(std::string(text));
    } catch (const YAML::Exception& e) {
      fail("", "bad YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                   std::to_string(e.mark.column + 1) + ": " + e.msg);
    }
  }

  void walk(const YAML::Node& map, const std::string& prefix) {
    for (const auto& entry : map) {
      if (!entry.first.IsScalar()) fail(prefix, "a key must be a plain name" + line_of(entry.first));
      const std::string key = prefix.empty() ? entry.first.Scalar() : prefix + "." + entry.first.Scalar();
      // yaml-cpp keeps both entries of a repeated key; the second would silently lose.
      if (!seen_.emplace(key, entry.first.Mark().line + 1).second)
        fail(key, "given twice (first on line " + std::to_string(seen_.at(key)) + ")" + line_of(entry.first));
      if (const KeySpec* spec = find_key(key)) {
        set(*spec, entry.second);
        given_.insert(key);
      } else if (sections_.contains(key)) {
        if (entry.second.IsNull()) continue;  // an empty section: all defaults
        if (!entry.second.IsMap()) fail(key, "is a section: expected a mapping of keys" + line_of(entry.second));
        walk(entry.second, key);
      } else {
        fail(key, unknown_reason(key) + line_of(entry.first));
      }
    }
  }

  std::string unknown_reason(const std::string& key) const {
    std::vector<std::string> names(sections_.begin(), sections_.end());
    for (const KeySpec& k : config_schema()) names.emplace_back(k.key);
    const auto near = closest_name(key, names);
    return near ? "unknown key (did you mean " + *near + "?)" : "unknown key";
  }

  // The scalar text of a leaf, or a type error naming what was expected.
  std::string scalar(const KeySpec& spec, const YAML::Node& v) const {
    if (v.IsNull()) fail(std::string(spec.key), "has no value (expected " + type_name(spec) + ")" + line_of(v));
    if (!v.IsScalar()) fail(std::string(spec.key), "expected " + type_name(spec) + ", got a " +
                                                       (v.IsMap() ? "mapping" : "sequence") + line_of(v));
    return v.Scalar();
  }

  [[noreturn]] void wrong_type(const KeySpec& spec, const YAML::Node& v) const {
    fail(std::string(spec.key), "expected " + type_name(spec) + ", got '" + v.Scalar() + "'" + line_of(v));
  }

  void check_range(const KeySpec& spec, double value, const YAML::Node& v) const {
    if (!std::isfinite(value)) fail(std::string(spec.key), v.Scalar() + " is not a finite number" + line_of(v));
    if (spec.range && !spec.range->contains(value)) {
      std::string reason = v.Scalar() + " is out of range " + range_text(*spec.range);
      if (!spec.unit.empty()) reason += " " + std::string(spec.unit);
      fail(std::string(spec.key), reason + line_of(v));
    }
  }

  double number(const KeySpec& spec, const YAML::Node& v) const {
    scalar(spec, v);
    double value = 0.0;
    if (!YAML::convert<double>::decode(v, value)) wrong_type(spec, v);
    check_range(spec, value, v);
    return value * spec.scale;
  }

  long long integer(const KeySpec& spec, const YAML::Node& v) const {
    scalar(spec, v);
    long long value = 0;
    if (!YAML::convert<long long>::decode(v, value)) wrong_type(spec, v);
    check_range(spec, static_cast<double>(value), v);
    return value;
  }

  std::filesystem::path path(const KeySpec& spec, const YAML::Node& v) const {
    const std::filesystem::path given = scalar(spec, v);
    if (given.empty()) fail(std::string(spec.key), "is empty (expected a path)" + line_of(v));
    const std::filesystem::path resolved = given.is_absolute() ? given : (folder_ / given).lexically_normal();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(resolved, ec))
      fail(std::string(spec.key), resolved.string() + " is not a readable file" + line_of(v));
    return resolved;
  }

  std::optional<Pose2> pose(const KeySpec& spec, const YAML::Node& v) const {
    if (v.IsNull()) return std::nullopt;
    if (!v.IsSequence() || v.size() != 3)
      fail(std::string(spec.key), "expected " + type_name(spec) + ", three numbers" + line_of(v));
    double xyz[3];
    for (std::size_t i = 0; i < 3; ++i) {
      if (!v[i].IsScalar() || !YAML::convert<double>::decode(v[i], xyz[i]) || !std::isfinite(xyz[i]))
        fail(std::string(spec.key), "expected " + type_name(spec) + ", three finite numbers" + line_of(v));
    }
    return Pose2(xyz[0], xyz[1], xyz[2]);
  }

  HalKind hal_kind(const KeySpec& spec, const YAML::Node& v) const {
    const std::string s = scalar(spec, v);
    for (HalKind k : {HalKind::kSim, HalKind::kDevices})
      if (s == hal_kind_name(k)) return k;
    fail(std::string(spec.key), "'" + s + "' is not one of " + type_name(spec) + line_of(v));
  }

  void set(const KeySpec& spec, const YAML::Node& v) {
    DaemonConfig& c = config_;
    std::visit(
        Overloaded{
            [&](FieldRef<bool> f) {
              scalar(spec, v);
              if (!YAML::convert<bool>::decode(v, f(c))) wrong_type(spec, v);
            },
            [&](FieldRef<int> f) { f(c) = static_cast<int>(integer(spec, v)); },
            [&](FieldRef<std::uint64_t> f) {
              const std::string s = scalar(spec, v);
              // yaml-cpp would wrap "-1" round to 2^64 - 1.
              if (s.starts_with('-') || !YAML::convert<std::uint64_t>::decode(v, f(c))) wrong_type(spec, v);
            },
            [&](FieldRef<float> f) { f(c) = static_cast<float>(number(spec, v)); },
            [&](FieldRef<double> f) { f(c) = number(spec, v); },
            [&](FieldRef<std::optional<double>> f) {
              if (v.IsNull()) f(c).reset();
              else f(c) = number(spec, v);
            },
            [&](FieldRef<std::string> f) { f(c) = scalar(spec, v); },
            [&](FieldRef<std::filesystem::path> f) { f(c) = path(spec, v); },
            [&](FieldRef<std::optional<Pose2>> f) { f(c) = pose(spec, v); },
            [&](FieldRef<HalKind> f) { f(c) = hal_kind(spec, v); },
        },
        spec.field);
  }

  bool given(std::string_view key) const { return given_.contains(key); }

  void check_required() const {
    for (const KeySpec& k : config_schema())
      if (k.required && !given(k.key)) fail(std::string(k.key), "is required but missing");
    if (config_.hal.kind == HalKind::kSim && !given("hal.sim.world"))
      fail("hal.sim.world", "is required with hal.kind sim but missing");
  }

  void check_combinations() const {
    const DaemonConfig& c = config_;
    const int patch = c.navigation.filter.patch_cells;
    if (patch % 2 == 0) fail("navigation.filter.patch_cells", std::to_string(patch) + " is not 3, 5 or 7");
    if (c.navigation.filter.subcells > 1 && patch > 5)
      fail("navigation.filter.subcells", "more than 1 needs navigation.filter.patch_cells 3 or 5, not 7");
    if (c.control.min_linear_mps > c.control.max_linear_mps)
      fail("control.min_linear_mps", "is above control.max_linear_mps");
    if (c.control.min_angular_radps > c.control.max_angular_radps)
      fail("control.min_angular_radps", "is above control.max_angular_radps");
    if (c.hal.twist_timeout_s < 2.0 / c.control.rate_hz)
      fail("hal.twist_timeout_s", "must span at least two control periods (2 / control.rate_hz = " +
                                      std::to_string(2.0 / c.control.rate_hz) + " s)");
    const auto one_of = [&](const char* key, const std::string& v, std::initializer_list<const char*> allowed) {
      std::string list;
      for (const char* a : allowed) {
        if (v == a) return;
        list += list.empty() ? a : std::string(", ") + a;
      }
      fail(key, "'" + v + "' is not one of " + list);
    };
    one_of("hal.base", c.hal.base, {"kobuki", "odrive_can"});
    one_of("hal.odrive_can.firmware", c.hal.odrive_can.firmware, {"0.5", "0.6"});
    one_of("hal.rplidar.scan_mode", c.hal.rplidar.scan_mode, {"auto", "standard", "express"});
    one_of("hal.emulator.rplidar_model", c.hal.emulator.rplidar_model, {"a1", "a2m8", "a3", "s1"});
    if (c.hal.rplidar.baud != 0 && c.hal.rplidar.baud != 115200 && c.hal.rplidar.baud != 256000 &&
        c.hal.rplidar.baud != 1000000)
      fail("hal.rplidar.baud", std::to_string(c.hal.rplidar.baud) + " is not 0, 115200, 256000 or 1000000");
    if (!(c.hal.rplidar.range_min_m < c.hal.rplidar.range_max_m))
      fail("hal.rplidar.range_min_m", "must be below hal.rplidar.range_max_m");
    if (!(c.hal.realsense.min_depth_m < c.hal.realsense.max_depth_m))
      fail("hal.realsense.min_depth_m", "must be below hal.realsense.max_depth_m");
    if (c.hal.odrive_can.left_node == c.hal.odrive_can.right_node)
      fail("hal.odrive_can.right_node", "is the same node as hal.odrive_can.left_node");
    if (c.hal.kind == HalKind::kDevices) {
      if (c.hal.base == "kobuki" && c.hal.kobuki.port.empty()) fail("hal.kobuki.port", "is empty");
      if (c.hal.rplidar.port.empty()) fail("hal.rplidar.port", "is empty");
      if (c.hal.base == "odrive_can" && c.hal.odrive_can.interface.empty()) fail("hal.odrive_can.interface", "is empty");
    }
    const LidarParams& lidar = c.hal.sim.params.lidar;
    if (!(lidar.range_min_m < lidar.range_max_m))
      fail("hal.sim.lidar.range_min_m", "must be below hal.sim.lidar.range_max_m");
    if (c.map.cell_size_hint_m && (given("navigation.step_m") || given("navigation.assumed_cell_m")))
      fail("map.cell_size_hint_m", "sets navigation.step_m and navigation.assumed_cell_m: give one or the others");
    one_of("map.scale", c.map.scale, {"estimate", "known"});
    one_of("navigation.mode", c.continuous.mode, {"discrete", "continuous"});
    one_of("navigation.continuous.tracker", c.continuous.tracker, {"rpp", "thesis"});
    one_of("navigation.continuous.measurement", c.continuous.measurement, {"field", "patch"});
    one_of("perception.mode", c.perception.mode, {"lidar", "depth", "fused", "rgb"});
    if (c.perception.mode == "rgb") {
      const bool camera = c.hal.kind == HalKind::kSim ? c.hal.sim.color_camera : c.hal.realsense.color;
      if (!camera)
        fail("perception.mode", "is rgb, but there is no colour camera: set " +
                                    std::string(c.hal.kind == HalKind::kSim ? "hal.sim.color_camera" : "hal.realsense.color") + " true");
      if (c.continuous.mode == "continuous")
        fail("perception.mode", "is rgb: the RGB panorama is the discrete mode's (navigation.mode)");
      if (c.perception.rgb_model.empty()) fail("perception.rgb_model", "is not given, and perception.mode rgb needs it");
      try {
        RgbOccupancyModel probe(c.perception.rgb_model);
      } catch (const RgbModelError& e) {
        fail("perception.rgb_model", e.what());
      }
    } else if (!c.perception.rgb_model.empty()) {
      fail("perception.rgb_model", "is given, but perception.mode is " + c.perception.mode + ", not rgb");
    } else if (c.perception.mode != "lidar") {
      const bool camera = c.hal.kind == HalKind::kSim ? c.hal.sim.depth_camera : c.hal.realsense.enabled;
      if (!camera)
        fail("perception.mode", "is " + c.perception.mode + ", but there is no depth camera: set " +
                                    (c.hal.kind == HalKind::kSim ? "hal.sim.depth_camera" : "hal.realsense.enabled") + " true");
      if (c.continuous.mode == "continuous")
        fail("perception.mode", "is " + c.perception.mode + ": the depth panorama is the discrete mode's (navigation.mode)");
    }
    if (!(c.perception.min_height_m < c.perception.max_height_m))
      fail("perception.min_height_m", "must be below perception.max_height_m");
    if (c.continuous.min_particles > c.continuous.max_particles)
      fail("navigation.continuous.min_particles", "must not exceed navigation.continuous.max_particles");
    if (c.map.scale == "known" && !c.map.cell_size_hint_m && !given("navigation.assumed_cell_m"))
      fail("map.scale", "is known, but map.cell_size_hint_m (the known cell size) is not given");
    if (c.map.scale == "estimate" && !(c.map.scale_min_m_per_cell < c.map.scale_max_m_per_cell))
      fail("map.scale_min_m_per_cell", "must be below map.scale_max_m_per_cell");
    // (The code's defaults are accepted, so that a file listing every key loads.)
    const NavigatorParams defaults;
    const auto set_apart = [&](const char* key, double v, double d) { return given(key) && std::abs(v - d) > 1e-6 * d; };
    if (c.map.scale == "estimate" && (set_apart("navigation.step_m", c.navigation.step_m, defaults.step_m) ||
                                      set_apart("navigation.assumed_cell_m", c.navigation.assumed_cell_m, defaults.assumed_cell_m)))
      fail("map.scale", "is estimate: the step and the assumed cell follow the estimate; give map.scale known to fix "
                        "navigation.step_m / assumed_cell_m");
  }

  // A relative socket path is relative to the config file's folder, like every other path; the
  // result is absolute, since cmnd's working directory means nothing to a client.
  std::string socket_path(const std::string& given) const {
    if (given.empty()) fail("status.socket", "is empty (expected a socket path)");
    const std::string socket =
        given.front() == '/' ? given : std::filesystem::absolute(folder_ / given).lexically_normal().string();
    constexpr std::size_t kMax = sizeof(sockaddr_un{}.sun_path) - 1;
    if (socket.size() > kMax)
      fail("status.socket", "is " + std::to_string(socket.size()) + " bytes long; a Unix socket path holds at most " +
                                std::to_string(kMax));
    return socket;
  }

  // A relative device path (an emulator's pty link) is relative to the config's folder.
  std::string device_path(const std::string& given) const {
    if (given.empty() || given.front() == '/') return given;
    return std::filesystem::absolute(folder_ / given).lexically_normal().string();
  }

  // The derived values: one robot radius for the navigator and the simulator, and the local grid
  // spanning the filter's patch (or the scale hint's cells).
  void finish() {
    DaemonConfig& c = config_;
    c.navigation.robot_radius_m = c.robot.radius_m;
    c.navigation.coverage = scan_coverage(c.safety);
    c.navigation.depth_corner_fill = c.perception.corner_fill;
    c.hal.sim.params.robot_radius_m = c.robot.radius_m;
    NavigatorParams& nav = c.navigation;
    nav.grid.m_per_px = nav.filter.patch_cells * nav.assumed_cell_m / nav.grid.size_px;
    const MapConfig& m = c.map;
    if (m.scale == "known") {
      if (m.cell_size_hint_m) nav = scaled_to_cell(nav, *m.cell_size_hint_m);
    } else if (m.cell_size_hint_m) {
      const double h = *m.cell_size_hint_m;
      nav = with_unknown_scale(nav, h / m.scale_hint_spread, h * m.scale_hint_spread, h, m.scale_per_axis);
    } else {
      nav = with_unknown_scale(nav, m.scale_min_m_per_cell, m.scale_max_m_per_cell, 0.0, m.scale_per_axis);
    }
    c.status.socket = socket_path(c.status.socket);
    c.hal.kobuki.port = device_path(c.hal.kobuki.port);
    c.hal.rplidar.port = device_path(c.hal.rplidar.port);
    if (c.hal.odrive_can.interface.starts_with("unix:"))
      c.hal.odrive_can.interface = "unix:" + device_path(c.hal.odrive_can.interface.substr(5));
  }

  std::string file_;
  std::filesystem::path folder_;
  std::set<std::string, std::less<>> sections_;
  std::map<std::string, int, std::less<>> seen_;  // key -> its line, for "given twice"
  std::set<std::string, std::less<>> given_;
  DaemonConfig config_;
};

}  // namespace

DaemonConfig parse_config(std::string_view yaml_text, const std::filesystem::path& file) {
  return Loader(file).load(yaml_text);
}

DaemonConfig load_config(const std::filesystem::path& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) throw ConfigError(file.string(), "", "cannot read: is a directory");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(file.string(), "", std::string("cannot read: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(file.string(), "", "cannot read: I/O error");
  return parse_config(text.str(), file);
}

ContinuousNavigatorParams continuous_for(const DaemonConfig& cfg, const NavigatorParams& navigation) {
  ContinuousNavigatorParams p = with_scale_of(navigation);
  const ContinuousConfig& c = cfg.continuous;
  p.tracker.kind = c.tracker == "thesis" ? TrackerKind::kThesis : TrackerKind::kRegulatedPurePursuit;
  p.tracker.max_linear_mps = c.max_linear_mps;
  p.filter.measurement = c.measurement == "patch" ? ParticleMeasurement::kPatchMse : ParticleMeasurement::kLikelihoodField;
  p.filter.initial_particles = p.filter.max_particles = static_cast<std::size_t>(c.max_particles);
  p.filter.min_particles = static_cast<std::size_t>(c.min_particles);
  p.update_min_d_m = c.update_min_d_m;
  p.update_min_a_rad = c.update_min_a_rad;
  p.filter.rival_window_scans = c.rival_window_scans;
  return p;
}

Perception perception_for(const DaemonConfig& cfg) {
  if (cfg.perception.mode == "depth") return Perception::kDepth;
  if (cfg.perception.mode == "fused") return Perception::kFused;
  if (cfg.perception.mode == "rgb") return Perception::kRgb;
  return Perception::kLidar;
}

DepthOccupancyParams depth_band_for(const DaemonConfig& cfg) {
  DepthOccupancyParams p;
  p.min_height_m = cfg.perception.min_height_m;
  p.max_height_m = cfg.perception.max_height_m;
  p.max_depth_m = cfg.perception.max_depth_m;
  p.decimation = cfg.hal.kind == HalKind::kSim ? 1 : cfg.hal.realsense.decimation;
  return p;
}

NavigatorParams navigation_for_map(const DaemonConfig& cfg, const CoarseMap& map, std::string* why) {
  const MapConfig& m = cfg.map;
  const std::optional<double> nominal = map.metadata().nominal_cell_size_m;
  if (m.scale == "known") {
    if (why) *why = "the map's scale is known: " + std::to_string(cfg.navigation.assumed_cell_m) + " m per cell";
    return cfg.navigation;
  }
  if (m.cell_size_hint_m || !nominal) {
    if (why)
      *why = m.cell_size_hint_m ? "the map's scale is estimated around the configured hint of " +
                                      std::to_string(*m.cell_size_hint_m) + " m per cell"
                                : "the map's scale is estimated over " + std::to_string(m.scale_min_m_per_cell) + "-" +
                                      std::to_string(m.scale_max_m_per_cell) + " m per cell (no hint)";
    return cfg.navigation;
  }
  if (why)
    *why = "the map's scale is estimated around its own nominal cell size of " + std::to_string(*nominal) +
           " m per cell (map metadata)";
  return with_unknown_scale(cfg.navigation, *nominal / m.scale_hint_spread, *nominal * m.scale_hint_spread, *nominal,
                            m.scale_per_axis);
}

}  // namespace cmn
