#pragma once
// The seam between RgbOccupancyModel (lean, in every binary) and the network runtime, which lives
// in a plugin, cmn-rgb-dnn.so (OpenCV's DNN; package cmn-rgb). OpenCV brings 40 packages and
// 215 MB onto a clean Debian 12 root (docs/packaging.md), so cmnd loads it only when
// perception.mode is rgb.
//
// The plugin exports one C symbol, kRgbPluginEntry, of type RgbPluginOpen. Both sides are built
// from this tree by the same compiler; errors cross the seam as strings, never as exceptions.
//
// Threads: one owner per network (OpenCV's forward() is not re-entrant on one Net).

#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>

#include "estimators/rgb/rgb_occupancy_model.hpp"

namespace cmn {

class RgbNetwork {
 public:
  virtual ~RgbNetwork() = default;
  // Resizes the views (already checked: contract().views of them, non-empty, stride >= 3 * width)
  // into the contract's input, normalises and runs the network; writes output_px * output_px
  // values of p(occupied), row-major, to `p_occupied`. False with `error` set when the network
  // fails or gives another shape.
  virtual bool run(const RgbView* views, float* p_occupied, std::string& error) = 0;
};

// Builds a network from the bytes of an ONNX file whose declared input and output the caller has
// checked against `contract`. Returns nullptr with `error` set when the runtime refuses it.
using RgbPluginOpen = RgbNetwork* (*)(const std::uint8_t* onnx, std::size_t size, const RgbModelContract& contract,
                                      std::string& error);

inline constexpr const char* kRgbPluginEntry = "cmn_rgb_network_open_v1";
inline constexpr const char* kRgbPluginFile = "cmn-rgb-dnn.so";

}  // namespace cmn

// What the plugin defines (and cmn_rgb_model looks up by name, never links).
extern "C" cmn::RgbNetwork* cmn_rgb_network_open_v1(const std::uint8_t* onnx, std::size_t size,
                                                    const cmn::RgbModelContract& contract, std::string& error);
static_assert(std::is_same_v<decltype(&cmn_rgb_network_open_v1), cmn::RgbPluginOpen>);
