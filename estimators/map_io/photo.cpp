#include "estimators/map_io/photo.hpp"

#include <algorithm>
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"

namespace cmn {

namespace {

bool starts_with(std::string_view data, std::string_view prefix) { return data.substr(0, prefix.size()) == prefix; }

// What image.hpp decodes itself: PNG, and PGM / PPM (P2, P3, P5, P6).
bool read_without_opencv(std::string_view d) {
  if (starts_with(d, "\x89PNG\r\n\x1a\n")) return true;
  return d.size() >= 2 && d[0] == 'P' && (d[1] == '2' || d[1] == '3' || d[1] == '5' || d[1] == '6');
}

bool is_jpeg(std::string_view d) { return starts_with(d, "\xff\xd8"); }
bool is_bmp(std::string_view d) { return starts_with(d, "BM"); }
bool is_pbm(std::string_view d) { return starts_with(d, "P1") || starts_with(d, "P4"); }

std::string size_text(std::uint64_t w, std::uint64_t h) { return std::to_string(w) + "x" + std::to_string(h); }

void check_side(const std::filesystem::path& path, std::uint64_t w, std::uint64_t h) {
  if (w == 0 || h == 0) throw MapIoError(path, "image of 0 size");
  if (w > kMaxImageSidePx || h > kMaxImageSidePx) {
    throw MapIoError(path, "image is " + size_text(w, h) + " px, over " + std::to_string(kMaxImageSidePx) + " px a side");
  }
}

std::uint32_t big_endian(std::string_view d, std::size_t at, int bytes) {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<std::uint8_t>(d[at + static_cast<std::size_t>(i)]);
  return v;
}

// OpenCV's decoders print to stderr on a cut-short file and some return half an image; both are
// avoided by checking that the format's end is there.
void check_complete(const std::filesystem::path& path, std::string_view d) {
  if (is_jpeg(d)) {
    // JPEG ends with EOI (FF D9); tolerate a little trailing padding after it.
    const std::string_view tail = d.substr(d.size() - std::min<std::size_t>(d.size(), 4096));
    if (tail.find("\xff\xd9") == std::string_view::npos) throw MapIoError(path, "truncated JPEG (no end-of-image marker)");
    return;
  }
  if (is_bmp(d)) {
    if (d.size() < 14) throw MapIoError(path, "truncated BMP header");
    std::uint32_t declared = 0;
    std::memcpy(&declared, d.data() + 2, 4);  // little-endian file size
    if (declared > d.size()) throw MapIoError(path, "truncated BMP (shorter than its header says)");
    return;
  }
  if (is_pbm(d)) return;
  throw MapIoError(path, "not an image this tool reads (PNG, JPEG, PGM/PPM/PBM or BMP expected)");
}

// A PBM header states the size (two decimal fields after the magic), so an absurd one is caught
// before OpenCV allocates for it.
void check_pbm_size(const std::filesystem::path& path, std::string_view d) {
  std::size_t i = 2;
  std::uint64_t fields[2] = {0, 0};
  for (std::uint64_t& field : fields) {
    while (i < d.size() && (std::isspace(static_cast<unsigned char>(d[i])) || d[i] == '#')) {
      if (d[i] == '#') {
        while (i < d.size() && d[i] != '\n') ++i;
      } else {
        ++i;
      }
    }
    bool any = false;
    while (i < d.size() && std::isdigit(static_cast<unsigned char>(d[i])) && field < 1'000'000'000) {
      field = field * 10 + static_cast<std::uint64_t>(d[i++] - '0');
      any = true;
    }
    if (!any) throw MapIoError(path, "malformed PBM header");
  }
  check_side(path, fields[0], fields[1]);
}

// JPEG states its size in the first start-of-frame segment: an absurd one is refused before the
// decoder allocates for it.
void check_jpeg_size(const std::filesystem::path& path, std::string_view d) {
  std::size_t i = 2;
  while (i + 4 <= d.size()) {
    if (static_cast<std::uint8_t>(d[i]) != 0xff) return;  // let the decoder judge
    const std::uint8_t marker = static_cast<std::uint8_t>(d[i + 1]);
    if (marker == 0xff) {
      ++i;
      continue;
    }
    const std::uint32_t len = big_endian(d, i + 2, 2);
    // SOF0..SOF15, which are C0..CF but DHT (C4), JPG (C8) and DAC (CC).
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

cv::Mat decode_with_opencv(const std::filesystem::path& path, const std::string& data) {
  check_complete(path, data);
  if (is_pbm(data)) check_pbm_size(path, data);
  if (is_jpeg(data)) check_jpeg_size(path, data);
  // JPEG has no alpha, so reading it as colour (which applies the EXIF tag) loses nothing; every
  // other format keeps its channels and depth.
  const int flags = is_jpeg(data) ? cv::IMREAD_COLOR : cv::IMREAD_UNCHANGED;
  cv::Mat image;
  try {
    const cv::Mat raw(1, static_cast<int>(data.size()), CV_8U, const_cast<char*>(data.data()));
    image = cv::imdecode(raw, flags);  // imdecode only reads `raw`
  } catch (const cv::Exception& e) {
    throw MapIoError(path, "cannot decode the image: " + e.msg);
  }
  if (image.empty()) throw MapIoError(path, "cannot decode the image (corrupt or unsupported)");
  check_side(path, static_cast<std::uint64_t>(image.cols), static_cast<std::uint64_t>(image.rows));
  return image;
}

// Copies one pixel's samples from Image order (grey, grey + alpha, RGB, RGBA) to OpenCV order.
template <typename T>
void image_to_mat(const Image& image, cv::Mat& out) {
  const auto c = static_cast<std::size_t>(image.channels);
  const int oc = out.channels();
  for (int y = 0; y < image.height; ++y) {
    T* row = out.ptr<T>(y);
    const std::uint16_t* src = image.samples.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width) * c;
    for (int x = 0; x < image.width; ++x, src += c) {
      T* px = row + static_cast<std::ptrdiff_t>(x) * oc;
      switch (image.channels) {
        case 1: px[0] = static_cast<T>(src[0]); break;
        case 2: px[0] = px[1] = px[2] = static_cast<T>(src[0]); px[3] = static_cast<T>(src[1]); break;
        case 3: px[0] = static_cast<T>(src[2]); px[1] = static_cast<T>(src[1]); px[2] = static_cast<T>(src[0]); break;
        default:
          px[0] = static_cast<T>(src[2]);
          px[1] = static_cast<T>(src[1]);
          px[2] = static_cast<T>(src[0]);
          px[3] = static_cast<T>(src[3]);
          break;
      }
    }
  }
}

template <typename T>
void mat_to_image(const cv::Mat& mat, Image& out) {
  const int c = mat.channels();
  std::size_t i = 0;
  for (int y = 0; y < mat.rows; ++y) {
    const T* row = mat.ptr<T>(y);
    for (int x = 0; x < mat.cols; ++x) {
      const T* px = row + static_cast<std::ptrdiff_t>(x) * c;
      if (c == 1) {
        out.samples[i++] = px[0];
        continue;
      }
      out.samples[i++] = px[2];
      out.samples[i++] = px[1];
      out.samples[i++] = px[0];
      if (c == 4) out.samples[i++] = px[3];
    }
  }
}

}  // namespace

cv::Mat read_photo(const std::filesystem::path& path) {
  const std::string data = read_file(path);
  if (data.empty()) throw MapIoError(path, "the file is empty");
  if (read_without_opencv(data)) return to_mat(decode_image(data, path));
  return decode_with_opencv(path, data);
}

cv::Mat to_mat(const Image& image) {
  if (image.empty()) return {};
  const bool consistent = image.width > 0 && image.height > 0 && image.channels >= 1 && image.channels <= 4 &&
                          (image.bit_depth == 8 || image.bit_depth == 16) &&
                          image.samples.size() == static_cast<std::size_t>(image.width) *
                                                      static_cast<std::size_t>(image.height) *
                                                      static_cast<std::size_t>(image.channels);
  if (!consistent) {
    throw std::invalid_argument("to_mat: an image of " + size_text(static_cast<std::uint64_t>(image.width), static_cast<std::uint64_t>(image.height)) + " px, " +
                                std::to_string(image.channels) + " channels of " + std::to_string(image.bit_depth) +
                                " bits and " + std::to_string(image.samples.size()) + " samples");
  }
  const int channels = image.channels == 2 ? 4 : image.channels;
  cv::Mat out(image.height, image.width, CV_MAKETYPE(image.bit_depth == 16 ? CV_16U : CV_8U, channels));
  if (image.bit_depth == 16) {
    image_to_mat<std::uint16_t>(image, out);
  } else {
    image_to_mat<std::uint8_t>(image, out);
  }
  return out;
}

cv::Mat to_mat(const Canvas& canvas) {
  cv::Mat out(canvas.height, canvas.width, CV_8UC3);
  for (int y = 0; y < canvas.height; ++y) {
    auto* row = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < canvas.width; ++x) {
      const Rgb c = canvas.at(x, y);
      row[x] = cv::Vec3b(c.b, c.g, c.r);
    }
  }
  return out;
}

Canvas from_mat(const cv::Mat& bgr) {
  if (bgr.depth() != CV_8U || (bgr.channels() != 1 && bgr.channels() != 3 && bgr.channels() != 4)) {
    throw std::invalid_argument("from_mat: expected an 8-bit grey, BGR or BGRA image, got type " +
                                std::to_string(bgr.type()));
  }
  Canvas canvas(bgr.cols, bgr.rows);
  const int c = bgr.channels();
  for (int y = 0; y < bgr.rows; ++y) {
    const std::uint8_t* row = bgr.ptr<std::uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const std::uint8_t* px = row + static_cast<std::ptrdiff_t>(x) * c;
      canvas.set(x, y, c == 1 ? Rgb{px[0], px[0], px[0]} : Rgb{px[2], px[1], px[0]});
    }
  }
  return canvas;
}

Image to_image(const cv::Mat& mat) {
  const bool known_depth = mat.depth() == CV_8U || mat.depth() == CV_16U;
  if (!known_depth || (mat.channels() != 1 && mat.channels() != 3 && mat.channels() != 4)) {
    throw std::invalid_argument("to_image: expected an 8- or 16-bit grey, BGR or BGRA image, got type " +
                                std::to_string(mat.type()));
  }
  Image image;
  image.width = mat.cols;
  image.height = mat.rows;
  image.channels = mat.channels();
  image.bit_depth = mat.depth() == CV_16U ? 16 : 8;
  image.samples.resize(static_cast<std::size_t>(mat.cols) * static_cast<std::size_t>(mat.rows) *
                       static_cast<std::size_t>(mat.channels()));
  if (image.bit_depth == 16) {
    mat_to_image<std::uint16_t>(mat, image);
  } else {
    mat_to_image<std::uint8_t>(mat, image);
  }
  return image;
}

}  // namespace cmn
