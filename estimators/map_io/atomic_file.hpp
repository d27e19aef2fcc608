#pragma once
// Writing output files so that a failure leaves nothing behind: write to a temporary file in the
// destination folder, then rename over the target. Throws MapIoError naming the target.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

namespace cmn {

void write_file_atomically(const std::filesystem::path& target, std::span<const std::uint8_t> bytes);

// Reads a whole file (refusing files over `max_bytes`). Throws MapIoError.
std::string read_file(const std::filesystem::path& path, std::size_t max_bytes = 256u << 20);

}  // namespace cmn
