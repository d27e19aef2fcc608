#include "estimators/map_io/image.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <stdexcept>
#include <string>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/netpbm.hpp"
#include "estimators/map_io/png_codec.hpp"

namespace cmn {

namespace {

bool starts_with(std::string_view data, std::string_view prefix) { return data.substr(0, prefix.size()) == prefix; }

// Formats recognised by their first bytes so that the refusal names them; `hint` says where to go.
struct RefusedFormat {
  std::string_view name;
  bool (*matches)(std::string_view);
  std::string_view hint;
};

constexpr std::string_view kImportHint = "photos are imported with cmn-map";  // cmn-map reads these (photo.hpp)
constexpr std::string_view kConvertHint = "convert it to PNG";

constexpr std::array<RefusedFormat, 8> kRefused = {{
    {"a JPEG", [](std::string_view d) { return starts_with(d, "\xff\xd8"); }, kImportHint},
    {"a BMP", [](std::string_view d) { return starts_with(d, "BM"); }, kImportHint},
    {"a PBM bitmap (P1 / P4)", [](std::string_view d) { return starts_with(d, "P1") || starts_with(d, "P4"); },
     kImportHint},
    {"a GIF", [](std::string_view d) { return starts_with(d, "GIF87a") || starts_with(d, "GIF89a"); }, kConvertHint},
    {"a TIFF",
     [](std::string_view d) {
       return starts_with(d, std::string_view("II*\0", 4)) || starts_with(d, std::string_view("MM\0*", 4));
     },
     kConvertHint},
    {"a WebP", [](std::string_view d) { return d.size() >= 12 && starts_with(d, "RIFF") && d.substr(8, 4) == "WEBP"; },
     kConvertHint},
    {"a JPEG 2000", [](std::string_view d) { return starts_with(d, std::string_view("\0\0\0\x0cjP  ", 8)); },
     kConvertHint},
    {"a PAM or PFM (P7 / Pf / PF)",
     [](std::string_view d) { return starts_with(d, "P7") || starts_with(d, "Pf") || starts_with(d, "PF"); },
     kConvertHint},
}};

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

Canvas::Canvas(int w, int h, Rgb fill) : width(w), height(h) {
  if (w < 0 || h < 0) {
    throw std::invalid_argument("a canvas of " + std::to_string(w) + "x" + std::to_string(h) + " px");
  }
  rgb.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
  for (std::size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = fill.r;
    rgb[i + 1] = fill.g;
    rgb[i + 2] = fill.b;
  }
}

Image decode_image(std::string_view bytes, const std::filesystem::path& path) {
  if (bytes.empty()) throw MapIoError(path, "the file is empty");
  if (starts_with(bytes, png_codec::kSignature)) return png_codec::decode(bytes, path);
  if (netpbm::is_greymap_or_pixmap(bytes)) return netpbm::decode(bytes, path);
  for (const RefusedFormat& f : kRefused) {
    if (f.matches(bytes)) {
      throw MapIoError(path, std::string(f.name) + ": cmnd reads PNG and PGM/PPM map images; " + std::string(f.hint));
    }
  }
  throw MapIoError(path, "not an image cmnd reads (PNG or PGM/PPM expected)");
}

Image read_image(const std::filesystem::path& path) { return decode_image(read_file(path), path); }

std::vector<std::uint8_t> encode_png(const Canvas& canvas) {
  if (canvas.rgb.size() != static_cast<std::size_t>(canvas.width) * static_cast<std::size_t>(canvas.height) * 3) {
    throw std::invalid_argument("encode_png: the canvas holds " + std::to_string(canvas.rgb.size()) + " bytes for " +
                                std::to_string(canvas.width) + "x" + std::to_string(canvas.height) + " px");
  }
  return png_codec::encode(canvas.width, canvas.height, 3, canvas.rgb.data());
}

std::vector<std::uint8_t> encode_grey_png(int width, int height, const std::vector<std::uint8_t>& grey) {
  if (width < 0 || height < 0 || grey.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    throw std::invalid_argument("encode_grey_png: " + std::to_string(grey.size()) + " samples for " +
                                std::to_string(width) + "x" + std::to_string(height) + " px");
  }
  return png_codec::encode(width, height, 1, grey.data());
}

void write_png(const std::filesystem::path& path, const Canvas& canvas) {
  if (lower_extension(path) != ".png") throw MapIoError(path, "a picture must be written as .png");
  std::vector<std::uint8_t> bytes;
  try {
    bytes = encode_png(canvas);
  } catch (const std::exception& e) {
    throw MapIoError(path, std::string("cannot encode the PNG: ") + e.what());
  }
  write_file_atomically(path, bytes);
}

}  // namespace cmn
