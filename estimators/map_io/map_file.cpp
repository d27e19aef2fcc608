#include "estimators/map_io/map_file.hpp"

#include <algorithm>
#include <cctype>
#include <string>
#include <vector>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/cmap.hpp"
#include "estimators/map_io/image.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/world_map.hpp"

namespace cmn {

namespace fs = std::filesystem;

namespace {

constexpr const char* kKnownExtensions = ".cmap, .png, .pgm, .bmp, .jpg, .jpeg, .yaml, .yml";
constexpr double kFreeGreyMin = 128.0;  // an as-is image: grey >= this is free
constexpr std::uint8_t kSavedOccupied = 0;
constexpr std::uint8_t kSavedFree = 255;
constexpr std::uint8_t kSavedUnknown = 128;

std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

CoarseMap to_coarse_map(int rows, int cols, std::vector<Cell> cells) {
  CoarseMap map(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      map.set({r, c}, cells[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) +
                            static_cast<std::size_t>(c)]);
    }
  }
  return map;
}

Cell classify_as_is(double grey, bool transparent) {
  return transparent || grey >= kFreeGreyMin ? Cell::kFree : Cell::kOccupied;
}

constexpr const char* kTooLargeHint = "; a coarse map is at most that many cells: downscale it with `cmn-map convert`";

CoarseMap as_coarse_map(ClassifiedImage image, const fs::path& path) {
  CoarseMap map = to_coarse_map(image.height, image.width, std::move(image.cells));
  map.metadata().source = path.filename().string();
  return map;
}

CoarseMap load_image_as_is(const fs::path& path) {
  return as_coarse_map(read_classified_image(path, classify_as_is, CoarseMap::kMaxSideCells, kTooLargeHint), path);
}

CoarseMap load_ros_as_is(const fs::path& path) {
  WorldMap world = load_world_map(path);
  if (world.width > CoarseMap::kMaxSideCells || world.height > CoarseMap::kMaxSideCells) {
    throw MapIoError(path, "the map image is " + std::to_string(world.width) + "x" +
                               std::to_string(world.height) + " px; a coarse map is at most " +
                               std::to_string(CoarseMap::kMaxSideCells) +
                               " cells a side: downscale it with `cmn-map convert`");
  }
  CoarseMap map = to_coarse_map(world.height, world.width, std::move(world.cells));
  map.metadata().nominal_cell_size_m = world.meta.resolution_m;
  map.metadata().source = path.filename().string();
  return map;
}

std::uint8_t saved_value(Cell v) {
  return v == Cell::kOccupied ? kSavedOccupied : v == Cell::kFree ? kSavedFree : kSavedUnknown;
}

// Binary PGM, maxval 255, as save_ros_map writes its image.
std::vector<std::uint8_t> pgm_bytes(const CoarseMap& map) {
  const std::string header = "P5\n" + std::to_string(map.cols()) + " " + std::to_string(map.rows()) + "\n255\n";
  std::vector<std::uint8_t> bytes(header.begin(), header.end());
  bytes.reserve(header.size() + map.cells().size());
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) bytes.push_back(saved_value(map.at({r, c})));
  }
  return bytes;
}

std::vector<std::uint8_t> png_bytes(const CoarseMap& map, const fs::path& path) {
  std::vector<std::uint8_t> grey;
  grey.reserve(map.cells().size());
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) grey.push_back(saved_value(map.at({r, c})));
  }
  try {
    return encode_grey_png(map.cols(), map.rows(), grey);
  } catch (const std::exception& e) {
    throw MapIoError(path, std::string("cannot encode the image: ") + e.what());
  }
}

void save_image(const CoarseMap& map, const fs::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".jpg" || ext == ".jpeg") {
    throw MapIoError(path, "JPEG is lossy and would blur cell values; save as .png, .pgm or .cmap");
  }
  if (ext == ".bmp") {
    throw MapIoError(path, "BMP is not written: cmnd reads PNG and PGM/PPM map images; save as .png, .pgm or .cmap");
  }
  write_file_atomically(path, ext == ".pgm" ? pgm_bytes(map) : png_bytes(map, path));
}

}  // namespace

MapFileKind map_file_kind(const fs::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".cmap") return MapFileKind::kCmap;
  if (ext == ".png" || ext == ".pgm" || ext == ".bmp" || ext == ".jpg" || ext == ".jpeg") {
    return MapFileKind::kImage;
  }
  if (ext == ".yaml" || ext == ".yml") return MapFileKind::kRosYaml;
  throw MapIoError(path, "unknown map file extension '" + path.extension().string() +
                             "' (known: " + kKnownExtensions + ")");
}

CoarseMap coarse_map_from_image(const Image& image, const fs::path& path) {
  return as_coarse_map(classify_image(image, path, classify_as_is, CoarseMap::kMaxSideCells, kTooLargeHint), path);
}

CoarseMap load_coarse_map(const fs::path& path) {
  switch (map_file_kind(path)) {
    case MapFileKind::kCmap: return read_cmap(path);
    case MapFileKind::kImage: return load_image_as_is(path);
    case MapFileKind::kRosYaml: return load_ros_as_is(path);
  }
  throw MapIoError(path, "unhandled map file kind");
}

void save_coarse_map(const CoarseMap& map, const fs::path& path) {
  const MapFileKind kind = map_file_kind(path);
  if (map.empty()) throw MapIoError(path, "cannot save an empty map");
  check_output_path(path);
  switch (kind) {
    case MapFileKind::kCmap:
      write_cmap(map, path);
      return;
    case MapFileKind::kImage:
      save_image(map, path);
      return;
    case MapFileKind::kRosYaml:
      save_ros_map(map, path, map.metadata().nominal_cell_size_m.value_or(1.0));
      return;
  }
}

}  // namespace cmn
