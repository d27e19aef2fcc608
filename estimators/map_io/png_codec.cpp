#include "estimators/map_io/png_codec.hpp"

#include <png.h>

#include <cstdio>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>

#include "estimators/map_io/map_io_error.hpp"

namespace cmn::png_codec {

namespace {

// ---- What libpng's callbacks share with us: plain data only (see the header). The error function
// gets the ErrorText, the read and write functions the whole context. ----

constexpr std::size_t kMessageBytes = 256;

struct ErrorText {
  char text[kMessageBytes] = "unknown libpng error";
};

struct ReadSource {
  ErrorText error;
  const unsigned char* data = nullptr;
  std::size_t size = 0;
  std::size_t pos = 0;
};

struct WriteSink {
  ErrorText error;
  std::vector<std::uint8_t>* out = nullptr;
};

[[noreturn]] void on_error(png_structp png, png_const_charp message) {
  auto* error = static_cast<ErrorText*>(png_get_error_ptr(png));
  std::snprintf(error->text, kMessageBytes, "%s", message != nullptr ? message : "unknown libpng error");
  png_longjmp(png, 1);
}

// A warning (a bad ancillary chunk, extra data after the image) does not stop decoding.
void on_warning(png_structp /*png*/, png_const_charp /*message*/) {}

void read_bytes(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<ReadSource*>(png_get_io_ptr(png));
  if (n > src->size - src->pos) png_error(png, "the file ends inside a chunk");
  std::memcpy(out, src->data + src->pos, n);
  src->pos += n;
}

void write_bytes(png_structp png, png_bytep data, png_size_t n) {
  auto* sink = static_cast<WriteSink*>(png_get_io_ptr(png));
  bool stored = true;
  try {
    sink->out->insert(sink->out->end(), data, data + n);
  } catch (const std::bad_alloc&) {
    stored = false;
  }
  if (!stored) png_error(png, "out of memory");
}

void flush_bytes(png_structp /*png*/) {}

// ---- Checks on the raw bytes, before libpng sees them. ----

std::uint32_t big_endian_u32(std::string_view d, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<std::uint8_t>(d[at + i]);
  return v;
}

std::string size_text(std::uint64_t w, std::uint64_t h) { return std::to_string(w) + "x" + std::to_string(h); }

// A cut-short file is named as such (libpng would say "Read Error" or "Not enough image data"), and
// an absurd size is refused from IHDR before the decoder allocates for it.
void check_structure(std::string_view d, const std::filesystem::path& path) {
  constexpr std::size_t kIhdrEnd = 8 + 8 + 13 + 4;  // signature, IHDR length + type, data, CRC
  constexpr std::string_view kIend("\0\0\0\0IEND", 8);
  // The last chunk of every PNG is IEND: length 0, type, CRC.
  if (d.size() < kIhdrEnd + 12 || d.substr(d.size() - 12, 8) != kIend) {
    throw MapIoError(path, "truncated PNG (no IEND chunk at the end)");
  }
  if (d.substr(12, 4) != "IHDR") throw MapIoError(path, "PNG without an IHDR header");
  const std::uint32_t w = big_endian_u32(d, 16);
  const std::uint32_t h = big_endian_u32(d, 20);
  if (w == 0 || h == 0) throw MapIoError(path, "image of 0 size (" + size_text(w, h) + " px)");
  if (w > kMaxImageSidePx || h > kMaxImageSidePx) {
    throw MapIoError(path, "image is " + size_text(w, h) + " px, over " + std::to_string(kMaxImageSidePx) +
                               " px a side");
  }
}

// ---- Decoding, in two steps that each hold one setjmp. ----

// The decoded layout after the transforms.
struct Layout {
  png_uint_32 width = 0;
  png_uint_32 height = 0;
  int channels = 0;
  int bit_depth = 0;
  std::size_t row_bytes = 0;
  bool interlaced = false;
};

// Reads the chunks up to the image data and asks for 8- or 16-bit grey, grey + alpha, RGB or RGBA.
// False on a libpng error (the message is in the error context).
bool read_layout(png_structp png, png_infop info, Layout* layout) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  const int colour_type = png_get_color_type(png, info);
  if (colour_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour_type == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS) != 0) png_set_tRNS_to_alpha(png);
  layout->interlaced = png_get_interlace_type(png, info) != PNG_INTERLACE_NONE;
  if (layout->interlaced) png_set_interlace_handling(png);
  png_read_update_info(png, info);
  layout->width = png_get_image_width(png, info);
  layout->height = png_get_image_height(png, info);
  layout->channels = png_get_channels(png, info);
  layout->bit_depth = png_get_bit_depth(png, info);
  layout->row_bytes = png_get_rowbytes(png, info);
  return true;
}

// Big-endian 16-bit samples (PNG's order) or bytes to uint16.
void widen(const png_byte* row, std::size_t count, int bit_depth, std::uint16_t* out) {
  if (bit_depth == 16) {
    for (std::size_t i = 0; i < count; ++i) {
      out[i] = static_cast<std::uint16_t>((row[2 * i] << 8) | row[2 * i + 1]);
    }
  } else {
    for (std::size_t i = 0; i < count; ++i) out[i] = row[i];
  }
}

// Reads the image data and the chunks after it. An interlaced image needs all its rows at once
// (`rows` points into a buffer of height * row_bytes); otherwise `rows[0]` is one row's buffer,
// reused. False on a libpng error.
bool read_samples(png_structp png, const Layout* layout, png_bytepp rows, std::uint16_t* samples) {
  if (setjmp(png_jmpbuf(png))) return false;
  const std::size_t per_row = static_cast<std::size_t>(layout->width) * static_cast<std::size_t>(layout->channels);
  if (layout->interlaced) {
    png_read_image(png, rows);
    for (png_uint_32 y = 0; y < layout->height; ++y) widen(rows[y], per_row, layout->bit_depth, samples + y * per_row);
  } else {
    for (png_uint_32 y = 0; y < layout->height; ++y) {
      png_read_row(png, rows[0], nullptr);
      widen(rows[0], per_row, layout->bit_depth, samples + y * per_row);
    }
  }
  png_read_end(png, nullptr);
  return true;
}

class ReadStruct {
 public:
  explicit ReadStruct(ReadSource* source)
      : png_(png_create_read_struct(PNG_LIBPNG_VER_STRING, &source->error, on_error, on_warning)) {
    if (png_ != nullptr) info_ = png_create_info_struct(png_);
    if (png_ != nullptr && info_ != nullptr) png_set_read_fn(png_, source, read_bytes);
  }
  ~ReadStruct() { png_destroy_read_struct(&png_, info_ != nullptr ? &info_ : nullptr, nullptr); }
  ReadStruct(const ReadStruct&) = delete;
  ReadStruct& operator=(const ReadStruct&) = delete;

  bool ok() const { return png_ != nullptr && info_ != nullptr; }
  png_structp png() const { return png_; }
  png_infop info() const { return info_; }

 private:
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

void check_layout(const Layout& l, const std::filesystem::path& path) {
  const bool known = l.channels >= 1 && l.channels <= 4 && (l.bit_depth == 8 || l.bit_depth == 16);
  const std::size_t expected = static_cast<std::size_t>(l.width) * static_cast<std::size_t>(l.channels) *
                               static_cast<std::size_t>(l.bit_depth / 8);
  if (!known || l.row_bytes != expected) {
    throw MapIoError(path, "unsupported PNG layout (" + std::to_string(l.channels) + " channels of " +
                               std::to_string(l.bit_depth) + " bits)");
  }
}

// ---- Encoding. ----

bool write_rows(png_structp png, png_infop info, const Layout* layout, const std::uint8_t* samples) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_IHDR(png, info, layout->width, layout->height, 8,
               layout->channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (png_uint_32 y = 0; y < layout->height; ++y) png_write_row(png, samples + y * layout->row_bytes);
  png_write_end(png, nullptr);
  return true;
}

class WriteStruct {
 public:
  explicit WriteStruct(WriteSink* sink)
      : png_(png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink->error, on_error, on_warning)) {
    if (png_ != nullptr) info_ = png_create_info_struct(png_);
    if (png_ != nullptr && info_ != nullptr) png_set_write_fn(png_, sink, write_bytes, flush_bytes);
  }
  ~WriteStruct() { png_destroy_write_struct(&png_, info_ != nullptr ? &info_ : nullptr); }
  WriteStruct(const WriteStruct&) = delete;
  WriteStruct& operator=(const WriteStruct&) = delete;

  bool ok() const { return png_ != nullptr && info_ != nullptr; }
  png_structp png() const { return png_; }
  png_infop info() const { return info_; }

 private:
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

}  // namespace

Image decode(std::string_view bytes, const std::filesystem::path& path) {
  check_structure(bytes, path);
  ReadSource source;
  source.data = reinterpret_cast<const unsigned char*>(bytes.data());
  source.size = bytes.size();
  ReadStruct reader(&source);
  if (!reader.ok()) throw MapIoError(path, "cannot start the PNG decoder (out of memory)");
  // A second guard behind check_structure, for whatever libpng reads itself.
  png_set_user_limits(reader.png(), kMaxImageSidePx, kMaxImageSidePx);

  Layout layout;
  if (!read_layout(reader.png(), reader.info(), &layout)) {
    throw MapIoError(path, std::string("corrupt PNG (") + source.error.text + ")");
  }
  check_layout(layout, path);

  Image image;
  image.width = static_cast<int>(layout.width);
  image.height = static_cast<int>(layout.height);
  image.channels = layout.channels;
  image.bit_depth = layout.bit_depth;
  std::vector<png_byte> buffer;
  std::vector<png_bytep> rows;
  try {
    const std::size_t buffered_rows = layout.interlaced ? layout.height : 1;
    image.samples.resize(static_cast<std::size_t>(layout.width) * layout.height * static_cast<std::size_t>(layout.channels));
    buffer.resize(layout.row_bytes * buffered_rows);
    rows.resize(buffered_rows);
  } catch (const std::bad_alloc&) {
    throw MapIoError(path, "the " + size_text(layout.width, layout.height) + " px image does not fit in memory");
  }
  for (std::size_t y = 0; y < rows.size(); ++y) rows[y] = buffer.data() + y * layout.row_bytes;
  if (!read_samples(reader.png(), &layout, rows.data(), image.samples.data())) {
    throw MapIoError(path, std::string("corrupt PNG (") + source.error.text + ")");
  }
  return image;
}

std::vector<std::uint8_t> encode(int width, int height, int channels, const std::uint8_t* samples) {
  if (width <= 0 || height <= 0 || (channels != 1 && channels != 3) || samples == nullptr) {
    throw std::invalid_argument("PNG encoding: a " + std::to_string(width) + "x" + std::to_string(height) + " image of " +
                                std::to_string(channels) + " channels is not encodable");
  }
  std::vector<std::uint8_t> out;
  WriteSink sink;
  sink.out = &out;
  WriteStruct writer(&sink);
  if (!writer.ok()) throw std::runtime_error("PNG encoding: cannot start libpng (out of memory)");
  Layout layout;
  layout.width = static_cast<png_uint_32>(width);
  layout.height = static_cast<png_uint_32>(height);
  layout.channels = channels;
  layout.bit_depth = 8;
  layout.row_bytes = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
  if (!write_rows(writer.png(), writer.info(), &layout, samples)) {
    throw std::runtime_error(std::string("PNG encoding failed: ") + sink.error.text);
  }
  return out;
}

}  // namespace cmn::png_codec
