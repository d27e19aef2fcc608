#include "estimators/map_io/world_map.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <optional>
#include <system_error>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"

namespace cmn {

namespace fs = std::filesystem;

namespace {

// A map YAML is a few hundred bytes; the bound keeps yaml-cpp's recursive parser away from
// pathological inputs.
constexpr std::size_t kMaxYamlBytes = 1u << 20;

constexpr std::array<const char*, 6> kThesisImageExtensions = {".png", ".PNG", ".jpg",
                                                               ".JPG", ".jpeg", ".pgm"};

// ---- YAML field access: each helper names the key and says what was wrong with it. ----

std::string scalar_text(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a mapping";
  return "nothing";
}

YAML::Node required_key(const YAML::Node& root, const fs::path& file, const std::string& key) {
  const YAML::Node node = root[key];
  if (!node.IsDefined() || node.IsNull()) throw MapIoError(file, "missing required key '" + key + "'");
  return node;
}

double as_finite_number(const YAML::Node& node, const fs::path& file, const std::string& key) {
  double value = 0.0;
  if (!node.IsScalar() || !YAML::convert<double>::decode(node, value)) {
    throw MapIoError(file, "key '" + key + "': expected a number, got " + scalar_text(node));
  }
  if (!std::isfinite(value)) {
    throw MapIoError(file, "key '" + key + "': must be finite, got " + scalar_text(node));
  }
  return value;
}

double number_in(const YAML::Node& root, const fs::path& file, const std::string& key, double lo,
                 double hi) {
  const double value = as_finite_number(required_key(root, file, key), file, key);
  if (value < lo || value > hi) {
    throw MapIoError(file, "key '" + key + "': " + std::to_string(value) + " is outside [" +
                               std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return value;
}

double positive_number(const YAML::Node& root, const fs::path& file, const std::string& key) {
  const double value = as_finite_number(required_key(root, file, key), file, key);
  if (value <= 0.0) {
    throw MapIoError(file, "key '" + key + "': must be > 0, got " + std::to_string(value));
  }
  return value;
}

std::string string_value(const YAML::Node& root, const fs::path& file, const std::string& key) {
  const YAML::Node node = required_key(root, file, key);
  if (!node.IsScalar() || node.Scalar().empty()) {
    throw MapIoError(file, "key '" + key + "': expected a non-empty string, got " + scalar_text(node));
  }
  return node.Scalar();
}

bool negate_value(const YAML::Node& root, const fs::path& file) {
  const YAML::Node node = required_key(root, file, "negate");
  if (node.IsScalar()) {
    std::string text = node.Scalar();
    std::transform(text.begin(), text.end(), text.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (text == "0" || text == "false") return false;
    if (text == "1" || text == "true") return true;
  }
  throw MapIoError(file, "key 'negate': expected 0, 1, true or false, got " + scalar_text(node));
}

Eigen::Vector3d origin_value(const YAML::Node& root, const fs::path& file) {
  const YAML::Node node = required_key(root, file, "origin");
  if (!node.IsSequence() || node.size() != 3) {
    throw MapIoError(file, "key 'origin': expected a list of 3 numbers [x, y, yaw], got " +
                               (node.IsSequence() ? std::to_string(node.size()) + " items"
                                                  : scalar_text(node)));
  }
  Eigen::Vector3d origin;
  for (std::size_t i = 0; i < 3; ++i) {
    origin[static_cast<Eigen::Index>(i)] = as_finite_number(node[i], file, "origin");
  }
  return origin;
}

RosMapMode mode_value(const YAML::Node& root, const fs::path& file) {
  const YAML::Node node = root["mode"];
  if (!node.IsDefined() || node.IsNull()) return RosMapMode::kTrinary;
  if (node.IsScalar()) {
    if (node.Scalar() == "trinary") return RosMapMode::kTrinary;
    if (node.Scalar() == "scale") return RosMapMode::kScale;
    if (node.Scalar() == "raw") return RosMapMode::kRaw;
  }
  throw MapIoError(file, "key 'mode': expected trinary, scale or raw, got " + scalar_text(node));
}

// ---- The two YAML dialects. ----

fs::path resolve_ros_image(const std::string& image, const fs::path& yaml_path) {
  const fs::path dir = yaml_path.parent_path();
  const fs::path given(image);
  if (given.is_relative()) return dir / given;
  std::error_code ec;
  if (fs::exists(given, ec)) return given;
  const fs::path beside = dir / given.filename();
  if (!given.filename().empty() && fs::is_regular_file(beside, ec)) return beside;
  throw MapIoError(yaml_path, "key 'image': '" + image + "' does not exist, nor does '" +
                                  given.filename().string() + "' beside the YAML");
}

RosMapYaml parse_ros_yaml(const YAML::Node& root, const fs::path& yaml_path) {
  RosMapYaml meta;
  meta.image = resolve_ros_image(string_value(root, yaml_path, "image"), yaml_path);
  meta.resolution_m = positive_number(root, yaml_path, "resolution");
  meta.origin = origin_value(root, yaml_path);
  meta.negate = negate_value(root, yaml_path);
  meta.occupied_thresh = number_in(root, yaml_path, "occupied_thresh", 0.0, 1.0);
  meta.free_thresh = number_in(root, yaml_path, "free_thresh", 0.0, 1.0);
  if (meta.free_thresh >= meta.occupied_thresh) {
    throw MapIoError(yaml_path, "key 'free_thresh': " + std::to_string(meta.free_thresh) +
                                    " must be below occupied_thresh " +
                                    std::to_string(meta.occupied_thresh));
  }
  meta.mode = mode_value(root, yaml_path);
  return meta;
}

fs::path thesis_image_beside(const fs::path& yaml_path) {
  std::error_code ec;
  for (const char* ext : kThesisImageExtensions) {
    fs::path candidate = yaml_path;
    candidate.replace_extension(ext);
    if (fs::is_regular_file(candidate, ec)) return candidate;
  }
  throw MapIoError(yaml_path, "no image '" + yaml_path.stem().string() +
                                  ".{png,PNG,jpg,JPG,jpeg,pgm}' beside this thesis-format YAML "
                                  "(a defaults file such as default.yaml is not a map)");
}

RosMapYaml parse_thesis_yaml(const YAML::Node& root, const fs::path& yaml_path) {
  RosMapYaml meta;
  meta.thesis_format = true;
  meta.resolution_m = positive_number(root, yaml_path, "resolution");
  const double occ_min = number_in(root, yaml_path, "occ_thresh_min", 0.0, 255.0);
  if (root["occ_thresh_max"].IsDefined()) {
    const double occ_max = number_in(root, yaml_path, "occ_thresh_max", 0.0, 255.0);
    if (occ_min >= occ_max) {
      throw MapIoError(yaml_path, "key 'occ_thresh_min': " + std::to_string(occ_min) +
                                      " must be below occ_thresh_max " + std::to_string(occ_max));
    }
  }
  meta.free_thresh = (255.0 - occ_min) / 255.0;
  meta.occupied_thresh = meta.free_thresh;
  meta.image = thesis_image_beside(yaml_path);
  return meta;
}

YAML::Node parse_yaml_text(const std::string& text, const fs::path& yaml_path) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw MapIoError(yaml_path, "YAML parse error at line " + std::to_string(e.mark.line + 1) +
                                    ", column " + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

// ---- Pixel classification. ----

Cell classify_ros(double grey, bool transparent, const RosMapYaml& meta) {
  if (transparent) return Cell::kUnknown;
  double p = 0.0;
  if (meta.mode == RosMapMode::kRaw) {
    if (grey > 100.0) return Cell::kUnknown;
    p = grey / 100.0;
  } else {
    p = meta.negate ? grey / 255.0 : (255.0 - grey) / 255.0;
  }
  if (p > meta.occupied_thresh) return Cell::kOccupied;
  if (p < meta.free_thresh) return Cell::kFree;
  return Cell::kUnknown;
}

Cell classify_thesis(double grey, const RosMapYaml& meta) {
  // free_thresh = (255 - occ_thresh_min) / 255, so p < free_thresh <=> grey > occ_thresh_min.
  return (255.0 - grey) / 255.0 < meta.free_thresh ? Cell::kFree : Cell::kOccupied;
}

Image read_map_image(const fs::path& image_path, const fs::path& referenced_by) {
  try {
    return read_image(image_path);
  } catch (const MapIoError& e) {
    if (referenced_by.empty()) throw;
    throw MapIoError(image_path, "cannot read the map image of " + referenced_by.string() + ": " +
                                     e.reason());
  }
}

void check_image_size(const Image& image, const fs::path& image_path, int max_side_px,
                      const std::string& hint) {
  if (image.width < 1 || image.height < 1) throw MapIoError(image_path, "the map image has 0 size");
  if (image.width > max_side_px || image.height > max_side_px) {
    throw MapIoError(image_path, "the map image is " + std::to_string(image.width) + "x" +
                                     std::to_string(image.height) + " px, over " +
                                     std::to_string(max_side_px) + " px a side" + hint);
  }
  if (image.bit_depth != 8 && image.bit_depth != 16) {
    throw MapIoError(image_path, "unsupported pixel type (only 8- and 16-bit images)");
  }
  if (image.channels < 1 || image.channels > 4) {
    throw MapIoError(image_path, "unsupported number of channels " + std::to_string(image.channels));
  }
  const std::size_t expected = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) *
                               static_cast<std::size_t>(image.channels);
  if (image.samples.size() != expected) {
    throw MapIoError(image_path, "the image holds " + std::to_string(image.samples.size()) + " samples, not " +
                                     std::to_string(expected));
  }
}

// ---- Writing. ----

std::string number_text(double v) {
  std::array<char, 64> buf{};
  const auto result = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), result.ptr);
}

// A YAML double-quoted scalar: file names may contain ':', '#', quotes or leading spaces.
std::string yaml_quoted(const std::string& s) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out = "\"";
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20 || u == 0x7F) {
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 0xF];
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

std::vector<std::uint8_t> pgm_bytes(const CoarseMap& map) {
  const std::string header =
      "P5\n" + std::to_string(map.cols()) + " " + std::to_string(map.rows()) + "\n255\n";
  std::vector<std::uint8_t> bytes(header.begin(), header.end());
  bytes.reserve(header.size() + map.cells().size());
  for (const Cell cell : map.cells()) {
    bytes.push_back(cell == Cell::kOccupied ? 0 : cell == Cell::kFree ? 254 : 205);
  }
  return bytes;
}

std::string ros_yaml_text(const std::string& image_name, double resolution_m,
                          const Eigen::Vector3d& origin) {
  return "image: " + yaml_quoted(image_name) + "\nmode: trinary\nresolution: " +
         number_text(resolution_m) + "\norigin: [" + number_text(origin.x()) + ", " +
         number_text(origin.y()) + ", " + number_text(origin.z()) +
         "]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
}

void write_bytes(const fs::path& target, const std::vector<std::uint8_t>& bytes) {
  write_file_atomically(target, std::span<const std::uint8_t>(bytes.data(), bytes.size()));
}

}  // namespace

void check_output_path(const fs::path& target) {
  std::error_code ec;
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) {
    throw MapIoError(target, "cannot write: the folder '" + dir.string() + "' does not exist");
  }
  if (fs::is_directory(target, ec)) throw MapIoError(target, "cannot write: it is a directory");
}

double WorldMap::fraction(Cell v) const {
  if (cells.empty()) return 0.0;
  return static_cast<double>(std::count(cells.begin(), cells.end(), v)) /
         static_cast<double>(cells.size());
}

Eigen::Vector2d WorldMap::pixel_of(const Eigen::Vector2d& xy_m) const {
  const double yaw = meta.origin.z();
  const Eigen::Vector2d d = xy_m - meta.origin.head<2>();
  // Nearly every map has no yaw, and the trig was half of a depth camera's rendering (perf).
  if (yaw == 0.0) return {d.x() / meta.resolution_m, static_cast<double>(height) - d.y() / meta.resolution_m};
  // Rotate into the map frame (x right along the image, y up from its bottom edge).
  const double u_m = std::cos(yaw) * d.x() + std::sin(yaw) * d.y();
  const double v_m = -std::sin(yaw) * d.x() + std::cos(yaw) * d.y();
  return {u_m / meta.resolution_m, static_cast<double>(height) - v_m / meta.resolution_m};
}

Eigen::Vector2d WorldMap::world_of(const Eigen::Vector2d& col_row_px) const {
  const double yaw = meta.origin.z();
  const double u_m = col_row_px.x() * meta.resolution_m;
  const double v_m = (static_cast<double>(height) - col_row_px.y()) * meta.resolution_m;
  return meta.origin.head<2>() +
         Eigen::Vector2d(std::cos(yaw) * u_m - std::sin(yaw) * v_m,
                         std::sin(yaw) * u_m + std::cos(yaw) * v_m);
}

RosMapYaml read_ros_map_yaml(const fs::path& yaml_path) {
  const std::string text = read_file(yaml_path, kMaxYamlBytes);
  const YAML::Node root = parse_yaml_text(text, yaml_path);
  if (!root.IsMap()) {
    throw MapIoError(yaml_path, "not a map YAML: the top level is not a mapping of keys");
  }
  try {
    const bool thesis = !root["image"].IsDefined() && root["occ_thresh_min"].IsDefined();
    return thesis ? parse_thesis_yaml(root, yaml_path) : parse_ros_yaml(root, yaml_path);
  } catch (const YAML::Exception& e) {
    throw MapIoError(yaml_path, std::string("invalid map YAML: ") + e.what());
  }
}

ClassifiedImage classify_image(const Image& image, const fs::path& image_path,
                               const std::function<Cell(double, bool)>& classify, int max_side_px,
                               const std::string& too_large_hint) {
  check_image_size(image, image_path, max_side_px, too_large_hint);
  // grey = mean of the colour channels, scaled to 0..255; the last channel of a 2- or 4-channel
  // image is alpha.
  const int channels = image.channels;
  const bool has_alpha = channels == 2 || channels == 4;
  const int colour_channels = has_alpha ? channels - 1 : channels;
  const double to_8bit = image.bit_depth == 16 ? 255.0 / 65535.0 : 1.0;
  ClassifiedImage out;
  out.width = image.width;
  out.height = image.height;
  out.cells.reserve(static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height));
  for (std::size_t i = 0; i < image.samples.size(); i += static_cast<std::size_t>(channels)) {
    const std::uint16_t* px = image.samples.data() + i;
    double sum = 0.0;
    for (int k = 0; k < colour_channels; ++k) sum += static_cast<double>(px[k]);
    const double grey = sum / colour_channels * to_8bit;
    const bool transparent = has_alpha && px[channels - 1] == 0;
    out.cells.push_back(classify(grey, transparent));
  }
  return out;
}

ClassifiedImage read_classified_image(const fs::path& image_path,
                                      const std::function<Cell(double, bool)>& classify,
                                      int max_side_px, const std::string& too_large_hint,
                                      const fs::path& referenced_by) {
  return classify_image(read_map_image(image_path, referenced_by), image_path, classify, max_side_px,
                        too_large_hint);
}

WorldMap load_world_map(const fs::path& yaml_path) {
  WorldMap world;
  world.meta = read_ros_map_yaml(yaml_path);
  const RosMapYaml& meta = world.meta;
  const auto classify = [&meta](double grey, bool transparent) {
    if (meta.thesis_format) return transparent ? Cell::kUnknown : classify_thesis(grey, meta);
    return classify_ros(grey, transparent, meta);
  };
  ClassifiedImage image = read_classified_image(meta.image, classify, kMaxWorldImageSidePx, {}, yaml_path);
  world.width = image.width;
  world.height = image.height;
  world.cells = std::move(image.cells);
  return world;
}

void save_ros_map(const CoarseMap& map, const fs::path& yaml_path, double resolution_m,
                  const Eigen::Vector3d& origin) {
  if (!std::isfinite(resolution_m) || resolution_m <= 0.0) {
    throw MapIoError(yaml_path, "resolution must be finite and > 0, got " + number_text(resolution_m));
  }
  if (!origin.allFinite()) throw MapIoError(yaml_path, "origin must be finite");
  if (map.empty()) throw MapIoError(yaml_path, "cannot save an empty map");
  check_output_path(yaml_path);
  fs::path pgm_path = yaml_path;
  pgm_path.replace_extension(".pgm");
  if (pgm_path == yaml_path) throw MapIoError(yaml_path, "the YAML path must not end in .pgm");
  check_output_path(pgm_path);

  write_bytes(pgm_path, pgm_bytes(map));
  const std::string yaml = ros_yaml_text(pgm_path.filename().string(), resolution_m, origin);
  try {
    write_bytes(yaml_path, std::vector<std::uint8_t>(yaml.begin(), yaml.end()));
  } catch (const MapIoError&) {
    std::error_code ec;
    fs::remove(pgm_path, ec);
    throw;
  }
}

Eigen::Matrix<double, 2, 3> world_to_pixel(const WorldMap& world) {
  const double c = std::cos(world.meta.origin.z());
  const double s = std::sin(world.meta.origin.z());
  const double inv_res = 1.0 / world.meta.resolution_m;
  const double ox = world.meta.origin.x();
  const double oy = world.meta.origin.y();
  Eigen::Matrix<double, 2, 3> a;
  a << c * inv_res, s * inv_res, -(c * ox + s * oy) * inv_res,
       s * inv_res, -c * inv_res, world.height + (c * oy - s * ox) * inv_res;
  return a;
}

}  // namespace cmn
