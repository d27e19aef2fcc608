#pragma once
// The RGB adapter's test models (issue 13), written at test time by tests/support/make_onnx_model.py
// with the distro's interpreter (Debian's python3-onnx, which tools/setup.sh installs).

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "tests/support/run_binary.hpp"

namespace cmn::testing {

// Writes the model KIND (make_onnx_model.py's list) as DIR/KIND.onnx and returns its path.
inline std::filesystem::path make_onnx_model(const std::string& kind, const std::filesystem::path& dir) {
  const std::filesystem::path out = dir / (kind + ".onnx");
  const RunResult r = run_command("/usr/bin/python3 " +
                                      (std::filesystem::path(CMN_SOURCE_DIR) / "tests/support/make_onnx_model.py").string() +
                                      " " + kind + " " + out.string(),
                                  dir);
  EXPECT_EQ(r.code, 0) << "python3-onnx (tools/setup.sh installs it): " << r.err;
  return out;
}

}  // namespace cmn::testing
