#include "tests/support/temp_dir.hpp"
#include "estimators/map_io/cmap.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <bit>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "estimators/map_io/map_io_error.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

using Bytes = std::vector<std::uint8_t>;

// Layout offsets from docs/cmap-format.md.
constexpr std::size_t kVersionAt = 4;
constexpr std::size_t kFlagsAt = 5;
constexpr std::size_t kRowsAt = 6;
constexpr std::size_t kLengthAt = 10;
constexpr std::size_t kPlaneAt = 14;

using cmn::testing::TempDir;

CoarseMap random_map(std::mt19937& rng, bool with_unknown, bool with_metadata) {
  std::uniform_int_distribution<int> side(1, 70);
  CoarseMap map(side(rng), side(rng));
  std::uniform_int_distribution<int> kind(0, with_unknown ? 2 : 1);
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) map.set({r, c}, static_cast<Cell>(kind(rng)));
  }
  if (with_unknown) map.set({0, 0}, Cell::kUnknown);  // has_unknown() even on a 1x1 map
  if (with_metadata) {
    map.metadata().nominal_cell_size_m = std::uniform_real_distribution<double>(0.01, 2.0)(rng);
    map.metadata().source = "random #" + std::to_string(rng());
    map.metadata().processing = std::string("threshold=128 invert=0 \0 nul inside", 35);
  }
  return map;
}

void put_u16(Bytes& b, std::size_t at, std::uint16_t v) {
  b[at] = static_cast<std::uint8_t>(v & 0xFF);
  b[at + 1] = static_cast<std::uint8_t>(v >> 8);
}

void put_u32(Bytes& b, std::size_t at, std::uint32_t v) {
  for (std::size_t i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
}

// Makes the length field and CRC consistent again after an edit, so the decoder's deeper checks
// are what rejects the file.
Bytes resealed(Bytes b) {
  put_u32(b, kLengthAt, static_cast<std::uint32_t>(b.size()));
  const std::uint32_t crc = crc32(std::span<const std::uint8_t>(b.data(), b.size() - 4));
  put_u32(b, b.size() - 4, crc);
  return b;
}

// Inserts bytes just before the CRC (where metadata records live).
Bytes with_tail(Bytes b, const Bytes& record) {
  b.insert(b.end() - 4, record.begin(), record.end());
  return resealed(std::move(b));
}

std::string decode_error(const Bytes& b) {
  try {
    decode_cmap(b, "map.cmap");
  } catch (const MapIoError& e) {
    return e.what();
  }
  return "no error";
}

TEST(CmapCrc, MatchesTheZlibCheckValueAndChains) {
  const std::string text = "123456789";
  const auto* p = reinterpret_cast<const std::uint8_t*>(text.data());
  EXPECT_EQ(crc32({p, text.size()}), 0xCBF43926u);
  EXPECT_EQ(crc32({p + 4, 5}, crc32({p, 4})), 0xCBF43926u);
  EXPECT_EQ(crc32({}), 0u);
}

TEST(CmapRoundTrip, RandomMapsAreBitExact) {
  std::mt19937 rng(20261213);
  for (int i = 0; i < 200; ++i) {
    const bool with_unknown = i % 2 == 0;
    const bool with_metadata = i % 4 < 2;
    const CoarseMap map = random_map(rng, with_unknown, with_metadata);
    SCOPED_TRACE(std::to_string(i) + ": " + std::to_string(map.rows()) + "x" + std::to_string(map.cols()));
    const Bytes bytes = encode_cmap(map);
    EXPECT_EQ((bytes[kFlagsAt] & 1) != 0, with_unknown);
    const CoarseMap back = decode_cmap(bytes, "random.cmap");
    ASSERT_EQ(back, map);
    EXPECT_EQ(encode_cmap(back), bytes);
  }
}

TEST(CmapRoundTrip, FileRoundTripAndNoLeftovers) {
  TempDir dir;
  std::mt19937 rng(7);
  const CoarseMap map = random_map(rng, true, true);
  write_cmap(map, dir / "m.cmap");
  EXPECT_EQ(read_cmap(dir / "m.cmap"), map);
  EXPECT_EQ(dir.entry_count(), 1u);
}

TEST(CmapSize, A100By60MapIsWellUnderOneKibibyte) {
  std::mt19937 rng(1);
  CoarseMap map(60, 100);
  std::bernoulli_distribution wall(0.3);
  for (int r = 0; r < 60; ++r) {
    for (int c = 0; c < 100; ++c) map.set({r, c}, wall(rng) ? Cell::kOccupied : Cell::kFree);
  }
  map.metadata().nominal_cell_size_m = 0.43;
  map.metadata().source = "exp120_v1.png";
  map.metadata().processing = "threshold=128";
  const std::size_t size = encode_cmap(map).size();
  std::printf("100x60 .cmap: %zu bytes (%zu without metadata)\n", size,
              encode_cmap(CoarseMap(60, 100)).size());
  EXPECT_LT(size, 1024u);
  EXPECT_EQ(encode_cmap(CoarseMap(60, 100)).size(), 14u + 750u + 4u);
}

TEST(CmapLayout, HeaderAndLsbFirstPlanesAsDocumented) {
  CoarseMap map(1, 10);
  map.set({0, 0}, Cell::kOccupied);
  map.set({0, 8}, Cell::kOccupied);
  map.set({0, 9}, Cell::kUnknown);
  map.metadata().nominal_cell_size_m = 0.5;
  const Bytes b = encode_cmap(map);
  const Bytes header = {'C', 'M', 'A', 'P', 1, 1, 1, 0, 10, 0};
  ASSERT_GE(b.size(), kPlaneAt + 4u);
  EXPECT_EQ(Bytes(b.begin(), b.begin() + 10), header);
  EXPECT_EQ(b[kLengthAt], b.size());
  EXPECT_EQ(b[kPlaneAt], 0x01);       // occupied cells 0..7: only cell 0
  EXPECT_EQ(b[kPlaneAt + 1], 0x01);   // cells 8, 9: cell 8
  EXPECT_EQ(b[kPlaneAt + 2], 0x00);   // unknown plane, cells 0..7
  EXPECT_EQ(b[kPlaneAt + 3], 0x02);   // cell 9 unknown
  EXPECT_EQ(b[kPlaneAt + 4], 1);      // record type 1: nominal cell size
  EXPECT_EQ(b[kPlaneAt + 5], 8);      // length 8, u32 LE
  std::uint64_t bits = 0;
  for (int i = 7; i >= 0; --i) bits = (bits << 8) | b[kPlaneAt + 9 + static_cast<std::size_t>(i)];
  EXPECT_EQ(std::bit_cast<double>(bits), 0.5);
}

TEST(CmapLayout, TheDocumentedExampleIsByteExact) {
  CoarseMap map(1, 10);
  map.set({0, 0}, Cell::kOccupied);
  map.set({0, 8}, Cell::kOccupied);
  map.set({0, 9}, Cell::kUnknown);
  map.metadata().nominal_cell_size_m = 0.5;
  const Bytes want = {0x43, 0x4D, 0x41, 0x50, 0x01, 0x01, 0x01, 0x00, 0x0A, 0x00, 0x23, 0x00,
                      0x00, 0x00, 0x01, 0x01, 0x00, 0x02, 0x01, 0x08, 0x00, 0x00, 0x00, 0x00,
                      0x00, 0x00, 0x00, 0x00, 0x00, 0xE0, 0x3F, 0xFB, 0xAE, 0x3A, 0x2D};
  EXPECT_EQ(encode_cmap(map), want);  // docs/cmap-format.md, "Example"
}

TEST(CmapDecode, UnknownRecordTypesAreSkipped) {
  CoarseMap map(2, 3);
  map.metadata().source = "s";
  const Bytes b = with_tail(encode_cmap(map), {200, 3, 0, 0, 0, 'x', 'y', 'z'});
  EXPECT_EQ(decode_cmap(b, "m.cmap"), map);
}

TEST(CmapDecode, BadMagic) {
  Bytes b = encode_cmap(CoarseMap(2, 2));
  b[0] = 'X';
  EXPECT_THAT(decode_error(b), AllOf(HasSubstr("map.cmap"), HasSubstr("bad magic")));
  EXPECT_THAT(decode_error({0x89, 'P', 'N', 'G'}), HasSubstr("bad magic"));
}

TEST(CmapDecode, UnsupportedVersion) {
  Bytes b = encode_cmap(CoarseMap(2, 2));
  b[kVersionAt] = 2;
  EXPECT_THAT(decode_error(resealed(b)), AllOf(HasSubstr("map.cmap"), HasSubstr("unsupported version 2")));
}

TEST(CmapDecode, CrcMismatch) {
  Bytes b = encode_cmap(CoarseMap(4, 4));
  b[kPlaneAt] ^= 0x10;
  EXPECT_THAT(decode_error(b), AllOf(HasSubstr("map.cmap"), HasSubstr("CRC mismatch")));
  Bytes crc_hit = encode_cmap(CoarseMap(4, 4));
  crc_hit.back() ^= 0x01;
  EXPECT_THAT(decode_error(crc_hit), HasSubstr("CRC mismatch"));
}

TEST(CmapDecode, TruncatedAtEveryLength) {
  std::mt19937 rng(3);
  const Bytes full = encode_cmap(random_map(rng, true, true));
  for (std::size_t n = 0; n < full.size(); ++n) {
    const std::string error = decode_error(Bytes(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(n)));
    EXPECT_THAT(error, AllOf(HasSubstr("map.cmap"), HasSubstr("truncated"))) << "length " << n;
  }
}

TEST(CmapDecode, TrailingBytes) {
  Bytes b = encode_cmap(CoarseMap(2, 2));
  b.push_back(0);
  EXPECT_THAT(decode_error(b), HasSubstr("1 unexpected bytes after the CRC"));
}

TEST(CmapDecode, LengthFieldBelowTheMinimum) {
  Bytes b = encode_cmap(CoarseMap(2, 2));
  put_u32(b, kLengthAt, 3);
  EXPECT_THAT(decode_error(b), HasSubstr("bad length field 3"));
}

TEST(CmapDecode, OversizedOrZeroRowsAndCols) {
  Bytes b = encode_cmap(CoarseMap(2, 2));
  put_u16(b, kRowsAt, static_cast<std::uint16_t>(CoarseMap::kMaxSideCells + 1));
  EXPECT_THAT(decode_error(resealed(b)), AllOf(HasSubstr("map.cmap"), HasSubstr("4001x2"), HasSubstr("outside 1..4000")));
  put_u16(b, kRowsAt, 0);
  EXPECT_THAT(decode_error(resealed(b)), HasSubstr("0x2"));
}

TEST(CmapDecode, PlanesRunningPastTheEnd) {
  Bytes b = encode_cmap(CoarseMap(2, 2));
  put_u16(b, kRowsAt, 100);  // claims 100x2 cells = 25 plane bytes; the body has 1
  EXPECT_THAT(decode_error(resealed(b)), AllOf(HasSubstr("truncated"), HasSubstr("occupied plane")));
}

TEST(CmapDecode, MetadataRunningPastTheEnd) {
  const Bytes base = encode_cmap(CoarseMap(2, 2));
  EXPECT_THAT(decode_error(with_tail(base, {2, 0xFF, 0xFF, 0xFF, 0x7F, 'a'})),
              AllOf(HasSubstr("map.cmap"), HasSubstr("metadata record of type 2"), HasSubstr("running past the end")));
  EXPECT_THAT(decode_error(with_tail(base, {2, 5, 0})),
              AllOf(HasSubstr("metadata record header"), HasSubstr("runs past the end")));
}

TEST(CmapDecode, BadNominalCellSizeRecords) {
  const Bytes base = encode_cmap(CoarseMap(2, 2));
  EXPECT_THAT(decode_error(with_tail(base, {1, 4, 0, 0, 0, 0, 0, 0, 0})), HasSubstr("4 bytes, not 8"));
  Bytes nan_record = {1, 8, 0, 0, 0};
  const auto nan_bits = std::bit_cast<std::uint64_t>(std::nan(""));
  for (int i = 0; i < 8; ++i) nan_record.push_back(static_cast<std::uint8_t>(nan_bits >> (8 * i)));
  EXPECT_THAT(decode_error(with_tail(base, nan_record)), HasSubstr("not finite and > 0"));
}

TEST(CmapDecode, DuplicateKnownRecord) {
  CoarseMap map(2, 2);
  map.metadata().source = "a";
  EXPECT_THAT(decode_error(with_tail(encode_cmap(map), {2, 1, 0, 0, 0, 'b'})), HasSubstr("appears twice"));
}

TEST(CmapDecode, NonZeroPaddingBits) {
  Bytes b = encode_cmap(CoarseMap(1, 3));  // 3 cells: bits 3..7 of the plane byte are padding
  b[kPlaneAt] = 0x08;
  EXPECT_THAT(decode_error(resealed(b)), HasSubstr("non-zero padding bits in the occupied plane"));
}

TEST(CmapDecode, CellBothOccupiedAndUnknown) {
  CoarseMap map(1, 3);
  map.set({0, 1}, Cell::kUnknown);
  Bytes b = encode_cmap(map);
  b[kPlaneAt] = 0x02;  // cell 1 also marked occupied
  EXPECT_THAT(decode_error(resealed(b)), AllOf(HasSubstr("cell 0,1"), HasSubstr("both occupied and unknown")));
}

TEST(CmapDecode, ReservedFlagBits) {
  Bytes b = encode_cmap(CoarseMap(2, 2));
  b[kFlagsAt] = 0x80;
  EXPECT_THAT(decode_error(resealed(b)), HasSubstr("unknown flag bits 128"));
}

TEST(CmapFiles, MissingFileAndMissingFolder) {
  TempDir dir;
  try {
    read_cmap(dir / "absent.cmap");
    FAIL() << "expected an error";
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("absent.cmap"), HasSubstr("no such file")));
  }
  try {
    write_cmap(CoarseMap(2, 2), dir / "no" / "such" / "m.cmap");
    FAIL() << "expected an error";
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("m.cmap"), HasSubstr("does not exist")));
  }
  EXPECT_EQ(dir.entry_count(), 0u);
}

TEST(CmapFiles, TargetIsADirectory) {
  TempDir dir;
  fs::create_directory(dir / "m.cmap");
  try {
    write_cmap(CoarseMap(2, 2), dir / "m.cmap");
    FAIL() << "expected an error";
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("m.cmap"), HasSubstr("is a directory")));
  }
  EXPECT_EQ(dir.entry_count(), 1u);
}

TEST(CmapEncode, RejectsANonFiniteCellSize) {
  TempDir dir;
  CoarseMap map(2, 2);
  map.metadata().nominal_cell_size_m = -1.0;
  EXPECT_THROW(write_cmap(map, dir / "m.cmap"), MapIoError);
  EXPECT_EQ(dir.entry_count(), 0u);
}

}  // namespace
}  // namespace cmn
