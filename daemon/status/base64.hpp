#pragma once
// Standard base64 (RFC 4648, with padding): how a `snapshot` reply carries PNG bytes inside a JSON
// line, so that the client writes the file itself, as its own user and in its own file system view
// (cmnd runs with ProtectSystem=strict and PrivateTmp, so it could not write where the user is).

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cmn::status {

std::string base64_encode(std::span<const std::uint8_t> bytes);
// Nullopt when `text` is not valid padded base64 (length not a multiple of 4, a foreign
// character, padding anywhere but the end).
std::optional<std::vector<std::uint8_t>> base64_decode(std::string_view text);

}  // namespace cmn::status
