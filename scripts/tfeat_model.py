"""TFeat network, the .dfpatch reader, the patch normalisation and the validation metrics.

Shared by scripts/train_tfeat.py (and usable on its own, e.g. to look at a dataset). The
conventions here must match the C++ side exactly:
  - include/dfslam/feature/patch.h: a patch is 32x32 uint8 grey levels; the network input is
        (p - p.mean()) / (p.std(unbiased=False) + 1.0)      per patch, in grey levels;
  - include/dfslam/feature/tfeat_model.h: conv 7x7x32, tanh, max-pool 2x2, conv 6x6x64, tanh,
    flatten (channel-major), fully connected 4096 -> 128; the unit-length L2 normalisation is
    done outside the exported graph;
  - tools/make_patches/patch_dataset.h: the .dfpatch file layout (also docs/training.md).
"""

import dataclasses
import struct

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

PATCH_SIZE = 32
PATCH_PIXELS = PATCH_SIZE * PATCH_SIZE
PATCH_STD_EPSILON = 1.0  # kPatchStdEpsilon in patch.h, grey levels
DESCRIPTOR_DIMS = 128
MAGIC = b"DFPATCH1"
HEADER_BYTES = 64


class TFeat(nn.Module):
    """TFeat (Balntas et al., BMVC 2016) as dfslam runs it; forward() returns raw 128-D outputs.

    Use descriptors() for the unit-length vectors that dfslam compares.

    descriptor_bn adds a BatchNorm1d(128, affine=False) after the fully connected layer for
    TRAINING only (as L2-Net / HardNet end with a BN before the L2 normalisation): it keeps the
    descriptors centred, which stops the hardest-negative loss from collapsing all descriptors
    into a narrow cone early on. At export, folded() merges its running statistics into the
    fully connected layer, so the exported network is plain TFeat.
    """

    def __init__(self, descriptor_bn=False):
        super().__init__()
        self.conv1 = nn.Conv2d(1, 32, kernel_size=7)
        self.pool = nn.MaxPool2d(kernel_size=2, stride=2)
        self.conv2 = nn.Conv2d(32, 64, kernel_size=6)
        self.fc = nn.Linear(64 * 8 * 8, DESCRIPTOR_DIMS)
        self.bn = nn.BatchNorm1d(DESCRIPTOR_DIMS, affine=False) if descriptor_bn else None

    def forward(self, x):
        x = self.pool(torch.tanh(self.conv1(x)))
        x = torch.tanh(self.conv2(x))
        x = self.fc(torch.flatten(x, 1))
        return self.bn(x) if self.bn is not None else x

    def descriptors(self, x):
        return F.normalize(self.forward(x), p=2.0, dim=1, eps=1e-10)

    @torch.no_grad()
    def folded(self):
        """A plain TFeat (no BN) computing what this one computes in eval mode."""
        plain = TFeat(descriptor_bn=False)
        plain.load_state_dict({k: v for k, v in self.state_dict().items()
                               if not k.startswith("bn.")})
        if self.bn is not None:
            inv = 1.0 / torch.sqrt(self.bn.running_var + self.bn.eps)
            plain.fc.weight.copy_(self.fc.weight * inv[:, None])
            plain.fc.bias.copy_((self.fc.bias - self.bn.running_mean) * inv)
        return plain.eval()


class L2NetSmall(nn.Module):
    """An L2-Net / HardNet-family network sized for a CPU (train_tfeat.py --arch l2net).

    HardNet's layout with half the channels: 3x3 convolutions 1 -> 16 -> 16, stride 2 to 32,
    32, stride 2 to 64, 64 (padding 1: 32x32 -> 16x16 -> 8x8), each with batch norm (no affine
    parameters, as L2-Net) and ReLU, then an 8x8 convolution 64 -> 128 and a last batch norm;
    the unit-length L2 normalisation is done outside the exported graph. About 10.1 M
    multiply-adds (20.2 MFLOP) per patch, against TFeat's 6.3 M (12.6 MFLOP).

    folded() merges every batch norm's running statistics into the convolution before it, so
    the exported graph is Conv / Relu only, which OpenCV DNN and dfslam's generic descriptor
    (Descriptor.type onnx, docs/features.md) run; it is not of TFeat's shape, so dfslam runs it
    on OpenCV DNN.
    """

    LAYERS = ((1, 16, 1), (16, 16, 1), (16, 32, 2), (32, 32, 1), (32, 64, 2), (64, 64, 1))

    def __init__(self):
        super().__init__()
        layers = []
        for cin, cout, stride in self.LAYERS:
            layers += [nn.Conv2d(cin, cout, kernel_size=3, stride=stride, padding=1, bias=False),
                       nn.BatchNorm2d(cout, affine=False), nn.ReLU()]
        layers += [nn.Conv2d(64, DESCRIPTOR_DIMS, kernel_size=8, bias=False),
                   nn.BatchNorm2d(DESCRIPTOR_DIMS, affine=False)]
        self.features = nn.Sequential(*layers)

    def forward(self, x):
        return torch.flatten(self.features(x), 1)

    def descriptors(self, x):
        return F.normalize(self.forward(x), p=2.0, dim=1, eps=1e-10)

    @torch.no_grad()
    def folded(self):
        """Conv (with bias) / ReLU only, computing what this network computes in eval mode."""
        out = []
        modules = list(self.features)
        i = 0
        while i < len(modules):
            conv = modules[i]
            bn = modules[i + 1]
            inv = 1.0 / torch.sqrt(bn.running_var + bn.eps)
            fused = nn.Conv2d(conv.in_channels, conv.out_channels, conv.kernel_size,
                              stride=conv.stride, padding=conv.padding, bias=True)
            fused.weight.copy_(conv.weight * inv[:, None, None, None])
            fused.bias.copy_(-bn.running_mean * inv)
            out.append(fused)
            i += 2
            if i < len(modules) and isinstance(modules[i], nn.ReLU):
                out.append(nn.ReLU())
                i += 1
        plain = _Flattened(nn.Sequential(*out))
        return plain.eval()


class _Flattened(nn.Module):
    """features, then flatten to N x D (the exported form of L2NetSmall)."""

    def __init__(self, features):
        super().__init__()
        self.features = features

    def forward(self, x):
        return torch.flatten(self.features(x), 1)

    def descriptors(self, x):
        return F.normalize(self.forward(x), p=2.0, dim=1, eps=1e-10)


ARCHITECTURES = ("tfeat", "l2net")


def build_network(arch, descriptor_bn=False):
    """The network of train_tfeat.py --arch (descriptor_bn applies to tfeat only)."""
    if arch == "tfeat":
        return TFeat(descriptor_bn=descriptor_bn)
    if arch == "l2net":
        return L2NetSmall()
    raise ValueError("unknown architecture " + arch)


def multiply_adds(arch):
    """Multiply-adds of one forward pass (MFLOP = 2 * this / 1e6)."""
    if arch == "tfeat":
        return 26 * 26 * 32 * 49 + 8 * 8 * 64 * 32 * 36 + 4096 * DESCRIPTOR_DIMS
    side, total = PATCH_SIZE, 0
    for cin, cout, stride in L2NetSmall.LAYERS:
        side //= stride
        total += side * side * cout * cin * 9
    return total + DESCRIPTOR_DIMS * 64 * 64


def normalize_patches(patches):
    """uint8 or float patches (N, 32, 32) or (N, 1, 32, 32), grey levels -> (N, 1, 32, 32) input.

    Exactly patch.h's NormalizePatch: (p - mean) / (population std + 1.0), per patch.
    """
    x = patches.to(torch.float32).reshape(-1, 1, PATCH_SIZE, PATCH_SIZE)
    flat = x.reshape(x.shape[0], -1)
    # In double, as the C++ side, then back to float.
    mean = flat.double().mean(dim=1)
    std = flat.double().std(dim=1, unbiased=False)
    out = (flat.double() - mean[:, None]) / (std[:, None] + PATCH_STD_EPSILON)
    return out.to(torch.float32).reshape(-1, 1, PATCH_SIZE, PATCH_SIZE)


@dataclasses.dataclass
class PatchSet:
    """A .dfpatch file in memory. Patches are sorted by point id."""

    patches: np.ndarray  # (N, 32, 32) uint8
    point_id: np.ndarray  # (N,) int32
    source_id: np.ndarray
    scene_id: np.ndarray
    view_id: np.ndarray  # (N,) int16
    octave: np.ndarray
    geometry: np.ndarray  # (N, 3) float32: x, y, angle
    sources: list
    num_points: int
    num_scenes: int

    @property
    def num_patches(self):
        return int(self.patches.shape[0])

    def point_ranges(self):
        """(start, count) per point id, as two int64 arrays of length num_points."""
        counts = np.bincount(self.point_id, minlength=self.num_points).astype(np.int64)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        return starts, counts


def read_patch_set(path):
    with open(path, "rb") as f:
        raw = f.read()
    if len(raw) < HEADER_BYTES or raw[:8] != MAGIC:
        raise ValueError(f"{path}: not a DFPATCH1 patch file")
    version, patch_size, n, points, sources, scenes = struct.unpack_from("<IIQQII", raw, 8)
    if version != 1 or patch_size != PATCH_SIZE:
        raise ValueError(f"{path}: version {version} / patch_size {patch_size} unsupported")
    off = HEADER_BYTES

    def take(dtype, count):
        nonlocal off
        dtype = np.dtype(dtype)
        if off + dtype.itemsize * count > len(raw):
            raise ValueError(f"{path}: file is truncated")
        a = np.frombuffer(raw, dtype=dtype, count=count, offset=off)
        off += dtype.itemsize * count
        return a

    patches = take(np.uint8, n * PATCH_PIXELS).reshape(n, PATCH_SIZE, PATCH_SIZE)
    point_id = take("<i4", n)
    source_id = take("<i4", n)
    scene_id = take("<i4", n)
    view_id = take("<i2", n)
    octave = take("<i2", n)
    geometry = take("<f4", 3 * n).reshape(n, 3)
    names = []
    for _ in range(sources):
        (length,) = take("<u4", 1)
        try:
            names.append(bytes(take(np.uint8, int(length))).decode("utf-8"))
        except UnicodeDecodeError:
            raise ValueError(f"{path}: a source name is not UTF-8")
    if n and (np.any(np.diff(point_id) < 0) or point_id[0] < 0 or point_id[-1] >= points):
        raise ValueError(f"{path}: point ids are not sorted or out of range")
    return PatchSet(patches, point_id, source_id, scene_id, view_id, octave, geometry, names,
                    int(points), int(scenes))


def write_patch_set(path, patches, point_id, source_id=None, sources=("synthetic",)):
    """Writes a minimal .dfpatch (used by the checks to hand patches to the C++ tools)."""
    n = int(patches.shape[0])
    point_id = np.asarray(point_id, dtype="<i4")
    zeros32 = np.zeros(n, dtype="<i4")
    source_id = zeros32 if source_id is None else np.asarray(source_id, dtype="<i4")
    header = MAGIC + struct.pack("<IIQQII", 1, PATCH_SIZE, n, int(point_id.max(initial=-1)) + 1,
                                 len(sources), 1)
    header += b"\0" * (HEADER_BYTES - len(header))
    with open(path, "wb") as f:
        f.write(header)
        f.write(np.ascontiguousarray(patches, dtype=np.uint8).tobytes())
        f.write(point_id.tobytes())
        f.write(source_id.tobytes())
        f.write(zeros32.tobytes())  # scene_id
        f.write(np.zeros(n, "<i2").tobytes())  # view_id
        f.write(np.zeros(n, "<i2").tobytes())  # octave
        f.write(np.zeros(3 * n, "<f4").tobytes())
        for s in sources:
            b = s.encode("utf-8")
            f.write(struct.pack("<I", len(b)) + b)


@torch.no_grad()
def describe(model, patches_uint8, batch=2048, device="cpu"):
    """Unit descriptors (N, 128) float32 numpy of uint8 patches (N, 32, 32)."""
    model.eval()
    out = []
    for i in range(0, len(patches_uint8), batch):
        x = normalize_patches(torch.from_numpy(np.asarray(patches_uint8[i:i + batch])))
        out.append(model.descriptors(x.to(device)).cpu())
    if not out:
        return np.zeros((0, DESCRIPTOR_DIMS), np.float32)
    return torch.cat(out).numpy()


def fpr_at_95_tpr(pos_dist, neg_dist):
    """False positive rate at the distance threshold that accepts 95% of the positives."""
    threshold = np.quantile(pos_dist, 0.95)
    return float(np.mean(neg_dist <= threshold))


def average_precision(correct_sorted):
    """AP of a ranked list of booleans (HPatches matching task style)."""
    correct_sorted = np.asarray(correct_sorted, dtype=np.float64)
    if correct_sorted.size == 0:
        return 0.0
    hits = np.cumsum(correct_sorted)
    precision = hits / np.arange(1, correct_sorted.size + 1)
    total = correct_sorted.sum()
    return float((precision * correct_sorted).sum() / total) if total > 0 else 0.0


def evaluate(model, data, rng, max_points=4000, device="cpu"):
    """Validation metrics on a PatchSet: FPR95 (verification) and matching mAP.

    FPR95: one positive pair per point (two of its views at random) and as many negative pairs
    (the first patch against the second patch of another random point).
    Matching mAP (HPatches matching style): for every scene and view k > 0, each reference
    patch (view 0) with an observation in view k is a query against all patches of view k in
    that scene; its nearest neighbour is correct if it is the same point; the queries sorted by
    distance give an AP; mAP is the mean over (scene, view) pairs.
    """
    starts, counts = data.point_ranges()
    # Whole scenes, in random order, until max_points points: matching needs every patch of a
    # scene's views, so scenes are never cut into.
    point_scene = data.scene_id[starts]
    scene_points = np.bincount(point_scene, minlength=data.num_scenes)
    order = rng.permutation(data.num_scenes)
    taken = order[:max(1, int(np.searchsorted(np.cumsum(scene_points[order]), max_points) + 1))]
    chosen = np.isin(point_scene, taken)
    points = np.nonzero(chosen)[0]
    first = starts[points]
    second = starts[points] + 1 + (rng.random(len(points)) * (counts[points] - 1)).astype(np.int64)
    idx = np.nonzero(chosen[data.point_id])[0]
    desc = describe(model, data.patches[idx], device=device)
    where = np.full(data.num_patches, -1, np.int64)
    where[idx] = np.arange(len(idx))
    a, b = desc[where[first]], desc[where[second]]
    pos = np.linalg.norm(a - b, axis=1)
    shift = 1 + rng.integers(0, max(1, len(points) - 1), size=len(points))
    other = (np.arange(len(points)) + shift) % len(points)
    neg = np.linalg.norm(a - b[other], axis=1)
    fpr95 = fpr_at_95_tpr(pos, neg)

    aps = []
    scene = data.scene_id[idx]
    view = data.view_id[idx]
    pid = data.point_id[idx]
    for s in np.unique(scene):
        in_scene = np.nonzero(scene == s)[0]
        ref = in_scene[view[in_scene] == 0]
        for k in np.unique(view[in_scene]):
            if k == 0:
                continue
            db = in_scene[view[in_scene] == k]
            queries = ref[np.isin(pid[ref], pid[db])]
            if len(queries) < 2:
                continue
            d = torch.cdist(torch.from_numpy(desc[queries]), torch.from_numpy(desc[db])).numpy()
            nn_idx = d.argmin(axis=1)
            nn_dist = d[np.arange(len(queries)), nn_idx]
            correct = pid[db][nn_idx] == pid[queries]
            aps.append(average_precision(correct[np.argsort(nn_dist, kind="stable")]))
    mean_ap = float(np.mean(aps)) if aps else 0.0
    return {"fpr95": fpr95, "map": mean_ap, "pos_mean": float(pos.mean()),
            "neg_mean": float(neg.mean()), "points": int(len(points))}


def _distance_report(argv=None):
    """CLI: distance distributions of an exported model on a .dfpatch split (for thresholds)."""
    import argparse
    import cv2

    p = argparse.ArgumentParser(
        description="L2 distances of matching and non-matching pairs of an ONNX TFeat model "
                    "on a .dfpatch file (for choosing SLAM matching thresholds).")
    p.add_argument("command", choices=["distances"])
    p.add_argument("--onnx", required=True)
    p.add_argument("--data", required=True, help=".dfpatch file (use a held-out split)")
    p.add_argument("--max-points", type=int, default=5000)
    p.add_argument("--seed", type=int, default=3)
    args = p.parse_args(argv)
    data = read_patch_set(args.data)
    rng = np.random.default_rng(args.seed)
    starts, counts = data.point_ranges()
    points = rng.permutation(data.num_points)[:args.max_points]
    a_idx = starts[points]
    b_idx = starts[points] + 1 + (rng.random(len(points)) * (counts[points] - 1)).astype(np.int64)
    net = cv2.dnn.readNetFromONNX(args.onnx)

    def run(idx):
        out = []
        for i in range(0, len(idx), 1024):
            net.setInput(normalize_patches(torch.from_numpy(data.patches[idx[i:i + 1024]])).numpy())
            out.append(net.forward())
        d = np.concatenate(out)
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    a, b = run(a_idx), run(b_idx)
    pos = np.linalg.norm(a - b, axis=1)
    neg = np.linalg.norm(a - np.roll(b, 1, axis=0), axis=1)
    # Nearest non-matching neighbour of each anchor among all other points' patches.
    d = torch.cdist(torch.from_numpy(a), torch.from_numpy(b)).numpy()
    np.fill_diagonal(d, np.inf)
    hardest = d.min(axis=1)
    q = [1, 5, 10, 50, 90, 95, 99]
    print(f"{len(points)} points of {args.data}")
    print("quantile%   " + " ".join(f"{x:>6}" for x in q))
    for name, v in (("matching", pos), ("random non-matching", neg),
                    ("nearest non-matching", hardest)):
        print(f"{name:<22}" + " ".join(f"{np.percentile(v, x):6.3f}" for x in q))


if __name__ == "__main__":
    _distance_report()
