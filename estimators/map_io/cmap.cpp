#include "estimators/map_io/cmap.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/world_map.hpp"

namespace cmn {

namespace {

// Layout constants; docs/cmap-format.md is the specification.
constexpr std::array<std::uint8_t, 4> kMagic = {'C', 'M', 'A', 'P'};
constexpr std::uint8_t kVersion = 1;
constexpr std::uint8_t kFlagUnknownPlane = 0x01;
constexpr std::size_t kHeaderBytes = 14;
constexpr std::size_t kCrcBytes = 4;
constexpr std::size_t kRecordHeaderBytes = 5;  // type u8 + length u32

enum class RecordType : std::uint8_t { kNominalCellSize = 1, kSource = 2, kProcessing = 3 };

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

std::size_t plane_bytes(int rows, int cols) {
  return (static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols) + 7) / 8;
}

// ---- Encoding. ----

class Writer {
 public:
  void u8(std::uint8_t v) { bytes_.push_back(v); }
  void u16(std::uint16_t v) {
    u8(static_cast<std::uint8_t>(v & 0xFF));
    u8(static_cast<std::uint8_t>(v >> 8));
  }
  void u32(std::uint32_t v) {
    for (int shift = 0; shift < 32; shift += 8) u8(static_cast<std::uint8_t>((v >> shift) & 0xFF));
  }
  void u64(std::uint64_t v) {
    for (int shift = 0; shift < 64; shift += 8) u8(static_cast<std::uint8_t>((v >> shift) & 0xFF));
  }
  void raw(const std::string& s) { bytes_.insert(bytes_.end(), s.begin(), s.end()); }
  void plane(const std::vector<Cell>& cells, Cell marked) {
    std::vector<std::uint8_t> packed((cells.size() + 7) / 8, 0);
    for (std::size_t k = 0; k < cells.size(); ++k) {
      if (cells[k] == marked) packed[k / 8] = static_cast<std::uint8_t>(packed[k / 8] | (1u << (k % 8)));
    }
    bytes_.insert(bytes_.end(), packed.begin(), packed.end());
  }
  void patch_u32(std::size_t at, std::uint32_t v) {
    for (std::size_t i = 0; i < 4; ++i) bytes_[at + i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
  }
  std::vector<std::uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

void write_string_record(Writer& w, RecordType type, const std::string& value) {
  if (value.empty()) return;
  if (value.size() > std::numeric_limits<std::uint32_t>::max() / 2) {
    throw std::invalid_argument("cmap metadata string is too long");
  }
  w.u8(static_cast<std::uint8_t>(type));
  w.u32(static_cast<std::uint32_t>(value.size()));
  w.raw(value);
}

void write_metadata(Writer& w, const MapMetadata& meta) {
  if (meta.nominal_cell_size_m) {
    const double size_m = *meta.nominal_cell_size_m;
    if (!std::isfinite(size_m) || size_m <= 0.0) {
      throw std::invalid_argument("cmap nominal cell size must be finite and > 0");
    }
    w.u8(static_cast<std::uint8_t>(RecordType::kNominalCellSize));
    w.u32(8);
    w.u64(std::bit_cast<std::uint64_t>(size_m));
  }
  write_string_record(w, RecordType::kSource, meta.source);
  write_string_record(w, RecordType::kProcessing, meta.processing);
}

// ---- Decoding: every read is bounds-checked against the span. ----

class Reader {
 public:
  Reader(std::span<const std::uint8_t> bytes, const std::filesystem::path& name)
      : bytes_(bytes), name_(name) {}

  std::size_t pos() const { return pos_; }
  std::size_t remaining() const { return bytes_.size() - pos_; }
  std::uint8_t u8() { return need(1, "a byte")[0]; }
  std::uint16_t u16() {
    const auto* p = need(2, "a 16-bit field");
    return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
  }
  std::uint32_t u32() {
    const auto* p = need(4, "a 32-bit field");
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  }
  std::uint64_t u64() {
    const auto* p = need(8, "a 64-bit field");
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  }
  std::span<const std::uint8_t> take(std::size_t n, const std::string& what) {
    const auto* p = need(n, what);
    return {p, n};
  }
  [[noreturn]] void fail(const std::string& reason) const { throw MapIoError(name_, reason); }

 private:
  const std::uint8_t* need(std::size_t n, const std::string& what) {
    if (n > remaining()) {
      fail("truncated: " + what + " at offset " + std::to_string(pos_) + " runs past the end");
    }
    const std::uint8_t* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
  }

  std::span<const std::uint8_t> bytes_;
  const std::filesystem::path& name_;
  std::size_t pos_ = 0;
};

struct Header {
  std::uint8_t flags = 0;
  int rows = 0;
  int cols = 0;
  std::uint32_t total_bytes = 0;
};

void check_magic(std::span<const std::uint8_t> bytes, const std::filesystem::path& name) {
  const std::size_t n = std::min(bytes.size(), kMagic.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (bytes[i] != kMagic[i]) throw MapIoError(name, "bad magic: not a .cmap file");
  }
  if (bytes.size() < kHeaderBytes) {
    throw MapIoError(name, "truncated: " + std::to_string(bytes.size()) +
                               " bytes, shorter than the " + std::to_string(kHeaderBytes) +
                               "-byte header");
  }
}

Header read_header(Reader& r, std::span<const std::uint8_t> bytes) {
  r.take(kMagic.size(), "the magic");
  const std::uint8_t version = r.u8();
  if (version != kVersion) {
    r.fail("unsupported version " + std::to_string(version) + " (this reader knows version " +
           std::to_string(kVersion) + ")");
  }
  Header h;
  h.flags = r.u8();
  h.rows = r.u16();
  h.cols = r.u16();
  h.total_bytes = r.u32();
  if (h.total_bytes < kHeaderBytes + kCrcBytes) {
    r.fail("bad length field " + std::to_string(h.total_bytes) + ": below the minimum " +
           std::to_string(kHeaderBytes + kCrcBytes));
  }
  if (bytes.size() < h.total_bytes) {
    r.fail("truncated: the file is " + std::to_string(bytes.size()) + " bytes, the header says " +
           std::to_string(h.total_bytes));
  }
  if (bytes.size() > h.total_bytes) {
    r.fail(std::to_string(bytes.size() - h.total_bytes) + " unexpected bytes after the CRC");
  }
  return h;
}

void check_crc(Reader& r, std::span<const std::uint8_t> bytes) {
  const std::size_t body = bytes.size() - kCrcBytes;
  const std::uint32_t stored = static_cast<std::uint32_t>(bytes[body]) |
                               (static_cast<std::uint32_t>(bytes[body + 1]) << 8) |
                               (static_cast<std::uint32_t>(bytes[body + 2]) << 16) |
                               (static_cast<std::uint32_t>(bytes[body + 3]) << 24);
  const std::uint32_t computed = crc32(bytes.first(body));
  if (stored != computed) {
    r.fail("CRC mismatch (stored " + std::to_string(stored) + ", computed " +
           std::to_string(computed) + "): the file is corrupt");
  }
}

void check_fields(Reader& r, const Header& h) {
  if ((h.flags & ~kFlagUnknownPlane) != 0) {
    r.fail("unknown flag bits " + std::to_string(h.flags & ~kFlagUnknownPlane) + " are set");
  }
  const auto side_ok = [](int n) { return n >= 1 && n <= CoarseMap::kMaxSideCells; };
  if (!side_ok(h.rows) || !side_ok(h.cols)) {
    r.fail("map size " + std::to_string(h.rows) + "x" + std::to_string(h.cols) +
           " is outside 1.." + std::to_string(CoarseMap::kMaxSideCells) + " cells a side");
  }
}

bool bit_at(std::span<const std::uint8_t> plane, std::size_t k) {
  return ((plane[k / 8] >> (k % 8)) & 1u) != 0;
}

void check_padding(Reader& r, std::span<const std::uint8_t> plane, std::size_t cells,
                   const char* which) {
  for (std::size_t k = cells; k < plane.size() * 8; ++k) {
    if (bit_at(plane, k)) r.fail(std::string("non-zero padding bits in the ") + which + " plane");
  }
}

void read_cells(Reader& r, const Header& h, CoarseMap& map) {
  const std::size_t cells = map.cells().size();
  const std::size_t n = plane_bytes(h.rows, h.cols);
  const auto occupied = r.take(n, "the occupied plane");
  check_padding(r, occupied, cells, "occupied");
  std::span<const std::uint8_t> unknown;
  if ((h.flags & kFlagUnknownPlane) != 0) {
    unknown = r.take(n, "the unknown plane");
    check_padding(r, unknown, cells, "unknown");
  }
  for (std::size_t k = 0; k < cells; ++k) {
    const bool occ = bit_at(occupied, k);
    const bool unk = !unknown.empty() && bit_at(unknown, k);
    if (occ && unk) {
      r.fail("cell " + std::to_string(k / static_cast<std::size_t>(h.cols)) + "," +
             std::to_string(k % static_cast<std::size_t>(h.cols)) + " is both occupied and unknown");
    }
    const Cell v = occ ? Cell::kOccupied : unk ? Cell::kUnknown : Cell::kFree;
    map.set({static_cast<int>(k / static_cast<std::size_t>(h.cols)),
             static_cast<int>(k % static_cast<std::size_t>(h.cols))},
            v);
  }
}

void read_record(Reader& r, MapMetadata& meta, std::array<bool, 4>& seen) {
  const std::size_t at = r.pos();
  if (r.remaining() < kRecordHeaderBytes) {
    r.fail("metadata record header at offset " + std::to_string(at) + " runs past the end");
  }
  const std::uint8_t type = r.u8();
  const std::uint32_t length = r.u32();
  if (length > r.remaining()) {
    r.fail("metadata record of type " + std::to_string(type) + " at offset " + std::to_string(at) +
           " is " + std::to_string(length) + " bytes long, running past the end");
  }
  const auto value = r.take(length, "a metadata record");
  if (type < seen.size()) {
    if (seen[type]) r.fail("metadata record of type " + std::to_string(type) + " appears twice");
    seen[type] = true;
  }
  switch (static_cast<RecordType>(type)) {
    case RecordType::kNominalCellSize: {
      if (length != 8) r.fail("nominal cell size record is " + std::to_string(length) + " bytes, not 8");
      std::uint64_t bits = 0;
      for (int i = 7; i >= 0; --i) bits = (bits << 8) | value[static_cast<std::size_t>(i)];
      const double size_m = std::bit_cast<double>(bits);
      if (!std::isfinite(size_m) || size_m <= 0.0) r.fail("nominal cell size is not finite and > 0");
      meta.nominal_cell_size_m = size_m;
      break;
    }
    case RecordType::kSource:
      meta.source.assign(value.begin(), value.end());
      break;
    case RecordType::kProcessing:
      meta.processing.assign(value.begin(), value.end());
      break;
    default:
      break;  // a newer writer's record: skipped by design
  }
}

}  // namespace

std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t seed) {
  std::uint32_t c = ~seed;
  for (const std::uint8_t b : bytes) c = kCrcTable[(c ^ b) & 0xFFu] ^ (c >> 8);
  return ~c;
}

std::vector<std::uint8_t> encode_cmap(const CoarseMap& map) {
  if (map.empty()) throw std::invalid_argument("cannot encode an empty coarse map");
  const bool with_unknown = map.has_unknown();
  Writer w;
  for (const std::uint8_t b : kMagic) w.u8(b);
  w.u8(kVersion);
  w.u8(with_unknown ? kFlagUnknownPlane : 0);
  w.u16(static_cast<std::uint16_t>(map.rows()));
  w.u16(static_cast<std::uint16_t>(map.cols()));
  const std::size_t length_at = w.bytes().size();
  w.u32(0);
  w.plane(map.cells(), Cell::kOccupied);
  if (with_unknown) w.plane(map.cells(), Cell::kUnknown);
  write_metadata(w, map.metadata());
  const std::size_t total = w.bytes().size() + kCrcBytes;
  if (total > std::numeric_limits<std::uint32_t>::max()) {
    throw std::invalid_argument("cmap would exceed 4 GiB");
  }
  w.patch_u32(length_at, static_cast<std::uint32_t>(total));
  w.u32(crc32(w.bytes()));
  return std::move(w.bytes());
}

CoarseMap decode_cmap(std::span<const std::uint8_t> bytes, const std::filesystem::path& name) {
  check_magic(bytes, name);
  Reader r(bytes, name);
  const Header h = read_header(r, bytes);
  check_crc(r, bytes);
  check_fields(r, h);
  CoarseMap map(h.rows, h.cols);
  // Records end where the CRC starts: the reader sees only the body.
  Reader body(bytes.first(bytes.size() - kCrcBytes), name);
  body.take(kHeaderBytes, "the header");
  read_cells(body, h, map);
  std::array<bool, 4> seen{};
  while (body.remaining() > 0) read_record(body, map.metadata(), seen);
  return map;
}

CoarseMap read_cmap(const std::filesystem::path& path) {
  const std::string data = read_file(path);
  return decode_cmap(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(data.data()),
                                                   data.size()),
                     path);
}

void write_cmap(const CoarseMap& map, const std::filesystem::path& path) {
  std::vector<std::uint8_t> bytes;
  try {
    bytes = encode_cmap(map);
  } catch (const std::invalid_argument& e) {
    throw MapIoError(path, e.what());
  }
  check_output_path(path);
  write_file_atomically(path, bytes);
}

}  // namespace cmn
