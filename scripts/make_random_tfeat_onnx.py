#!/usr/bin/python3
"""Writes TFeat-architecture ONNX models with seeded random weights, for tests.

TFeat (Balntas et al., BMVC 2016): input Nx1x32x32 (a normalised grey patch, see
include/dfslam/feature/patch.h), conv 7x7 -> 32, tanh, max-pool 2x2, conv 6x6 -> 64, tanh,
flatten (4096), fully connected -> 128. The L2 normalisation of the descriptor is done by dfslam
outside the graph.

Usage (torch 1.13 and onnx are installed for /usr/bin/python3):
    /usr/bin/python3 scripts/make_random_tfeat_onnx.py --out models/tfeat_random.onnx --seed 1
    /usr/bin/python3 scripts/make_random_tfeat_onnx.py --out bad.onnx --variant wrong_input

Variants (all but "tfeat" are deliberately wrong, for the model-error tests):
    tfeat          the real architecture (the default)
    wrong_input    the same layers on a 1x48x48 input (output 64*14*14 -> 128)
    wrong_output   output dimension 64 instead of 128
    relu           ReLU instead of tanh (shapes fit, ops do not)
The export is deterministic for a given seed and torch version.
"""
import argparse
import hashlib

import torch
import torch.nn as nn


class TFeat(nn.Module):
    def __init__(self, input_size=32, out_dims=128, activation=nn.Tanh):
        super().__init__()
        self.features = nn.Sequential(
            nn.Conv2d(1, 32, kernel_size=7),
            activation(),
            nn.MaxPool2d(kernel_size=2, stride=2),
            nn.Conv2d(32, 64, kernel_size=6),
            activation(),
        )
        side = ((input_size - 6) // 2) - 5
        self.fc = nn.Linear(64 * side * side, out_dims)

    def forward(self, x):
        x = self.features(x)
        # torch.flatten keeps the batch axis dynamic (x.view(N, -1) would bake N into the graph).
        x = torch.flatten(x, 1)
        return self.fc(x)


def build(variant):
    if variant == "tfeat":
        return TFeat(), 32
    if variant == "wrong_input":
        return TFeat(input_size=48), 48
    if variant == "wrong_output":
        return TFeat(out_dims=64), 32
    if variant == "relu":
        return TFeat(activation=nn.ReLU), 32
    raise SystemExit("unknown variant " + variant)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="ONNX file to write")
    parser.add_argument("--seed", type=int, default=1, help="torch.manual_seed for the weights")
    parser.add_argument("--variant", default="tfeat",
                        choices=["tfeat", "wrong_input", "wrong_output", "relu"])
    args = parser.parse_args()

    torch.manual_seed(args.seed)
    model, side = build(args.variant)
    model.eval()
    dummy = torch.zeros(2, 1, side, side)
    torch.onnx.export(model, dummy, args.out, opset_version=11,
                      input_names=["patches"], output_names=["descriptors"],
                      dynamic_axes={"patches": {0: "batch"}, "descriptors": {0: "batch"}},
                      do_constant_folding=True)
    with open(args.out, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    print(f"{args.out}: variant {args.variant}, seed {args.seed}, sha256 {digest}")


if __name__ == "__main__":
    main()
