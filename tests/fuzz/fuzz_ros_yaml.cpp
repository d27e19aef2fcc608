// libFuzzer target: read_ros_map_yaml on arbitrary file contents. Only MapIoError may escape the
// reader; any other exception (yaml-cpp's own, std::bad_any_cast, ...) or a sanitizer report is a
// bug. The input is written as map.yaml into one temporary folder per process, beside a map.png so
// that the thesis-format branch (image = same stem) is reached too.

#include <stdlib.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/world_map.hpp"

namespace {

const std::filesystem::path& fuzz_dir() {
  static const std::filesystem::path dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "cmn_fuzz_ros_yaml.XXXXXX").string();
    const char* made = ::mkdtemp(tmpl.data());
    if (made == nullptr) std::abort();
    std::ofstream(std::filesystem::path(made) / "map.png") << "stand-in: only its existence matters";
    return std::filesystem::path(made);
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path yaml = fuzz_dir() / "map.yaml";
  {
    std::ofstream out(yaml, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    cmn::read_ros_map_yaml(yaml);
  } catch (const cmn::MapIoError&) {
  }
  return 0;
}
