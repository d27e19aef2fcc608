#pragma once
// PNG files built byte by byte for decoder tests, with zlib alone: every colour type and bit depth,
// palettes, tRNS, Adam7 interlacing and the Sub / Up row filters, none of which OpenCV's encoder
// writes. Also the chunk surgery the bad-input tests need (re-sealing a CRC).

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmn::testing {

struct PngSpec {
  int width = 0;
  int height = 0;
  int bit_depth = 8;   // 1, 2, 4, 8 or 16, as the colour type allows
  int colour_type = 0; // 0 grey, 2 RGB, 3 palette, 4 grey + alpha, 6 RGBA
  bool interlaced = false;
  // The samples as stored: per pixel 1 (grey or palette index), 2, 3 or 4 values, row-major.
  std::vector<std::uint16_t> samples;
  std::vector<std::array<std::uint8_t, 3>> palette;  // PLTE, for colour type 3
  std::vector<std::uint8_t> trns;                    // the tRNS chunk's payload, if not empty
};

inline int png_channels(int colour_type) {
  switch (colour_type) {
    case 0: return 1;
    case 2: return 3;
    case 3: return 1;
    case 4: return 2;
    case 6: return 4;
    default: throw std::invalid_argument("colour type " + std::to_string(colour_type));
  }
}

inline void put_u32(std::string& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out += static_cast<char>((v >> s) & 0xff);
}

inline std::uint32_t chunk_crc(const std::string& type_and_data) {
  return static_cast<std::uint32_t>(
      crc32(0, reinterpret_cast<const Bytef*>(type_and_data.data()), static_cast<uInt>(type_and_data.size())));
}

inline std::string png_chunk(const std::string& type, const std::string& data) {
  std::string out;
  put_u32(out, static_cast<std::uint32_t>(data.size()));
  out += type + data;
  put_u32(out, chunk_crc(type + data));
  return out;
}

// The samples of `xs` pixels of row `y`, packed at the bit depth (big-endian, MSB first).
inline std::string packed_row(const PngSpec& s, int y, const std::vector<int>& xs) {
  const int ch = png_channels(s.colour_type);
  std::string out;
  int acc = 0, bits = 0;
  for (const int x : xs) {
    for (int k = 0; k < ch; ++k) {
      const std::uint16_t v = s.samples[(static_cast<std::size_t>(y) * static_cast<std::size_t>(s.width) +
                                         static_cast<std::size_t>(x)) * static_cast<std::size_t>(ch) +
                                        static_cast<std::size_t>(k)];
      if (s.bit_depth == 16) {
        out += static_cast<char>(v >> 8);
        out += static_cast<char>(v & 0xff);
      } else if (s.bit_depth == 8) {
        out += static_cast<char>(v);
      } else {
        acc = (acc << s.bit_depth) | v;
        bits += s.bit_depth;
        if (bits == 8) {
          out += static_cast<char>(acc);
          acc = bits = 0;
        }
      }
    }
  }
  if (bits > 0) out += static_cast<char>(acc << (8 - bits));
  return out;
}

// One filtered scanline: filter 0 (none), 1 (Sub) or 2 (Up), chosen by `row_number` so that a
// decoder must undo all three.
inline std::string filtered(const std::string& row, const std::string& previous, int bytes_per_pixel, int row_number) {
  const int filter = row_number % 3;
  std::string out(1, static_cast<char>(filter));
  for (std::size_t i = 0; i < row.size(); ++i) {
    const auto raw = static_cast<std::uint8_t>(row[i]);
    std::uint8_t pred = 0;
    if (filter == 1 && i >= static_cast<std::size_t>(bytes_per_pixel)) {
      pred = static_cast<std::uint8_t>(row[i - static_cast<std::size_t>(bytes_per_pixel)]);
    }
    if (filter == 2 && !previous.empty()) pred = static_cast<std::uint8_t>(previous[i]);
    out += static_cast<char>(static_cast<std::uint8_t>(raw - pred));
  }
  return out;
}

// The filtered scanlines of one (sub-)image: pixels x0, x0 + dx, ... of rows y0, y0 + dy, ...
inline std::string scanlines(const PngSpec& s, int x0, int y0, int dx, int dy) {
  const int bits_per_pixel = png_channels(s.colour_type) * s.bit_depth;
  const int bpp = std::max(1, bits_per_pixel / 8);
  std::vector<int> xs;
  for (int x = x0; x < s.width; x += dx) xs.push_back(x);
  std::string out, previous;
  if (xs.empty()) return out;
  int n = 0;
  for (int y = y0; y < s.height; y += dy, ++n) {
    const std::string row = packed_row(s, y, xs);
    out += filtered(row, previous, bpp, n);
    previous = row;
  }
  return out;
}

inline std::string build_png(const PngSpec& s) {
  if (s.samples.size() != static_cast<std::size_t>(s.width) * static_cast<std::size_t>(s.height) *
                              static_cast<std::size_t>(png_channels(s.colour_type))) {
    throw std::invalid_argument("build_png: wrong sample count");
  }
  std::string raw;
  if (s.interlaced) {
    // Adam7: (x0, y0, dx, dy) of the seven passes.
    constexpr std::array<std::array<int, 4>, 7> kPasses = {
        {{0, 0, 8, 8}, {4, 0, 8, 8}, {0, 4, 4, 8}, {2, 0, 4, 4}, {0, 2, 2, 4}, {1, 0, 2, 2}, {0, 1, 1, 2}}};
    for (const auto& p : kPasses) raw += scanlines(s, p[0], p[1], p[2], p[3]);
  } else {
    raw = scanlines(s, 0, 0, 1, 1);
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(packed_size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(packed.data()), &packed_size, reinterpret_cast<const Bytef*>(raw.data()),
                static_cast<uLong>(raw.size()), 9) != Z_OK) {
    throw std::runtime_error("build_png: zlib failed");
  }
  packed.resize(packed_size);

  std::string ihdr;
  put_u32(ihdr, static_cast<std::uint32_t>(s.width));
  put_u32(ihdr, static_cast<std::uint32_t>(s.height));
  ihdr += static_cast<char>(s.bit_depth);
  ihdr += static_cast<char>(s.colour_type);
  ihdr += std::string(2, '\0');  // compression, filter method
  ihdr += static_cast<char>(s.interlaced ? 1 : 0);

  std::string png("\x89PNG\r\n\x1a\n", 8);
  png += png_chunk("IHDR", ihdr);
  if (!s.palette.empty()) {
    std::string plte;
    for (const auto& c : s.palette) plte += std::string{static_cast<char>(c[0]), static_cast<char>(c[1]), static_cast<char>(c[2])};
    png += png_chunk("PLTE", plte);
  }
  if (!s.trns.empty()) png += png_chunk("tRNS", std::string(s.trns.begin(), s.trns.end()));
  // Two IDAT chunks, so that a decoder must join them.
  const std::size_t half = packed.size() / 2;
  png += png_chunk("IDAT", packed.substr(0, half));
  png += png_chunk("IDAT", packed.substr(half));
  png += png_chunk("IEND", "");
  return png;
}

// The data length of the chunk at `at` (the offset of its length field).
inline std::size_t chunk_length(const std::string& png, std::size_t at) {
  std::size_t len = 0;
  for (std::size_t i = 0; i < 4; ++i) len = (len << 8) | static_cast<std::uint8_t>(png[at + i]);
  return len;
}

// Offset of the first chunk of `type` at or after `from` (a chunk boundary), or npos.
inline std::size_t find_chunk(const std::string& png, const std::string& type, std::size_t from = 8) {
  for (std::size_t at = from; at + 12 <= png.size(); at += 12 + chunk_length(png, at)) {
    if (png.compare(at + 4, 4, type) == 0) return at;
  }
  return std::string::npos;
}

// Offset of the CRC of the chunk at `at`.
inline std::size_t crc_offset(const std::string& png, std::size_t at) { return at + 8 + chunk_length(png, at); }

// Recomputes the CRC of the chunk at `at` (after its bytes were changed on purpose).
inline void reseal_chunk(std::string& png, std::size_t at) {
  std::string crc;
  put_u32(crc, chunk_crc(png.substr(at + 4, 4 + chunk_length(png, at))));
  png.replace(crc_offset(png, at), 4, crc);
}

}  // namespace cmn::testing
