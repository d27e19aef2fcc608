#pragma once
// `.cmap`: the tiny binary coarse-map format. Byte layout: docs/cmap-format.md.

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "estimators/coarse_map.hpp"

namespace cmn {

std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t seed = 0);

std::vector<std::uint8_t> encode_cmap(const CoarseMap& map);
// `name` only labels errors. Throws MapIoError (bad magic, version, CRC, truncated body, sizes).
CoarseMap decode_cmap(std::span<const std::uint8_t> bytes, const std::filesystem::path& name);

CoarseMap read_cmap(const std::filesystem::path& path);
void write_cmap(const CoarseMap& map, const std::filesystem::path& path);

}  // namespace cmn
