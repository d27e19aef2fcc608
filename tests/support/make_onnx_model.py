#!/usr/bin/python3
"""ONNX models for the RGB adapter's tests and benchmark (issue 13), written with python3-onnx.

  make_onnx_model.py KIND OUT.onnx

KIND:
  crop      1x3x224x896 -> 1x1x128x128: the red channel of the input's top-left 128 x 128 (the
            front view) through a sigmoid: out[r, c] = sigmoid(x[0, 0, r, c]).
  crop_right  the same from the second view (columns 224..351): the views' order.
  crop_blue   the same from the blue channel: the channel order.
  wrong_input   takes 1x3x224x224 (one view).
  wrong_output  gives 1x1x64x64.
  localoccnet   a ResNet-18 trunk and the thesis's decoder with random weights (timing only).
Needs the distro interpreter (/usr/bin/python3), where Debian's python3-onnx lives.
"""
import sys

import numpy as np
import onnx
from onnx import helper, numpy_helper, TensorProto


def slice_model(channel, col0, in_w=896, out_px=128):
    starts = numpy_helper.from_array(np.array([0, channel, 0, col0], dtype=np.int64), "starts")
    ends = numpy_helper.from_array(np.array([1, channel + 1, out_px, col0 + out_px], dtype=np.int64), "ends")
    nodes = [helper.make_node("Slice", ["x", "starts", "ends"], ["s"]), helper.make_node("Sigmoid", ["s"], ["y"])]
    x = helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3, 224, in_w])
    y = helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 1, out_px, out_px])
    return helper.make_graph(nodes, "crop", [x], [y], initializer=[starts, ends])


def conv(nodes, inits, name, x, cin, cout, k, stride, rng):
    w = numpy_helper.from_array((rng.standard_normal((cout, cin, k, k)) * np.sqrt(2.0 / (cin * k * k))).astype(np.float32), name + "_w")
    b = numpy_helper.from_array(np.zeros(cout, dtype=np.float32), name + "_b")
    inits += [w, b]
    nodes.append(helper.make_node("Conv", [x, w.name, b.name], [name], kernel_shape=[k, k], strides=[stride, stride],
                                  pads=[k // 2] * 4))
    return name


def relu(nodes, x, name):
    nodes.append(helper.make_node("Relu", [x], [name]))
    return name


def localoccnet():
    rng = np.random.default_rng(1)
    nodes, inits = [], []
    t = relu(nodes, conv(nodes, inits, "c1", "x", 3, 64, 7, 2, rng), "r1")
    nodes.append(helper.make_node("MaxPool", [t], ["p1"], kernel_shape=[3, 3], strides=[2, 2], pads=[1, 1, 1, 1]))
    t, cin = "p1", 64
    for stage, cout in enumerate([64, 128, 256, 512]):
        for block in range(2):
            stride = 2 if (stage > 0 and block == 0) else 1
            n = f"s{stage}b{block}"
            a = relu(nodes, conv(nodes, inits, n + "a", t, cin, cout, 3, stride, rng), n + "ra")
            b = conv(nodes, inits, n + "b", a, cout, cout, 3, 1, rng)
            skip = t if (stride == 1 and cin == cout) else conv(nodes, inits, n + "d", t, cin, cout, 1, stride, rng)
            nodes.append(helper.make_node("Add", [b, skip], [n + "sum"]))
            t, cin = relu(nodes, n + "sum", n + "out"), cout
    nodes.append(helper.make_node("GlobalAveragePool", [t], ["gap"]))
    nodes.append(helper.make_node("Flatten", ["gap"], ["f"], axis=1))
    for name, (i, o) in {"fc1": (512, 1024), "fc2": (1024, 4096)}.items():
        w = numpy_helper.from_array((rng.standard_normal((o, i)) * 0.01).astype(np.float32), name + "_w")
        b = numpy_helper.from_array(np.zeros(o, dtype=np.float32), name + "_b")
        inits += [w, b]
        src = "f" if name == "fc1" else "fc1r"
        nodes.append(helper.make_node("Gemm", [src, w.name, b.name], [name], transB=1))  # OpenCV wants (out, in)
        nodes.append(helper.make_node("Relu", [name], [name + "r"]))
    shape = numpy_helper.from_array(np.array([1, 64, 8, 8], dtype=np.int64), "shape")
    inits.append(shape)
    nodes.append(helper.make_node("Reshape", ["fc2r", "shape"], ["d0"]))
    t, cin = "d0", 64
    for k, cout in enumerate([64, 32, 16, 8]):
        w = numpy_helper.from_array((rng.standard_normal((cin, cout, 4, 4)) * 0.05).astype(np.float32), f"up{k}_w")
        inits.append(w)
        nodes.append(helper.make_node("ConvTranspose", [t, w.name], [f"up{k}"], kernel_shape=[4, 4], strides=[2, 2],
                                      pads=[1, 1, 1, 1]))
        t, cin = relu(nodes, f"up{k}", f"up{k}r"), cout
    w = numpy_helper.from_array((rng.standard_normal((cin, 1, 1, 1)) * 0.1).astype(np.float32), "head_w")
    inits.append(w)
    nodes.append(helper.make_node("ConvTranspose", [t, w.name], ["head"], kernel_shape=[1, 1]))
    nodes.append(helper.make_node("Sigmoid", ["head"], ["y"]))
    x = helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3, 224, 896])
    y = helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 1, 128, 128])
    return helper.make_graph(nodes, "localoccnet", [x], [y], initializer=inits)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    kind, out = sys.argv[1], sys.argv[2]
    graphs = {
        "crop": lambda: slice_model(0, 0),
        "crop_right": lambda: slice_model(0, 224),
        "crop_blue": lambda: slice_model(2, 0),
        "wrong_input": lambda: slice_model(0, 0, in_w=224),
        "wrong_output": lambda: slice_model(0, 0, out_px=64),
        "localoccnet": localoccnet,
    }
    if kind not in graphs:
        sys.exit(f"make_onnx_model.py: unknown kind {kind!r}; one of {', '.join(graphs)}")
    model = helper.make_model(graphs[kind](), opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, out)


if __name__ == "__main__":
    main()
