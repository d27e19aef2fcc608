#pragma once
// The one exception every map reader and writer throws: it names the file and the reason, so a
// binary can print `what()` as its one-line error and exit 2 (docs/DESIGN.md §6.1).

#include <filesystem>
#include <stdexcept>
#include <string>

namespace cmn {

class MapIoError : public std::runtime_error {
 public:
  MapIoError(const std::filesystem::path& file, const std::string& reason)
      : std::runtime_error(file.string() + ": " + reason), file_(file), reason_(reason) {}
  const std::filesystem::path& file() const { return file_; }
  const std::string& reason() const { return reason_; }

 private:
  std::filesystem::path file_;
  std::string reason_;
};

}  // namespace cmn
