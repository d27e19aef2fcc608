// libFuzzer target: decode_cmap on arbitrary bytes must either throw MapIoError or return a map
// that round-trips exactly (decode(encode(m)) == m and encode is stable). Any other exception, a
// sanitizer report or a round-trip difference is a bug.
//
// Each input is tried twice: as given, and with its length field and CRC made consistent, because
// a random mutation almost never passes the CRC and would leave the checks behind it unexercised.

#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "estimators/map_io/cmap.hpp"
#include "estimators/map_io/map_io_error.hpp"

namespace {

constexpr std::size_t kLengthAt = 10;
constexpr std::size_t kMinSealable = 18;  // header + CRC

void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (std::size_t i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
}

void check_round_trip(std::span<const std::uint8_t> bytes) {
  cmn::CoarseMap map;
  try {
    map = cmn::decode_cmap(bytes, "fuzz.cmap");
  } catch (const cmn::MapIoError&) {
    return;
  }
  const std::vector<std::uint8_t> encoded = cmn::encode_cmap(map);
  const cmn::CoarseMap back = cmn::decode_cmap(encoded, "re-encoded.cmap");
  if (!(back == map) || cmn::encode_cmap(back) != encoded) std::abort();
}

std::vector<std::uint8_t> resealed(std::span<const std::uint8_t> bytes) {
  std::vector<std::uint8_t> b(bytes.begin(), bytes.end());
  put_u32(b, kLengthAt, static_cast<std::uint32_t>(b.size()));
  put_u32(b, b.size() - 4, cmn::crc32(std::span<const std::uint8_t>(b.data(), b.size() - 4)));
  return b;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  check_round_trip(bytes);
  if (size >= kMinSealable) check_round_trip(resealed(bytes));
  return 0;
}
