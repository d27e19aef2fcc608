#pragma once
// One entry point for reading and writing coarse maps by file extension (case-insensitive):
//   .cmap                      the binary format (docs/cmap-format.md)
//   .png .pgm .bmp .jpg .jpeg  an image taken as-is, one pixel per cell: grey (mean of the colour
//                              channels, 16-bit scaled) >= 128 free, darker occupied, fully
//                              transparent free (the thesis's coarse maps load so). Read with
//                              image.hpp, so a PNG or PGM / PPM whatever its name; a JPEG or BMP is
//                              refused by name (cmn-map convert imports those, photo.hpp)
//   .yaml .yml                 a ROS map_server map taken as-is (load_world_map), one pixel per
//                              cell, unknown kept; nominal cell size = its resolution
// Images and ROS maps must be at most CoarseMap::kMaxSideCells a side; larger ones are world maps to
// be downscaled with `cmn-map convert`. A loaded image or YAML records its file name as the map's
// metadata source.

#include <filesystem>

#include "estimators/coarse_map.hpp"
#include "estimators/map_io/image.hpp"

namespace cmn {

enum class MapFileKind { kCmap, kImage, kRosYaml };

// Throws MapIoError (listing the known extensions) for an extension it does not know.
MapFileKind map_file_kind(const std::filesystem::path& path);

// Throws MapIoError naming the file and the reason.
CoarseMap load_coarse_map(const std::filesystem::path& path);
// Writes to .cmap, .png / .pgm (8-bit grey: 0 occupied, 255 free, 128 unknown; an image has no
// unknown class on reading, so 128 reads back as free: use .cmap or .yaml to keep unknown) or .yaml
// (+ .pgm, save_ros_map with the map's nominal cell size, or 1.0). JPEG (lossy) and BMP (not read
// back) are refused. Nothing is left behind on failure. Throws MapIoError.
void save_coarse_map(const CoarseMap& map, const std::filesystem::path& path);

// An image decoded already, taken as-is as load_coarse_map takes an image file (at most
// CoarseMap::kMaxSideCells a side): for cmn-map, which decodes photo formats that image.hpp refuses.
// `path` names the image in errors and in the map's metadata source. Throws MapIoError.
CoarseMap coarse_map_from_image(const Image& image, const std::filesystem::path& path);

}  // namespace cmn
