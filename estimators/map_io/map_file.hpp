#pragma once
// One entry point for reading and writing coarse maps by file extension:
//   .cmap                   the binary format (docs/cmap-format.md)
//   .png .pgm .bmp .jpg .jpeg  an image taken as-is, one pixel per cell: grey >= 128 free, darker
//                           occupied, fully transparent free (the thesis's coarse maps load so)
//   .yaml                   a ROS map_server map taken as-is, one pixel per cell (unknown kept)

#include <filesystem>

#include "estimators/coarse_map.hpp"

namespace cmn {

enum class MapFileKind { kCmap, kImage, kRosYaml };

// Throws MapIoError for an extension it does not know.
MapFileKind map_file_kind(const std::filesystem::path& path);

// Throws MapIoError naming the file and the reason.
CoarseMap load_coarse_map(const std::filesystem::path& path);
// Writes to .cmap, .png / .pgm / .bmp (0 occupied, 255 free, 128 unknown) or .yaml (+ .pgm).
// Nothing is left behind on failure. Throws MapIoError.
void save_coarse_map(const CoarseMap& map, const std::filesystem::path& path);

}  // namespace cmn
