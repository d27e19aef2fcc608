#include "estimators/map_io/registration.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <string>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"

namespace cmn {

namespace fs = std::filesystem;

namespace {

// Far beyond any real evaluation grid; it only keeps rows*cols from overflowing.
constexpr int kMaxWarpSideNodes = 100000;
// |det| below this fraction of the squared Frobenius norm means the linear part is singular for
// all practical purposes (the cell of a world point would be ill-defined).
constexpr double kSingularRelativeDet = 1e-12;

MapIoError key_error(const fs::path& file, const std::string& key, const std::string& reason) {
  return MapIoError(file, "key '" + key + "': " + reason);
}

// ---- validation shared by the reader and the writer ----

void check_affine(const Eigen::Matrix<double, 2, 3>& affine, const fs::path& file) {
  if (!affine.allFinite()) throw key_error(file, "affine", "values must be finite");
  const Eigen::Matrix2d linear = affine.leftCols<2>();
  const double det = linear(0, 0) * linear(1, 1) - linear(0, 1) * linear(1, 0);
  if (!(std::abs(det) > kSingularRelativeDet * linear.squaredNorm())) {
    throw key_error(file, "affine", "the 2x2 linear part is singular (determinant " +
                                        std::to_string(det) + ")");
  }
}

void check_warp(const RegistrationWarp& warp, const fs::path& file) {
  if (!std::isfinite(warp.x0_m)) throw key_error(file, "warp.x0_m", "must be finite");
  if (!std::isfinite(warp.y0_m)) throw key_error(file, "warp.y0_m", "must be finite");
  if (!(std::isfinite(warp.step_m) && warp.step_m > 0.0)) {
    throw key_error(file, "warp.step_m", "must be a finite number > 0");
  }
  if (warp.cols < 0 || warp.cols > kMaxWarpSideNodes) {
    throw key_error(file, "warp.cols", "must be in [0, " + std::to_string(kMaxWarpSideNodes) + "]");
  }
  if (warp.rows < 0 || warp.rows > kMaxWarpSideNodes) {
    throw key_error(file, "warp.rows", "must be in [0, " + std::to_string(kMaxWarpSideNodes) + "]");
  }
  const std::size_t nodes = static_cast<std::size_t>(warp.rows) * static_cast<std::size_t>(warp.cols);
  const auto check_values = [&](const std::vector<double>& values, const char* key) {
    if (values.size() != nodes) {
      throw key_error(file, key, "has " + std::to_string(values.size()) +
                                     " values, expected rows*cols = " + std::to_string(nodes));
    }
    if (!std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); })) {
      throw key_error(file, key, "values must be finite");
    }
  };
  check_values(warp.dcol, "warp.dcol");
  check_values(warp.drow, "warp.drow");
}

// ---- YAML reading ----

void check_keys(const YAML::Node& map, std::initializer_list<std::string_view> allowed,
                const std::string& prefix, const fs::path& file) {
  for (const auto& entry : map) {
    const std::string key = entry.first.Scalar();
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      throw key_error(file, prefix + key, "unknown key");
    }
  }
}

YAML::Node required(const YAML::Node& map, const std::string& key, const std::string& full_key,
                    const fs::path& file) {
  YAML::Node node = map[key];
  if (!node.IsDefined() || node.IsNull()) throw key_error(file, full_key, "missing");
  return node;
}

double as_finite_double(const YAML::Node& node, const std::string& key, const fs::path& file) {
  double value = 0.0;
  if (!node.IsScalar() || !YAML::convert<double>::decode(node, value)) {
    throw key_error(file, key, "expected a number, got '" + (node.IsScalar() ? node.Scalar() : "") + "'");
  }
  if (!std::isfinite(value)) throw key_error(file, key, "must be finite");
  return value;
}

int as_int(const YAML::Node& node, const std::string& key, const fs::path& file) {
  int value = 0;
  if (!node.IsScalar() || !YAML::convert<int>::decode(node, value)) {
    throw key_error(file, key, "expected an integer");
  }
  return value;
}

fs::path as_path(const YAML::Node& node, const std::string& key, const fs::path& file) {
  if (!node.IsScalar() || node.Scalar().empty()) throw key_error(file, key, "expected a file path");
  const fs::path p(node.Scalar());
  if (p.is_absolute()) return p.lexically_normal();
  return (file.parent_path() / p).lexically_normal();
}

Eigen::Matrix<double, 2, 3> read_affine(const YAML::Node& node, const fs::path& file) {
  constexpr const char* kShape = "expected [[a, b, c], [d, e, f]] (2 rows of 3 numbers)";
  if (!node.IsSequence() || node.size() != 2) throw key_error(file, "affine", kShape);
  Eigen::Matrix<double, 2, 3> affine;
  for (std::size_t r = 0; r < 2; ++r) {
    const YAML::Node row = node[r];
    if (!row.IsSequence() || row.size() != 3) throw key_error(file, "affine", kShape);
    for (std::size_t c = 0; c < 3; ++c) {
      affine(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = as_finite_double(
          row[c], "affine[" + std::to_string(r) + "][" + std::to_string(c) + "]", file);
    }
  }
  check_affine(affine, file);
  return affine;
}

std::vector<double> read_values(const YAML::Node& node, const std::string& key,
                                const fs::path& file) {
  if (!node.IsSequence()) throw key_error(file, key, "expected a list of numbers");
  std::vector<double> values;
  values.reserve(node.size());
  for (const auto& v : node) values.push_back(as_finite_double(v, key, file));
  return values;
}

RegistrationWarp read_warp(const YAML::Node& node, const fs::path& file) {
  if (!node.IsMap()) throw key_error(file, "warp", "expected a map");
  check_keys(node, {"x0_m", "y0_m", "step_m", "cols", "rows", "dcol", "drow"}, "warp.", file);
  const auto field = [&](const char* key) {
    return required(node, key, std::string("warp.") + key, file);
  };
  RegistrationWarp warp;
  warp.x0_m = as_finite_double(field("x0_m"), "warp.x0_m", file);
  warp.y0_m = as_finite_double(field("y0_m"), "warp.y0_m", file);
  warp.step_m = as_finite_double(field("step_m"), "warp.step_m", file);
  warp.cols = as_int(field("cols"), "warp.cols", file);
  warp.rows = as_int(field("rows"), "warp.rows", file);
  // An empty list may be written as `[]` or left blank (null); both mean no values.
  const YAML::Node dcol = node["dcol"];
  const YAML::Node drow = node["drow"];
  if (!dcol.IsDefined()) throw key_error(file, "warp.dcol", "missing");
  if (!drow.IsDefined()) throw key_error(file, "warp.drow", "missing");
  if (!dcol.IsNull()) warp.dcol = read_values(dcol, "warp.dcol", file);
  if (!drow.IsNull()) warp.drow = read_values(drow, "warp.drow", file);
  check_warp(warp, file);
  return warp;
}

Registration parse_registration(const YAML::Node& root, const fs::path& file) {
  if (!root.IsMap()) throw MapIoError(file, "expected a YAML map with keys world, coarse, affine");
  check_keys(root, {"world", "coarse", "affine", "warp"}, "", file);
  Registration reg;
  reg.world = as_path(required(root, "world", "world", file), "world", file);
  reg.coarse = as_path(required(root, "coarse", "coarse", file), "coarse", file);
  reg.affine = read_affine(required(root, "affine", "affine", file), file);
  const YAML::Node warp = root["warp"];
  if (warp.IsDefined() && !warp.IsNull()) reg.warp = read_warp(warp, file);
  return reg;
}

// ---- YAML writing ----

// `target` as the reader will resolve it from a file in `base_dir`: relative when both are on
// the same root, else absolute. Relative inputs are taken against the process's working folder.
std::string path_for_file(const fs::path& target, const fs::path& base_dir) {
  const fs::path abs_target = fs::absolute(target).lexically_normal();
  const fs::path abs_base = fs::absolute(base_dir).lexically_normal();
  const fs::path rel = abs_target.lexically_relative(abs_base);
  return rel.empty() ? abs_target.generic_string() : rel.generic_string();
}

void emit_values(YAML::Emitter& out, const std::vector<double>& values) {
  out << YAML::Flow << YAML::BeginSeq;
  for (const double v : values) out << v;
  out << YAML::EndSeq;
}

std::string emit_registration(const Registration& reg, const fs::path& path) {
  const fs::path base_dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  YAML::Emitter out;
  out.SetDoublePrecision(std::numeric_limits<double>::max_digits10);
  out << YAML::BeginMap;
  out << YAML::Key << "world" << YAML::Value << path_for_file(reg.world, base_dir);
  out << YAML::Key << "coarse" << YAML::Value << path_for_file(reg.coarse, base_dir);
  out << YAML::Key << "affine" << YAML::Value << YAML::BeginSeq;
  for (Eigen::Index r = 0; r < 2; ++r) {
    out << YAML::Flow << YAML::BeginSeq << reg.affine(r, 0) << reg.affine(r, 1) << reg.affine(r, 2)
        << YAML::EndSeq;
  }
  out << YAML::EndSeq;
  if (!reg.warp.empty()) {
    const RegistrationWarp& w = reg.warp;
    out << YAML::Key << "warp" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "x0_m" << YAML::Value << w.x0_m;
    out << YAML::Key << "y0_m" << YAML::Value << w.y0_m;
    out << YAML::Key << "step_m" << YAML::Value << w.step_m;
    out << YAML::Key << "cols" << YAML::Value << w.cols;
    out << YAML::Key << "rows" << YAML::Value << w.rows;
    out << YAML::Key << "dcol" << YAML::Value;
    emit_values(out, w.dcol);
    out << YAML::Key << "drow" << YAML::Value;
    emit_values(out, w.drow);
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  if (!out.good()) throw MapIoError(path, "cannot format the registration: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

// Bilinear interpolation on one axis: the lower node index and the weight of the upper node, with
// the coordinate clamped to [0, nodes - 1].
struct AxisSample {
  int lower = 0;
  int upper = 0;
  double t = 0.0;
};

AxisSample sample_axis(double coord, int nodes) {
  const double clamped = std::clamp(coord, 0.0, static_cast<double>(nodes - 1));
  AxisSample s;
  s.lower = std::min(static_cast<int>(std::floor(clamped)), std::max(nodes - 2, 0));
  s.upper = std::min(s.lower + 1, nodes - 1);
  s.t = clamped - s.lower;
  return s;
}

}  // namespace

Eigen::Vector2d RegistrationWarp::offset_at(const Eigen::Vector2d& xy_m) const {
  if (empty()) return Eigen::Vector2d::Zero();
  const AxisSample sx = sample_axis((xy_m.x() - x0_m) / step_m, cols);
  const AxisSample sy = sample_axis((xy_m.y() - y0_m) / step_m, rows);
  const auto node = [&](const std::vector<double>& v, int i, int j) {
    return v[static_cast<std::size_t>(i) * static_cast<std::size_t>(cols) +
             static_cast<std::size_t>(j)];
  };
  const auto interpolate = [&](const std::vector<double>& v) {
    const double low = node(v, sy.lower, sx.lower) * (1.0 - sx.t) + node(v, sy.lower, sx.upper) * sx.t;
    const double high = node(v, sy.upper, sx.lower) * (1.0 - sx.t) + node(v, sy.upper, sx.upper) * sx.t;
    return low * (1.0 - sy.t) + high * sy.t;
  };
  return {interpolate(dcol), interpolate(drow)};
}

Eigen::Vector2d Registration::cell_coords(const Eigen::Vector2d& xy_m) const {
  return affine.leftCols<2>() * xy_m + affine.col(2) + warp.offset_at(xy_m);
}

CellIndex Registration::cell_of(const Eigen::Vector2d& xy_m) const {
  const Eigen::Vector2d cr = cell_coords(xy_m);
  return {static_cast<int>(std::floor(cr.y())), static_cast<int>(std::floor(cr.x()))};
}

Heading Registration::heading_of(double yaw_rad) const {
  const Eigen::Vector2d d = affine.leftCols<2>() * Eigen::Vector2d(std::cos(yaw_rad), std::sin(yaw_rad));
  // d is (dcol, drow); the map's heading angle is measured from E = +col towards N = -row.
  const double map_yaw_rad = std::atan2(-d.y(), d.x());
  const long quarter = std::lround(map_yaw_rad / (std::numbers::pi / 2.0));
  return static_cast<Heading>(((quarter % 4) + 4) % 4);
}

Registration read_registration(const fs::path& path) {
  const std::string text = read_file(path, 64u << 20);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw MapIoError(path, std::string("YAML parse error: ") + e.what());
  }
  try {
    return parse_registration(root, path);
  } catch (const YAML::Exception& e) {
    throw MapIoError(path, std::string("malformed registration: ") + e.what());
  }
}

void write_registration(const Registration& reg, const fs::path& path) {
  if (reg.world.empty()) throw key_error(path, "world", "no path given");
  if (reg.coarse.empty()) throw key_error(path, "coarse", "no path given");
  check_affine(reg.affine, path);
  if (!reg.warp.empty()) check_warp(reg.warp, path);
  const std::string text = emit_registration(reg, path);
  write_file_atomically(path, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

}  // namespace cmn
