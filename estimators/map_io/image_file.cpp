#include "estimators/map_io/image_file.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <string_view>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"

namespace cmn {

namespace {

bool starts_with(std::string_view data, std::string_view prefix) {
  return data.substr(0, prefix.size()) == prefix;
}

// The decoders print to stderr on a cut-short file and some return half an image; both are
// avoided by checking that the format's end marker is there.
void check_complete(const std::filesystem::path& path, std::string_view data) {
  if (data.empty()) throw MapIoError(path, "the file is empty");
  if (starts_with(data, "\x89PNG\r\n\x1a\n")) {
    // The last chunk of every PNG is IEND: length 0, type, CRC.
    if (data.size() < 20 || data.substr(data.size() - 12, 8) != std::string_view("\0\0\0\0IEND", 8))
      throw MapIoError(path, "truncated PNG (no IEND chunk at the end)");
    return;
  }
  if (starts_with(data, "\xff\xd8")) {
    // JPEG ends with EOI (FF D9); tolerate a little trailing padding after it.
    const std::string_view tail = data.substr(data.size() - std::min<std::size_t>(data.size(), 4096));
    if (tail.find("\xff\xd9") == std::string_view::npos)
      throw MapIoError(path, "truncated JPEG (no end-of-image marker)");
    return;
  }
  if (starts_with(data, "BM")) {
    if (data.size() < 14) throw MapIoError(path, "truncated BMP header");
    std::uint32_t declared = 0;
    std::memcpy(&declared, data.data() + 2, 4);  // little-endian file size
    if (declared > data.size()) throw MapIoError(path, "truncated BMP (shorter than its header says)");
    return;
  }
  if (data.size() >= 2 && data[0] == 'P' && data[1] >= '1' && data[1] <= '6') return;  // checked on decode
  throw MapIoError(path, "not an image this tool reads (PNG, JPEG, PGM/PPM or BMP expected)");
}

// Netpbm headers state the size, so an absurd or short one is caught before allocating.
void check_netpbm(const std::filesystem::path& path, std::string_view data) {
  if (data.size() < 2 || data[0] != 'P' || data[1] < '1' || data[1] > '6') return;
  std::size_t i = 2;
  long fields[3] = {0, 0, 255};
  const int wanted = (data[1] == '1' || data[1] == '4') ? 2 : 3;
  for (int f = 0; f < wanted; ++f) {
    while (i < data.size() && (std::isspace(static_cast<unsigned char>(data[i])) || data[i] == '#')) {
      if (data[i] == '#') while (i < data.size() && data[i] != '\n') ++i;
      else ++i;
    }
    long v = 0;
    bool any = false;
    while (i < data.size() && std::isdigit(static_cast<unsigned char>(data[i])) && v < 1'000'000'000) {
      v = v * 10 + (data[i++] - '0');
      any = true;
    }
    if (!any) throw MapIoError(path, "malformed PGM/PPM header");
    fields[f] = v;
  }
  if (fields[0] <= 0 || fields[1] <= 0) throw MapIoError(path, "image of 0 size");
  if (fields[0] > kMaxImageSidePx || fields[1] > kMaxImageSidePx) {
    throw MapIoError(path, "image is " + std::to_string(fields[0]) + "x" + std::to_string(fields[1]) +
                               " px, over " + std::to_string(kMaxImageSidePx) + " px a side");
  }
  if (data[1] == '5' || data[1] == '6') {
    const std::size_t channels = data[1] == '6' ? 3 : 1;
    const std::size_t bytes_per = fields[2] > 255 ? 2 : 1;
    const std::size_t body = static_cast<std::size_t>(fields[0]) * static_cast<std::size_t>(fields[1]) *
                             channels * bytes_per;
    if (data.size() < i + 1 + body) throw MapIoError(path, "truncated PGM/PPM (body shorter than its header says)");
  }
}

void check_side(const std::filesystem::path& path, std::uint64_t w, std::uint64_t h) {
  if (w == 0 || h == 0) throw MapIoError(path, "image of 0 size");
  if (w > kMaxImageSidePx || h > kMaxImageSidePx) {
    throw MapIoError(path, "image is " + std::to_string(w) + "x" + std::to_string(h) + " px, over " +
                               std::to_string(kMaxImageSidePx) + " px a side");
  }
}

std::uint32_t big_endian(std::string_view d, std::size_t at, int bytes) {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<std::uint8_t>(d[at + static_cast<std::size_t>(i)]);
  return v;
}

// PNG and JPEG state their size in a header: an absurd one is refused before the decoder
// allocates for it.
void check_declared_size(const std::filesystem::path& path, std::string_view d) {
  if (starts_with(d, "\x89PNG\r\n\x1a\n")) {
    if (d.size() < 24 || d.substr(12, 4) != "IHDR") throw MapIoError(path, "PNG without an IHDR header");
    check_side(path, big_endian(d, 16, 4), big_endian(d, 20, 4));
    return;
  }
  if (!starts_with(d, "\xff\xd8")) return;
  // Walk the marker segments up to the first start-of-frame (SOF0..SOF15 but DHT, JPG, DAC).
  std::size_t i = 2;
  while (i + 4 <= d.size()) {
    if (static_cast<std::uint8_t>(d[i]) != 0xff) return;  // let the decoder judge
    const std::uint8_t marker = static_cast<std::uint8_t>(d[i + 1]);
    if (marker == 0xff) { ++i; continue; }
    const std::uint32_t len = big_endian(d, i + 2, 2);
    const bool sof = marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 && marker != 0xc8 && marker != 0xcc;
    if (sof) {
      if (i + 9 > d.size()) throw MapIoError(path, "truncated JPEG header");
      check_side(path, big_endian(d, i + 7, 2), big_endian(d, i + 5, 2));
      return;
    }
    if (marker == 0xda || len < 2) return;
    i += 2 + len;
  }
}

}  // namespace

void write_png(const std::filesystem::path& path, const cv::Mat& image) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext != ".png") throw MapIoError(path, "a picture must be written as .png");
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw MapIoError(path, "cannot encode the PNG");
  write_file_atomically(path, bytes);
}

cv::Mat read_image(const std::filesystem::path& path) {
  const std::string data = read_file(path);
  check_complete(path, data);
  check_netpbm(path, data);
  check_declared_size(path, data);
  // A phone photo is stored as the sensor saw it, with an EXIF tag saying how to turn it; the
  // user drew and looks at it upright. JPEG has no alpha, so reading it as colour (which applies
  // the tag) loses nothing; every other format keeps its channels and depth.
  const int flags = starts_with(data, "\xff\xd8") ? cv::IMREAD_COLOR : cv::IMREAD_UNCHANGED;
  cv::Mat image;
  try {
    const cv::Mat raw(1, static_cast<int>(data.size()), CV_8U, const_cast<char*>(data.data()));
    image = cv::imdecode(raw, flags);  // imdecode only reads `raw`
  } catch (const cv::Exception& e) {
    throw MapIoError(path, "cannot decode the image: " + e.msg);
  }
  if (image.empty()) throw MapIoError(path, "cannot decode the image (corrupt or unsupported)");
  if (image.cols > kMaxImageSidePx || image.rows > kMaxImageSidePx) {
    throw MapIoError(path, "image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                               " px, over " + std::to_string(kMaxImageSidePx) + " px a side");
  }
  return image;
}

}  // namespace cmn
