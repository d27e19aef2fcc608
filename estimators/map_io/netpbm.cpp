#include "estimators/map_io/netpbm.hpp"

#include <cstdint>
#include <new>
#include <optional>
#include <string>

#include "estimators/map_io/map_io_error.hpp"

namespace cmn::netpbm {

namespace {

constexpr int kMaxHeaderDigits = 9;  // a side over kMaxImageSidePx is refused anyway
constexpr std::uint32_t kMaxMaxval = 65535;

struct Format {
  const char* name;  // for messages
  int channels;
  bool ascii;
};

std::optional<Format> format_of(std::string_view d) {
  if (d.size() < 2 || d[0] != 'P') return std::nullopt;
  switch (d[1]) {
    case '2': return Format{"PGM", 1, true};
    case '5': return Format{"PGM", 1, false};
    case '3': return Format{"PPM", 3, true};
    case '6': return Format{"PPM", 3, false};
    default: return std::nullopt;
  }
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Walks the bytes of one file; every failure names the file and the format.
class Cursor {
 public:
  Cursor(std::string_view d, const std::filesystem::path& path, const Format& f) : d_(d), path_(path), f_(f) {}

  std::size_t pos() const { return pos_; }
  std::size_t left() const { return d_.size() - pos_; }
  bool at_end() const { return pos_ >= d_.size(); }
  char peek() const { return d_[pos_]; }
  void skip(std::size_t n) { pos_ += n; }

  // Whitespace and `#` comments (to the end of the line). True if any was skipped.
  bool skip_separators() {
    const std::size_t start = pos_;
    while (!at_end()) {
      if (peek() == '#') {
        while (!at_end() && peek() != '\n' && peek() != '\r') ++pos_;
      } else if (is_space(peek())) {
        ++pos_;
      } else {
        break;
      }
    }
    return pos_ != start;
  }

  // A header field: separators, then a decimal number.
  std::uint32_t header_field(const char* what) {
    if (!skip_separators() && !at_end()) fail_header(std::string("no whitespace before the ") + what);
    if (at_end()) throw MapIoError(path_, std::string("truncated ") + f_.name + " header (it ends before the " + what + ")");
    if (!is_digit(peek())) fail_header(std::string("expected the ") + what + ", found " + shown(peek()));
    std::uint32_t v = 0;
    int digits = 0;
    while (!at_end() && is_digit(peek())) {
      if (++digits > kMaxHeaderDigits) fail_header(std::string("the ") + what + " has more than 9 digits");
      v = v * 10 + static_cast<std::uint32_t>(peek() - '0');
      ++pos_;
    }
    return v;
  }

  // A plain-format sample: separators, then a decimal number not over `maxval`.
  std::uint32_t ascii_sample(std::uint32_t maxval, std::size_t index) {
    skip_separators();
    if (at_end()) throw MapIoError(path_, std::string("truncated ") + f_.name + " (it ends at sample " + std::to_string(index) + ")");
    if (!is_digit(peek())) {
      throw MapIoError(path_, std::string("corrupt ") + f_.name + ": " + shown(peek()) + " at byte " + std::to_string(pos_) +
                                  " where a sample should be");
    }
    std::uint32_t v = 0;
    while (!at_end() && is_digit(peek())) {
      if (v <= kMaxMaxval) v = v * 10 + static_cast<std::uint32_t>(peek() - '0');
      ++pos_;
    }
    if (v > maxval) fail_sample(v, maxval, index);
    return v;
  }

  [[noreturn]] void fail_header(const std::string& why) const {
    throw MapIoError(path_, std::string("malformed ") + f_.name + " header: " + why);
  }
  [[noreturn]] void fail_sample(std::uint32_t v, std::uint32_t maxval, std::size_t index) const {
    throw MapIoError(path_, std::string("corrupt ") + f_.name + ": sample " + std::to_string(index) + " is " +
                                (v > kMaxMaxval ? std::string("over 65535") : std::to_string(v)) + ", over its maxval " +
                                std::to_string(maxval));
  }

 private:
  static std::string shown(char c) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x21 && u < 0x7f) return std::string("'") + c + "'";
    return "byte " + std::to_string(u);
  }

  std::string_view d_;
  const std::filesystem::path& path_;
  const Format& f_;
  std::size_t pos_ = 2;  // after the magic number
};

struct Header {
  std::uint32_t width = 0, height = 0, maxval = 0;
};

Header read_header(Cursor& c, const std::filesystem::path& path, const Format& f) {
  Header h;
  h.width = c.header_field("width");
  h.height = c.header_field("height");
  h.maxval = c.header_field("maxval");
  const std::string size = std::to_string(h.width) + "x" + std::to_string(h.height);
  if (h.width == 0 || h.height == 0) throw MapIoError(path, "image of 0 size (" + size + " px)");
  if (h.width > kMaxImageSidePx || h.height > kMaxImageSidePx) {
    throw MapIoError(path, "image is " + size + " px, over " + std::to_string(kMaxImageSidePx) + " px a side");
  }
  if (h.maxval == 0 || h.maxval > kMaxMaxval) {
    throw MapIoError(path, std::string(f.name) + " maxval " + std::to_string(h.maxval) + " is outside 1..65535");
  }
  // Exactly one whitespace byte separates the header from the raster (which may begin with one).
  if (c.at_end() || !is_space(c.peek())) {
    if (c.at_end()) throw MapIoError(path, std::string("truncated ") + f.name + " (nothing after the header)");
    c.fail_header("no whitespace after the maxval");
  }
  c.skip(1);
  return h;
}

// Scales 0..maxval to 0..full with rounding; identity when maxval == full.
std::uint16_t scaled(std::uint32_t v, std::uint32_t maxval, std::uint32_t full) {
  if (maxval == full) return static_cast<std::uint16_t>(v);
  return static_cast<std::uint16_t>((static_cast<std::uint64_t>(v) * full + maxval / 2) / maxval);
}

}  // namespace

bool is_greymap_or_pixmap(std::string_view bytes) { return format_of(bytes).has_value(); }

Image decode(std::string_view bytes, const std::filesystem::path& path) {
  const std::optional<Format> format = format_of(bytes);
  if (!format) throw MapIoError(path, "not a PGM or PPM (P2, P3, P5 or P6)");
  const Format& f = *format;
  Cursor c(bytes, path, f);
  const Header h = read_header(c, path, f);

  Image image;
  image.width = static_cast<int>(h.width);
  image.height = static_cast<int>(h.height);
  image.channels = f.channels;
  image.bit_depth = h.maxval > 255 ? 16 : 8;
  const std::uint32_t full = image.bit_depth == 16 ? 65535 : 255;
  const std::size_t count = static_cast<std::size_t>(h.width) * h.height * static_cast<std::size_t>(f.channels);
  const std::size_t bytes_per_sample = image.bit_depth == 16 ? 2 : 1;
  // The body must be there before anything is allocated for it: binary samples take their bytes,
  // plain ones at least a digit and a separator each.
  const std::size_t needed = f.ascii ? 2 * count - 1 : count * bytes_per_sample;
  if (c.left() < needed) {
    throw MapIoError(path, std::string("truncated ") + f.name + " (body shorter than its header says: " +
                               std::to_string(h.width) + "x" + std::to_string(h.height) + " px need " +
                               (f.ascii ? "at least " : "") + std::to_string(needed) + " bytes, " +
                               std::to_string(c.left()) + " are there)");
  }
  try {
    image.samples.resize(count);
  } catch (const std::bad_alloc&) {
    throw MapIoError(path, "the " + std::to_string(h.width) + "x" + std::to_string(h.height) + " px image does not fit in memory");
  }

  if (f.ascii) {
    for (std::size_t i = 0; i < count; ++i) image.samples[i] = scaled(c.ascii_sample(h.maxval, i), h.maxval, full);
    return image;
  }
  const auto* raster = reinterpret_cast<const std::uint8_t*>(bytes.data() + c.pos());
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t v = bytes_per_sample == 2 ? (std::uint32_t{raster[2 * i]} << 8) | raster[2 * i + 1] : raster[i];
    if (v > h.maxval) c.fail_sample(v, h.maxval, i);
    image.samples[i] = scaled(v, h.maxval, full);
  }
  return image;
}

}  // namespace cmn::netpbm
