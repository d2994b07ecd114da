#!/usr/bin/python3
"""Writes a small patch-descriptor ONNX model of an architecture dfslam does not ship, with
seeded random weights, for the tests of the generic descriptor (Descriptor.type: onnx).

Architecture (not TFeat's): input N x 1 x P x P (P = --patch-size, default 40), three 3x3
convolutions with stride 2 and padding 1 (1 -> 8 -> 16 -> 16 channels), each followed by ReLU,
flatten (16 * ceil(P/8)^2), fully connected -> --dims outputs (default 64). No normalisation in
the graph. Meant to be fed x / 255 - 0.5 (Descriptor.normalization: fixed, inputScale 1/255,
inputOffset -0.5); --settings also writes those Descriptor.* keys.

Built with onnx.helper and numpy only (no torch), so it is fast and deterministic for a seed.

Usage:
    /usr/bin/python3 scripts/make_random_onnx_descriptor.py --out small.onnx --settings keys.yaml
    /usr/bin/python3 scripts/make_random_onnx_descriptor.py --out wrong.onnx --patch-size 48
Exit status 77 (skip) when numpy or onnx is missing.
"""
import argparse
import sys

try:
    import numpy as np
    import onnx
    from onnx import TensorProto, helper, numpy_helper
except ImportError as e:  # the tests skip on 77
    print("SKIP: needs numpy and onnx for /usr/bin/python3 (%s)" % e)
    sys.exit(77)


def conv_layer(rng, name, cin, cout, x):
    fan_in = cin * 9
    w = rng.normal(0.0, np.sqrt(2.0 / fan_in), size=(cout, cin, 3, 3)).astype(np.float32)
    b = rng.normal(0.0, 0.05, size=(cout,)).astype(np.float32)
    inits = [numpy_helper.from_array(w, name + "_w"), numpy_helper.from_array(b, name + "_b")]
    conv = helper.make_node("Conv", [x, name + "_w", name + "_b"], [name + "_c"], name=name,
                            kernel_shape=[3, 3], strides=[2, 2], pads=[1, 1, 1, 1])
    relu = helper.make_node("Relu", [name + "_c"], [name + "_r"], name=name + "_relu")
    return inits, [conv, relu], name + "_r"


def build(patch_size, dims, seed):
    rng = np.random.default_rng(seed)
    inits, nodes = [], []
    x = "patch"
    side = patch_size
    for name, cin, cout in (("conv1", 1, 8), ("conv2", 8, 16), ("conv3", 16, 16)):
        i, n, x = conv_layer(rng, name, cin, cout, x)
        inits += i
        nodes += n
        side = (side + 1) // 2
    nodes.append(helper.make_node("Flatten", [x], ["flat"], name="flatten", axis=1))
    features = 16 * side * side
    w = rng.normal(0.0, np.sqrt(1.0 / features), size=(dims, features)).astype(np.float32)
    b = np.zeros((dims,), dtype=np.float32)
    inits += [numpy_helper.from_array(w, "fc_w"), numpy_helper.from_array(b, "fc_b")]
    nodes.append(helper.make_node("Gemm", ["flat", "fc_w", "fc_b"], ["descriptor"], name="fc",
                                  transB=1))
    graph = helper.make_graph(
        nodes, "random_patch_descriptor",
        [helper.make_tensor_value_info("patch", TensorProto.FLOAT, ["N", 1, patch_size, patch_size])],
        [helper.make_tensor_value_info("descriptor", TensorProto.FLOAT, ["N", dims])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 11)],
                              producer_name="dfslam make_random_onnx_descriptor.py")
    model.ir_version = 6  # OpenCV 4.6 reads IR 6 / opset 11
    onnx.checker.check_model(model)
    return model


def settings_keys(model_path, patch_size, dims):
    return ("Descriptor.type: \"onnx\"\n"
            "Descriptor.model: \"%s\"\n"
            "Descriptor.executor: \"opencv\"\n"
            "Descriptor.patchSize: %d\n"
            "Descriptor.patchSupport: %d\n"
            "Descriptor.rotate: 1\n"
            "Descriptor.normalization: \"fixed\"\n"
            "Descriptor.inputScale: 0.00392156862745098\n"
            "Descriptor.inputOffset: -0.5\n"
            "Descriptor.outputDims: %d\n"
            "Descriptor.l2Normalize: 1\n" % (model_path, patch_size, patch_size, dims))


def main():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="ONNX file to write")
    p.add_argument("--patch-size", type=int, default=40, help="input patch edge P (default 40)")
    p.add_argument("--dims", type=int, default=64, help="output dimension (default 64)")
    p.add_argument("--seed", type=int, default=1, help="weight seed (default 1)")
    p.add_argument("--settings", help="also write the matching Descriptor.* keys to this file")
    a = p.parse_args()
    onnx.save(build(a.patch_size, a.dims, a.seed), a.out)
    if a.settings:
        with open(a.settings, "w") as f:
            f.write(settings_keys(a.out, a.patch_size, a.dims))
    print("wrote %s (%dx%d -> %d)" % (a.out, a.patch_size, a.patch_size, a.dims))


if __name__ == "__main__":
    main()
