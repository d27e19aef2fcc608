#include "estimators/rgb/rgb_occupancy_model.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <vector>

#include <dlfcn.h>
#include <mutex>
#include <map>

#include "estimators/rgb/onnx_io.hpp"
#include "estimators/rgb/rgb_network.hpp"

#ifndef CMN_PLUGIN_INSTALL_DIR
#error "CMN_PLUGIN_INSTALL_DIR: where the package installs cmn-rgb-dnn.so (estimators/CMakeLists.txt)"
#endif

namespace cmn {

struct RgbOccupancyModel::Impl {
  std::unique_ptr<RgbNetwork> net;
  std::vector<float> output;  // output_px * output_px of p(occupied)
};

namespace {

std::vector<std::int64_t> expected_input(const RgbModelContract& c) {
  return {1, 3, c.view_px, static_cast<std::int64_t>(c.views) * c.view_px};
}

std::vector<std::int64_t> expected_output(const RgbModelContract& c) { return {1, 1, c.output_px, c.output_px}; }

// A declared shape fits when it has the rank and every fixed dimension matches (a dynamic one is
// taken on trust: OpenCV runs it at the size fed).
bool fits(const std::vector<std::int64_t>& declared, const std::vector<std::int64_t>& want) {
  if (declared.size() != want.size()) return false;
  for (std::size_t i = 0; i < want.size(); ++i)
    if (declared[i] >= 0 && declared[i] != want[i]) return false;
  return true;
}

std::filesystem::path own_directory() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

// Opened once per path and kept for the life of the process: a network's code lives there.
RgbPluginOpen open_plugin(const std::filesystem::path& so, std::string& error) {
  static std::mutex mutex;
  static std::map<std::filesystem::path, RgbPluginOpen> opened;
  const std::lock_guard lock(mutex);
  if (const auto it = opened.find(so); it != opened.end()) return it->second;
  void* handle = ::dlopen(so.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = ::dlerror();
    error = "cannot load " + so.string() + ": " + (why != nullptr ? why : "dlopen failed");
    return nullptr;
  }
  void* entry = ::dlsym(handle, kRgbPluginEntry);
  if (entry == nullptr) {
    ::dlclose(handle);
    error = so.string() + " is not cmn's RGB plugin (no " + kRgbPluginEntry + ")";
    return nullptr;
  }
  const auto open = reinterpret_cast<RgbPluginOpen>(entry);
  opened.emplace(so, open);
  return open;
}

}  // namespace

std::filesystem::path find_rgb_plugin(std::string& looked_in) {
  if (const char* env = std::getenv("CMN_RGB_PLUGIN"); env != nullptr && *env != '\0') {
    looked_in = std::string(env) + " (CMN_RGB_PLUGIN)";
    return env;
  }
  std::vector<std::filesystem::path> candidates;
  if (const std::filesystem::path own = own_directory(); !own.empty())
    candidates.push_back(own.parent_path() / "lib" / "cmn" / kRgbPluginFile);  // the build tree, or a prefix
  const std::filesystem::path installed = std::filesystem::path(CMN_PLUGIN_INSTALL_DIR) / kRgbPluginFile;
  if (candidates.empty() || candidates.front() != installed) candidates.push_back(installed);
  looked_in.clear();
  for (const std::filesystem::path& p : candidates) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec)) return p;
    looked_in += (looked_in.empty() ? "" : ", ") + p.string();
  }
  return {};
}

RgbOccupancyModel::RgbOccupancyModel(const std::filesystem::path& file, const RgbModelContract& contract)
    : contract_(contract), file_(file), impl_(std::make_unique<Impl>()) {
  const std::string name = file.string();
  if (contract.views < 1 || contract.views > 8 || contract.view_px < 8 || contract.view_px > 1024 ||
      contract.output_px < 8 || contract.output_px > 4096 || !(contract.output_m_per_px > 0.0)) {
    throw RgbModelError(name + ": bad contract (views 1..8, view_px 8..1024, output_px 8..4096, m_per_px > 0)");
  }
  for (int ch = 0; ch < 3; ++ch)
    if (!(contract.std[static_cast<std::size_t>(ch)] > 0.0f)) throw RgbModelError(name + ": bad contract (std must be > 0)");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RgbModelError(name + ": cannot read the model file");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) throw RgbModelError(name + ": the model file is empty");
  OnnxGraphIo io;
  try {
    io = read_onnx_io(bytes);
  } catch (const OnnxFormatError& e) {
    throw RgbModelError(name + ": not an ONNX model (" + e.what() + ")");
  }
  const std::string feeds = shape_text(expected_input(contract)) + " (" + std::to_string(contract.views) + " RGB views of " +
                            std::to_string(contract.view_px) + " x " + std::to_string(contract.view_px) +
                            " side by side: front|right|back|left)";
  if (io.inputs.size() != 1) {
    throw RgbModelError(name + ": the model has " + std::to_string(io.inputs.size()) + " inputs; cmn feeds one, " + feeds);
  }
  if (!fits(io.inputs[0].dims, expected_input(contract))) {
    throw RgbModelError(name + ": the model takes input '" + io.inputs[0].name + "' of " + shape_text(io.inputs[0].dims) +
                        "; cmn feeds " + feeds);
  }
  if (io.outputs.size() != 1 || !fits(io.outputs[0].dims, expected_output(contract))) {
    throw RgbModelError(name + ": the model gives " + shape_text(io.outputs[0].dims) + "; cmn expects " +
                        shape_text(expected_output(contract)) + " (p(occupied) of a " + std::to_string(contract.output_px) +
                        " x " + std::to_string(contract.output_px) + " local grid)");
  }
  std::string looked_in;
  const std::filesystem::path so = find_rgb_plugin(looked_in);
  if (so.empty()) {
    throw RgbModelError(name + ": the RGB model runs through cmn's OpenCV DNN plugin, " + kRgbPluginFile +
                        ", which is not installed (looked for " + looked_in + "): install the package cmn-rgb");
  }
  std::string error;
  const RgbPluginOpen open = open_plugin(so, error);
  if (open == nullptr) throw RgbModelError(name + ": " + error);
  impl_->net.reset(open(bytes.data(), bytes.size(), contract, error));
  if (!impl_->net) throw RgbModelError(name + ": " + error);
  impl_->output.resize(static_cast<std::size_t>(contract.output_px) * static_cast<std::size_t>(contract.output_px));
}

RgbOccupancyModel::~RgbOccupancyModel() = default;

void RgbOccupancyModel::predict(const RgbView* views, int count, LocalOccupancy& out) {
  const RgbModelContract& c = contract_;
  const std::string name = file_.string();
  if (count != c.views) {
    throw RgbModelError(name + ": " + std::to_string(count) + " views given, the model takes " + std::to_string(c.views));
  }
  for (int k = 0; k < count; ++k) {
    const RgbView& v = views[k];
    if (v.rgb == nullptr || v.width_px <= 0 || v.height_px <= 0 || v.stride_bytes < 3 * static_cast<std::size_t>(v.width_px)) {
      throw RgbModelError(name + ": view " + std::to_string(k) + " is empty or its stride is short");
    }
  }
  std::string error;
  if (!impl_->net->run(views, impl_->output.data(), error)) throw RgbModelError(name + ": " + error);
  out = LocalOccupancy(LocalOccupancyParams{c.output_px, c.output_m_per_px});
  const float* p = impl_->output.data();
  for (int r = 0; r < c.output_px; ++r)
    for (int col = 0; col < c.output_px; ++col) {
      const float occupied = p[r * c.output_px + col];
      out.set(r, col, std::isfinite(occupied) ? 1.0f - std::clamp(occupied, 0.0f, 1.0f) : kOccupancyUnknown);
    }
}

}  // namespace cmn
