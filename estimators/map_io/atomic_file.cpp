#include "estimators/map_io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include "estimators/map_io/map_io_error.hpp"

namespace cmn {

namespace {

std::string errno_text(int e) { return std::generic_category().message(e); }

}  // namespace

void write_file_atomically(const std::filesystem::path& target,
                           std::span<const std::uint8_t> bytes) {
  const std::filesystem::path dir =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::string tmpl = (dir / ("." + target.filename().string() + ".XXXXXX")).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) throw MapIoError(target, "cannot create the output file: " + errno_text(errno));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      ::unlink(tmpl.c_str());
      throw MapIoError(target, "cannot write the output file: " + errno_text(e));
    }
    done += static_cast<std::size_t>(n);
  }
  // mkstemp creates 0600; an output map is an ordinary readable file. (Querying the umask would
  // need umask(), which is process-wide and racy, so use the common 0644.)
  ::fchmod(fd, 0644);
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    throw MapIoError(target, "cannot write the output file: " + errno_text(e));
  }
  if (::rename(tmpl.c_str(), target.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    throw MapIoError(target, "cannot write the output file: " + errno_text(e));
  }
}

std::string read_file(const std::filesystem::path& path, std::size_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw MapIoError(path, "no such file");
  if (std::filesystem::is_directory(path, ec)) throw MapIoError(path, "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MapIoError(path, "cannot open for reading: " + errno_text(errno));
  std::string data;
  char buf[65536];
  while (in) {
    in.read(buf, sizeof buf);
    data.append(buf, static_cast<std::size_t>(in.gcount()));
    if (data.size() > max_bytes) {
      throw MapIoError(path, "file is larger than " + std::to_string(max_bytes) + " bytes");
    }
  }
  if (in.bad()) throw MapIoError(path, "read error");
  return data;
}

}  // namespace cmn
