#!/usr/bin/python3
"""Smoke test of the TFeat training pipeline (docs/training.md, "Tests").

Builds a tiny dataset from seeded procedural images with dfslam_make_patches (no download),
then runs scripts/train_tfeat.py a few seconds at a time and checks:
  1. hardnet + --descriptor-bn, 2 epochs: per-epoch loss / FPR95 / mAP lines, history.json,
     an ONNX file (opset 11, dynamic batch, the TFeat graph), and the script's own checks
     (folded BN, OpenCV DNN, dfslam_check_tfeat) ran and passed within 1e-4;
  2. determinism: the same command twice gives byte-identical ONNX files, another seed not;
  3. resume: --stop-after 1 then --resume gives the ONNX (and history) of the straight run;
     resuming with other settings is refused;
  4. the plain recipe trains and exports (1 epoch);
  4b. --arch l2net (1 epoch): the folded Conv / Relu export, its metadata and Descriptor.* keys;
  5. a missing, truncated or corrupt --train file: non-zero exit, a message naming the file,
     no traceback.
Exit 0 pass, 1 fail, 77 skip (no torch / onnx / cv2 / numpy in /usr/bin/python3).

  /usr/bin/python3 tests/training/train_tfeat_smoke.py --make-patches PATH --check-tool PATH
      [--keep DIR]   (keep the work folder there instead of a deleted temporary one)
"""

import argparse
import importlib
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

SKIP = 77
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TRAIN_SCRIPT = os.path.join(REPO, "scripts", "train_tfeat.py")
TOLERANCE = 1e-4  # the OpenCV DNN / C++ agreement bound

# Small enough for seconds on one core: 2 epochs x 8 steps of 32 pairs; the validation
# subset is the whole (2-scene) validation split.
COMMON = ["--epochs", "2", "--pairs-per-epoch", "256", "--batch", "32", "--lr", "0.1",
          "--threads", "1", "--log-every", "4", "--val-points", "400"]


class Failure(Exception):
    pass


def expect(condition, what):
    if not condition:
        raise Failure(what)


# ----------------------------------------------------------------------------------------------
# Dataset

def texture(np, cv2, seed, width=400, height=300):
    """A grey image with structure at several scales and many corners (shapes on noise)."""
    rng = np.random.default_rng(seed)
    img = np.zeros((height, width), np.float32)
    for cell in (4, 16, 64):
        small = rng.random((height // cell + 2, width // cell + 2)).astype(np.float32)
        big = cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)
        img += big * (cell / 32.0)
    img = (img - img.min()) / (img.max() - img.min()) * 120 + 60
    for _ in range(60):
        grey = float(rng.integers(0, 256))
        x, y = int(rng.integers(0, width)), int(rng.integers(0, height))
        size = int(rng.integers(4, 30))
        kind = int(rng.integers(0, 3))
        if kind == 0:
            cv2.rectangle(img, (x, y), (x + size, y + int(rng.integers(4, 30))), grey, -1)
        elif kind == 1:
            cv2.circle(img, (x, y), size // 2, grey, -1)
        else:
            corners = np.array([[x, y]]) + rng.integers(-size, size, size=(3, 2))
            cv2.fillPoly(img, [corners.astype(np.int32)], grey)
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    return np.clip(img, 0, 255).astype(np.uint8)


def make_dataset(np, cv2, make_patches, work):
    images = os.path.join(work, "images")
    os.makedirs(images)
    for i in range(4):
        expect(cv2.imwrite(os.path.join(images, f"tex{i}.png"), texture(np, cv2, 100 + i)),
               "cannot write the test images")
    data = os.path.join(work, "data")
    cmd = [make_patches, "--images", images, "--val-sources", "tex3", "--scenes", "2",
           "--views", "4", "--width", "320", "--height", "240", "--num-features", "200",
           "--seed", "5", "-q"]
    run_ok(cmd + ["--out", data, "--threads", "1"], "dfslam_make_patches")
    # The output does not depend on --threads (docs/training.md).
    run_ok(cmd + ["--out", data + "_t2", "--threads", "2"], "dfslam_make_patches --threads 2")
    for name in ("train.dfpatch", "val.dfpatch"):
        expect(read(os.path.join(data, name)) == read(os.path.join(data + "_t2", name)),
               f"dfslam_make_patches: {name} differs between --threads 1 and 2")
    with open(os.path.join(data, "summary.tsv")) as f:
        rows = [line.split("\t") for line in f.read().splitlines()[1:]]
    split = {r[0]: r[1] for r in rows}
    expect(split == {"tex0": "train", "tex1": "train", "tex2": "train", "tex3": "val"},
           f"summary.tsv: unexpected split {split}")
    sys.path.insert(0, os.path.join(REPO, "scripts"))
    import tfeat_model as tm
    train, val = (tm.read_patch_set(os.path.join(data, name))
                  for name in ("train.dfpatch", "val.dfpatch"))
    # Enough points for 8 batches of 32 distinct points, and a real validation split.
    expect(train.num_points >= 300 and val.num_points >= 100,
           f"dataset too small: {train.num_points} train / {val.num_points} val points")
    expect(set(train.sources[i] for i in set(train.source_id.tolist())) == {"tex0", "tex1", "tex2"}
           and set(val.sources[i] for i in set(val.source_id.tolist())) == {"tex3"},
           "train/val sources are not split by image")
    print(f"dataset: {train.num_patches} train patches ({train.num_points} points), "
          f"{val.num_patches} val patches ({val.num_points} points)", flush=True)
    return os.path.join(data, "train.dfpatch"), os.path.join(data, "val.dfpatch")


# ----------------------------------------------------------------------------------------------
# Running the script

def read(path):
    with open(path, "rb") as f:
        return f.read()


def run(cmd):
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    t0 = time.time()
    result = subprocess.run(cmd, capture_output=True, text=True, env=env)
    return result, time.time() - t0


def run_ok(cmd, what):
    result, seconds = run(cmd)
    if result.returncode != 0:
        raise Failure(f"{what} failed (exit {result.returncode}):\n$ {' '.join(cmd)}\n"
                      f"{result.stdout}{result.stderr}")
    print(f"  {what}: ok ({seconds:.1f} s)", flush=True)
    return result


def train(what, out_dir, extra):
    cmd = [sys.executable, TRAIN_SCRIPT, "--out-dir", out_dir] + extra
    result = run_ok(cmd, what)
    return result.stdout


def onnx_path(out_dir):
    return os.path.join(out_dir, "model.onnx")


def history_of(out_dir):
    with open(os.path.join(out_dir, "history.json")) as f:
        return json.load(f)


# ----------------------------------------------------------------------------------------------
# Checks

def check_epoch_lines(log, epochs, with_val=True):
    for e in range(1, epochs + 1):
        expect(re.search(rf"epoch {e}/{epochs} step \d+/8 loss \d+\.\d+ ", log),
               f"no step progress line for epoch {e}:\n{log}")
        if with_val:
            expect(re.search(rf"epoch {e}: loss \d+\.\d+, val FPR95 \d+\.\d+%, val mAP \d+\.\d+%",
                             log), f"no per-epoch loss / FPR95 / mAP line for epoch {e}:\n{log}")


def check_history(history, epochs):
    expect(len(history) == epochs and [h["epoch"] for h in history] == list(range(1, epochs + 1)),
           f"history.json: expected epochs 1..{epochs}, got {history}")
    for h in history:
        expect(h["step"] == 8 * h["epoch"], f"history.json: step {h['step']} at epoch {h['epoch']}")
        for key in ("loss", "val_fpr95", "val_map"):
            expect(isinstance(h[key], float) and math.isfinite(h[key]),
                   f"history.json: {key} = {h[key]!r}")
        # Margin 1: the hardest-negative loss starts near 1 and stays below ~2.
        expect(0.0 < h["loss"] < 2.0, f"history.json: loss {h['loss']} outside (0, 2)")
        expect(0.0 <= h["val_fpr95"] <= 1.0 and 0.0 <= h["val_map"] <= 1.0,
               f"history.json: metrics out of [0, 1]: {h}")


def check_script_checks(log, cpp=True):
    """The script's own export checks ran and passed (their log lines, their numbers)."""
    m = re.search(r"check: folded vs trained network: max abs diff (\S+)", log)
    expect(m and float(m.group(1)) < TOLERANCE, f"no / failed descriptor-BN fold check:\n{log}")
    m = re.search(r"check: OpenCV DNN vs torch, (\d+) patches: max abs diff (\S+)", log)
    expect(m and int(m.group(1)) > 0 and float(m.group(2)) < TOLERANCE,
           f"no / failed OpenCV DNN check:\n{log}")
    if not cpp:
        return
    expect("NOT checked" not in log and "skipped" not in log, f"C++ check did not run:\n{log}")
    m = re.search(r"check: (\d+) patches; max abs diff from opencv-dnn:((?: native-\w+ \S+)+)", log)
    expect(m and "native-scalar" in m.group(2), f"no dfslam_check_tfeat output line:\n{log}")
    for value in re.findall(r"native-\w+ (\S+)", m.group(2)):
        expect(float(value) < TOLERANCE, f"dfslam_check_tfeat: {m.group(0)}")
    m = re.search(r"check: C\+\+ \(C\+\+ normalisation\) vs torch, unit descriptors: max abs "
                  r"diff opencv (\S+), native (\S+)", log)
    expect(m and float(m.group(1)) < TOLERANCE and float(m.group(2)) < TOLERANCE,
           f"no / failed C++ executor check:\n{log}")


def check_onnx(np, cv2, path, recipe):
    import onnx
    expect(os.path.isfile(path) and os.path.getsize(path) > 1000000, f"{path}: no ONNX export")
    proto = onnx.load(path)
    onnx.checker.check_model(proto)
    opsets = {o.domain or "ai.onnx": o.version for o in proto.opset_import}
    expect(opsets.get("ai.onnx") == 11, f"{path}: opset {opsets}, expected 11")
    expect([n.op_type for n in proto.graph.node] ==
           ["Conv", "Tanh", "MaxPool", "Conv", "Tanh", "Flatten", "Gemm"],
           f"{path}: unexpected graph {[n.op_type for n in proto.graph.node]}")

    def dims(value_info):
        return [d.dim_param or d.dim_value for d in value_info.type.tensor_type.shape.dim]

    expect(dims(proto.graph.input[0]) == ["batch", 1, 32, 32]
           and dims(proto.graph.output[0]) == ["batch", 128],
           f"{path}: input {dims(proto.graph.input[0])}, output {dims(proto.graph.output[0])}")
    meta = {p.key: p.value for p in proto.metadata_props}
    expect(meta.get("recipe") == recipe, f"{path}: metadata recipe {meta.get('recipe')}")
    # Dynamic batch in OpenCV DNN too: batch 1 and batch 5 give the same rows.
    net = cv2.dnn.readNetFromONNX(path)
    x = np.random.default_rng(3).standard_normal((5, 1, 32, 32)).astype(np.float32)
    net.setInput(x)
    five = net.forward().copy()
    net.setInput(x[2:3])
    one = net.forward()
    expect(five.shape == (5, 128) and np.all(np.isfinite(five)), f"{path}: output {five.shape}")
    expect(float(np.abs(five[2:3] - one).max()) < 1e-5, f"{path}: batch 1 != row of batch 5")


def check_bad_input(what, path, extra):
    cmd = [sys.executable, TRAIN_SCRIPT, "--train", path] + extra
    result, seconds = run(cmd)
    text = result.stdout + result.stderr
    expect(result.returncode != 0, f"{what}: exit 0 for a bad --train file:\n{text}")
    expect("Traceback" not in text, f"{what}: a traceback instead of an error message:\n{text}")
    expect(path in result.stderr and "error" in result.stderr,
           f"{what}: the error message does not name {path}:\n{text}")
    print(f"  {what}: refused ({result.stderr.strip().splitlines()[-1]}) ({seconds:.1f} s)",
          flush=True)


# ----------------------------------------------------------------------------------------------

def run_all(np, cv2, args, work):
    t0 = time.time()
    train_file, val_file = make_dataset(np, cv2, args.make_patches, work)
    data = ["--train", train_file, "--val", val_file]
    hardnet = data + COMMON + ["--recipe", "hardnet", "--descriptor-bn"]
    cpp = ["--check-tool", args.check_tool]
    out = {name: os.path.join(work, name) for name in ("a", "a2", "b", "r", "p", "l", "bad")}

    print("1. hardnet + descriptor BN, 2 epochs", flush=True)
    log = train("train", out["a"], hardnet + cpp + ["--onnx", onnx_path(out["a"])])
    check_epoch_lines(log, 2)
    expect(log == read(os.path.join(out["a"], "train.log")).decode(), "train.log != stdout")
    history = history_of(out["a"])
    check_history(history, 2)
    last = history[-1]
    # Sanity bounds only (broken metrics, a diverged or collapsed network): 16 steps cannot show
    # learning on this data, where even the untrained network has ~20% FPR95 and ~77% mAP
    # (measured: ~10% / ~75% after the 2 epochs).
    expect(last["val_fpr95"] < 0.35 and last["val_map"] > 0.55,
           f"epoch 2 validation: FPR95 {last['val_fpr95']:.3f}, mAP {last['val_map']:.3f}")
    check_script_checks(log)
    check_onnx(np, cv2, onnx_path(out["a"]), "hardnet")

    before = read(onnx_path(out["a"]))
    refused, _ = run([sys.executable, TRAIN_SCRIPT, "--out-dir", out["a"]] + hardnet
                     + ["--skip-cpp-check", "--onnx", onnx_path(out["a"])])
    expect(refused.returncode != 0 and "--overwrite" in refused.stderr
           and "Traceback" not in refused.stderr and read(onnx_path(out["a"])) == before,
           f"an existing --onnx was not refused cleanly (or was changed):\n{refused.stderr}")

    print("2. determinism", flush=True)
    train("same command again", out["a2"], hardnet + cpp + ["--onnx", onnx_path(out["a2"])])
    expect(read(onnx_path(out["a"])) == read(onnx_path(out["a2"])),
           "same seed: the ONNX files differ")
    train("--seed 2", out["b"], hardnet + ["--skip-cpp-check", "--seed", "2",
                                           "--onnx", onnx_path(out["b"])])
    expect(read(onnx_path(out["a"])) != read(onnx_path(out["b"])),
           "another seed gave the same ONNX file")

    print("3. resume", flush=True)
    resumable = hardnet + ["--skip-cpp-check", "--onnx", onnx_path(out["r"])]
    log = train("--stop-after 1", out["r"], resumable + ["--stop-after", "1"])
    expect("stopped after epoch 1/2" in log, f"no stop message:\n{log}")
    expect(not os.path.exists(onnx_path(out["r"])), "--stop-after 1 exported a model")
    check_history(history_of(out["r"]), 1)
    ckpt = os.path.join(out["r"], "checkpoint.pt")
    mismatch, _ = run([sys.executable, TRAIN_SCRIPT, "--out-dir", out["r"], "--resume", ckpt]
                      + resumable + ["--seed", "3"])
    expect(mismatch.returncode != 0 and "seed" in mismatch.stderr
           and "Traceback" not in mismatch.stderr,
           f"--resume with another --seed was not refused cleanly:\n{mismatch.stderr}")
    log = train("--resume", out["r"], resumable + ["--resume", ckpt])
    expect("resumed from" in log, f"no resume message:\n{log}")
    expect(re.search(r"epoch 2: loss", log) and not re.search(r"epoch 1: loss", log),
           f"the resumed run did not train exactly epoch 2:\n{log}")
    strip = [{k: v for k, v in h.items() if k != "seconds"} for h in history_of(out["r"])]
    expect(strip == [{k: v for k, v in h.items() if k != "seconds"} for h in history],
           "resumed history differs from the straight run's")
    expect(read(onnx_path(out["a"])) == read(onnx_path(out["r"])),
           "stop after epoch 1 + --resume: the ONNX differs from the straight 2-epoch run")

    print("4. plain recipe, 1 epoch", flush=True)
    plain = data + COMMON + ["--recipe", "plain"] + cpp + ["--onnx", onnx_path(out["p"])]
    plain[plain.index("--epochs") + 1] = "1"
    log = train("plain", out["p"], plain)
    check_epoch_lines(log, 1)
    check_history(history_of(out["p"]), 1)
    check_script_checks(log)
    check_onnx(np, cv2, onnx_path(out["p"]), "plain")

    print("4b. --arch l2net (issue 20), 1 epoch: batch norm folded, Conv / Relu graph", flush=True)
    l2net = data + COMMON + ["--recipe", "hardnet", "--arch", "l2net"] + cpp + [
        "--onnx", onnx_path(out["l"])]
    l2net[l2net.index("--epochs") + 1] = "1"
    log = train("l2net", out["l"], l2net)
    check_epoch_lines(log, 1)
    check_script_checks(log, cpp=False)
    import onnx
    proto = onnx.load(onnx_path(out["l"]))
    ops = [n.op_type for n in proto.graph.node]
    expect(ops == ["Conv", "Relu"] * 6 + ["Conv", "Flatten"], f"l2net graph {ops}")
    meta = {p.key: p.value for p in proto.metadata_props}
    expect(meta.get("arch") == "l2net", f"l2net metadata arch {meta.get('arch')}")
    keys = read(onnx_path(out["l"]) + ".yaml").decode()
    expect("Descriptor.type: \"onnx\"" in keys and "Descriptor.outputDims: 128" in keys,
           f"no / wrong Descriptor.* keys next to the l2net export:\n{keys}")
    refused, _ = run([sys.executable, TRAIN_SCRIPT, "--out-dir", out["l"] + "_bn"] + l2net
                     + ["--descriptor-bn", "--overwrite"])
    expect(refused.returncode != 0 and "--descriptor-bn" in refused.stderr,
           f"--arch l2net --descriptor-bn was not refused:\n{refused.stderr}")

    print("5. bad input", flush=True)
    bad = ["--out-dir", out["bad"], "--threads", "1", "--batch", "32", "--epochs", "1",
           "--pairs-per-epoch", "64", "--skip-cpp-check"]
    check_bad_input("missing file", os.path.join(work, "no_such.dfpatch"), bad)
    raw = read(train_file)
    for what, cut in (("truncated in the patches", raw[:5000]),
                      ("truncated in the source names", raw[:-3]),
                      ("not a .dfpatch", b"P5\n32 32\n255\n" + raw[64:2000])):
        path = os.path.join(work, what.replace(" ", "_").replace(".", "") + ".dfpatch")
        with open(path, "wb") as f:
            f.write(cut)
        check_bad_input(what, path, bad)
    print(f"PASS ({time.time() - t0:.1f} s)", flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--make-patches", required=True, help="dfslam_make_patches binary")
    p.add_argument("--check-tool", required=True, help="dfslam_check_tfeat binary")
    p.add_argument("--keep", help="work folder to keep (default: a temporary one)")
    args = p.parse_args()
    modules = {}
    for name in ("numpy", "cv2", "torch", "onnx"):
        try:
            modules[name] = importlib.import_module(name)
        except ImportError as e:
            print(f"SKIP: {sys.executable} cannot import {name} ({e}); the training dependencies "
                  "come with: bash scripts/install_deps.sh --training")
            return SKIP
    for tool in (args.make_patches, args.check_tool):
        if not os.access(tool, os.X_OK):
            print(f"FAIL: {tool} is not an executable (build it first)")
            return 1
    try:
        if args.keep:
            os.makedirs(args.keep, exist_ok=False)
            run_all(modules["numpy"], modules["cv2"], args, args.keep)
        else:
            with tempfile.TemporaryDirectory(prefix="dfslam_train_smoke_") as work:
                run_all(modules["numpy"], modules["cv2"], args, work)
    except Failure as e:
        print(f"FAIL: {e}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
