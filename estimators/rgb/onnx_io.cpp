#include "estimators/rgb/onnx_io.hpp"

#include <algorithm>
#include <set>

namespace cmn {
namespace {

// A cursor over protobuf bytes: varints, and length-delimited fields as sub-ranges.
class Reader {
 public:
  Reader(const std::uint8_t* begin, const std::uint8_t* end, const std::uint8_t* origin)
      : p_(begin), end_(end), origin_(origin) {}
  bool done() const { return p_ >= end_; }

  std::uint64_t varint() {
    std::uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p_ >= end_) fail("truncated varint");
      const std::uint8_t b = *p_++;
      v |= static_cast<std::uint64_t>(b & 0x7f) << shift;
      if ((b & 0x80) == 0) return v;
    }
    fail("varint longer than 10 bytes");
  }
  Reader bytes() {
    const std::uint64_t n = varint();
    if (n > static_cast<std::uint64_t>(end_ - p_)) fail("truncated field");
    Reader sub(p_, p_ + n, origin_);
    p_ += n;
    return sub;
  }
  std::string string() {
    Reader r = bytes();
    return std::string(r.p_, r.end_);
  }
  void skip(std::uint32_t wire) {
    switch (wire) {
      case 0: (void)varint(); return;
      case 1: advance(8); return;
      case 2: (void)bytes(); return;
      case 5: advance(4); return;
      default: fail("unknown wire type " + std::to_string(wire));
    }
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw OnnxFormatError(what + " at byte " + std::to_string(p_ - origin_));
  }

 private:
  void advance(std::size_t n) {
    if (n > static_cast<std::size_t>(end_ - p_)) fail("truncated field");
    p_ += n;
  }
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  const std::uint8_t* origin_;
};

// Calls on(field, wire, reader) for each field of the message in `r`.
template <class On>
void fields(Reader r, On on) {
  while (!r.done()) {
    const std::uint64_t key = r.varint();
    const auto field = static_cast<std::uint32_t>(key >> 3), wire = static_cast<std::uint32_t>(key & 7);
    if (field == 0) r.fail("field number 0");
    on(field, wire, r);
  }
}

std::vector<std::int64_t> shape_of(Reader shape) {
  std::vector<std::int64_t> dims;
  fields(shape, [&](std::uint32_t f, std::uint32_t w, Reader& r) {
    if (f != 1 || w != 2) return r.skip(w);
    std::int64_t d = -1;
    fields(r.bytes(), [&](std::uint32_t df, std::uint32_t dw, Reader& dr) {
      if (df == 1 && dw == 0) {
        d = static_cast<std::int64_t>(dr.varint());
      } else {
        dr.skip(dw);
      }
    });
    dims.push_back(d);
  });
  return dims;
}

OnnxTensorInfo value_info(Reader info) {
  OnnxTensorInfo out;
  fields(info, [&](std::uint32_t f, std::uint32_t w, Reader& r) {
    if (f == 1 && w == 2) {
      out.name = r.string();
    } else if (f == 2 && w == 2) {  // TypeProto
      fields(r.bytes(), [&](std::uint32_t tf, std::uint32_t tw, Reader& tr) {
        if (tf != 1 || tw != 2) return tr.skip(tw);  // tensor_type
        fields(tr.bytes(), [&](std::uint32_t sf, std::uint32_t sw, Reader& sr) {
          if (sf == 2 && sw == 2) {
            out.dims = shape_of(sr.bytes());
          } else {
            sr.skip(sw);
          }
        });
      });
    } else {
      r.skip(w);
    }
  });
  return out;
}

}  // namespace

OnnxGraphIo read_onnx_io(std::span<const std::uint8_t> model) {
  const std::uint8_t* begin = model.data();
  Reader top(begin, begin + model.size(), begin);
  bool have_graph = false;
  OnnxGraphIo io;
  std::vector<OnnxTensorInfo> inputs;
  std::set<std::string> initializers;
  fields(top, [&](std::uint32_t f, std::uint32_t w, Reader& r) {
    if (f != 7 || w != 2) return r.skip(w);
    have_graph = true;
    fields(r.bytes(), [&](std::uint32_t gf, std::uint32_t gw, Reader& g) {
      if (gw != 2) return g.skip(gw);
      if (gf == 11) {
        inputs.push_back(value_info(g.bytes()));
      } else if (gf == 12) {
        io.outputs.push_back(value_info(g.bytes()));
      } else if (gf == 5) {  // TensorProto: its name is field 8
        fields(g.bytes(), [&](std::uint32_t tf, std::uint32_t tw, Reader& t) {
          if (tf == 8 && tw == 2) {
            initializers.insert(t.string());
          } else {
            t.skip(tw);
          }
        });
      } else {
        g.skip(gw);
      }
    });
  });
  if (!have_graph) throw OnnxFormatError("no graph in the model");
  for (OnnxTensorInfo& i : inputs)
    if (!initializers.contains(i.name)) io.inputs.push_back(std::move(i));
  if (io.inputs.empty() || io.outputs.empty()) throw OnnxFormatError("the graph declares no input or no output");
  return io;
}

std::string shape_text(const std::vector<std::int64_t>& dims) {
  std::string s;
  for (const std::int64_t d : dims) s += (s.empty() ? "" : "x") + (d < 0 ? std::string("?") : std::to_string(d));
  return s.empty() ? "(scalar)" : s;
}

}  // namespace cmn
