#pragma once
// The inputs and outputs an ONNX model declares, read from the file's protobuf without an ONNX
// library (Debian 12 has none for C++ beyond OpenCV, and OpenCV 4.6's DNN runs a model on an
// input of the wrong size without a word: opencv #18072). Only the fields needed are decoded:
// ModelProto.graph (7) -> GraphProto.input (11) / output (12) / initializer (5) ->
// ValueInfoProto.name (1), .type (2) -> TypeProto.tensor_type (1) -> .shape (2) ->
// TensorShapeProto.dim (1) -> dim_value (1) | dim_param (2).

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmn {

class OnnxFormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct OnnxTensorInfo {
  std::string name;
  std::vector<std::int64_t> dims;  // -1: symbolic or absent (dynamic)
};

struct OnnxGraphIo {
  std::vector<OnnxTensorInfo> inputs;   // the graph's inputs that are not initializers (weights)
  std::vector<OnnxTensorInfo> outputs;
};

// Throws OnnxFormatError ("truncated field at byte 812", "no graph") on bytes that are not a
// well-formed ONNX ModelProto.
OnnxGraphIo read_onnx_io(std::span<const std::uint8_t> model);

// "1x3x224x896", "?" for a dynamic dimension.
std::string shape_text(const std::vector<std::int64_t>& dims);

}  // namespace cmn
