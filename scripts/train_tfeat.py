#!/usr/bin/python3
"""Trains TFeat on a .dfpatch dataset (dfslam_make_patches) and exports it for dfslam.

Recipes (docs/training.md):
  hardnet (default; DF-SLAM's "HardTFeat"): batches of matching pairs, one pair per 3D point;
      the distance matrix between anchors and positives; for each pair the hardest non-match
      d_n = min(closest other positive to the anchor, closest other anchor to the positive);
      loss = mean(max(0, margin + d(a, p) - d_n)), margin 1 (Mishchuk et al., 2017).
  plain: TFeat's own recipe as the comparison point: random triplets (anchor, positive,
      random negative from another point), loss = mean(max(0, margin + d(a, p) - d(a, n))),
      no mining.
Both: SGD (lr 0.01 decayed linearly to 0, momentum 0.9, weight decay 1e-4), unit-length
descriptors, independent random rotation / shift / scale of every patch, patch.h's input
normalisation. After each epoch: FPR95 and matching mAP on the held-out split, and a
checkpoint (--resume continues from it). At the end: ONNX export (opset 11, dynamic batch, no
normalisation in the graph) and checks that OpenCV DNN and the C++ executors reproduce torch.

Example (the shipped model, see models/README.md):
  nice -n 5 /usr/bin/python3 scripts/train_tfeat.py --train DATA/train.dfpatch \\
      --val DATA/val.dfpatch --out-dir runs/hardnet --onnx models/tfeat.onnx
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import tfeat_model as tm  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def parse_args(argv=None):
    p = argparse.ArgumentParser(
        description="Train TFeat (HardNet or plain triplet recipe) on .dfpatch patches and "
                    "export ONNX for dfslam.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    io = p.add_argument_group("data and outputs")
    io.add_argument("--train", help="training .dfpatch (dfslam_make_patches' train.dfpatch)")
    io.add_argument("--val", help="held-out .dfpatch for per-epoch FPR95 / mAP (optional)")
    io.add_argument("--extra-val", action="append", default=[], metavar="NAME=FILE",
                    help="another held-out .dfpatch evaluated (and logged as val_NAME_*) after "
                         "every epoch, e.g. views with a larger viewpoint change; repeatable")
    io.add_argument("--out-dir", required=True,
                    help="checkpoints (checkpoint.pt), history.json and the training log")
    io.add_argument("--onnx", help="where to export the trained model (e.g. models/tfeat.onnx); "
                    "an existing file is refused before training starts unless --overwrite")
    io.add_argument("--overwrite", action="store_true",
                    help="let --onnx replace an existing file")
    io.add_argument("--resume", help="checkpoint to continue from (e.g. OUT/checkpoint.pt)")
    io.add_argument("--init", help="start from the weights (and descriptor-BN statistics) of this "
                    "checkpoint with a fresh optimiser and schedule: a second training stage, e.g. "
                    "on a dataset with larger viewpoint changes")
    io.add_argument("--export-only", action="store_true",
                    help="no training: export and check the model of --resume")
    tr = p.add_argument_group("recipe")
    tr.add_argument("--recipe", choices=["hardnet", "plain"], default="hardnet")
    tr.add_argument("--arch", choices=list(tm.ARCHITECTURES), default="tfeat",
                    help="network: tfeat (the default; runs as Descriptor.type tfeat) or l2net "
                         "(an L2-Net / HardNet-family CNN sized for a CPU, tfeat_model.py "
                         "L2NetSmall; batch norm folded at export; runs as Descriptor.type onnx, "
                         "and the export writes its Descriptor.* keys next to the ONNX as "
                         "<onnx>.yaml)")
    tr.add_argument("--epochs", type=int, default=10)
    tr.add_argument("--pairs-per-epoch", type=int, default=0,
                    help="samples (pairs or triplets) per epoch; 0: one per training point")
    tr.add_argument("--batch", type=int, default=512,
                    help="pairs (hardnet) or triplets (plain) per batch")
    tr.add_argument("--lr", type=float, default=0.01)
    tr.add_argument("--lr-decay", choices=["linear", "none"], default="linear",
                    help="linear: lr * (1 - step / total_steps), as HardNet")
    tr.add_argument("--momentum", type=float, default=0.9)
    tr.add_argument("--weight-decay", type=float, default=1e-4)
    tr.add_argument("--margin", type=float, default=1.0)
    tr.add_argument("--aug-rotation", type=float, default=10.0,
                    help="random rotation of each patch, uniform in +-DEG")
    tr.add_argument("--aug-shift", type=float, default=2.0,
                    help="random shift (crop) of each patch, uniform in +-PX")
    tr.add_argument("--aug-scale", type=float, default=0.05,
                    help="random scale of each patch, uniform in 1 +- S")
    tr.add_argument("--no-augment", action="store_true")
    tr.add_argument("--descriptor-bn", action="store_true",
                    help="train with a BatchNorm1d(128, affine=False) before the L2 "
                         "normalisation, folded into the fully connected layer at export")
    run = p.add_argument_group("run")
    run.add_argument("--seed", type=int, default=1)
    run.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    run.add_argument("--device", default="cpu", help="cpu or cuda")
    run.add_argument("--val-points", type=int, default=4000,
                     help="validation points per evaluation (whole scenes, fixed subset)")
    run.add_argument("--log-every", type=int, default=20, help="steps between progress lines")
    run.add_argument("--check-tool", default="",
                     help="dfslam_check_tfeat binary for the C++ check (default: look in "
                          "build*/tools/)")
    run.add_argument("--skip-cpp-check", action="store_true",
                     help="do not run the C++ executor check (the OpenCV check still runs)")
    run.add_argument("--stop-after", type=int, default=0, metavar="EPOCH",
                     help="end this run after epoch EPOCH of --epochs (checkpoint written, no "
                          "export); continue later with --resume. 0: train all --epochs")
    args = p.parse_args(argv)
    if not args.export_only and not args.train:
        p.error("--train is required unless --export-only")
    if args.export_only and not args.resume:
        p.error("--export-only needs --resume CHECKPOINT")
    if args.onnx and os.path.exists(args.onnx) and not args.overwrite:
        p.error(f"--onnx {args.onnx} exists; pass --overwrite to replace it (checked now, "
                f"before any training)")
    if args.stop_after < 0:
        p.error("--stop-after: expected an epoch number >= 0")
    if args.init and args.resume:
        p.error("--init and --resume exclude each other (--resume continues a run; --init "
                "starts a new one from trained weights)")
    return args


def log(out_dir, text):
    line = time.strftime("%H:%M:%S ") + text
    print(line, flush=True)
    with open(os.path.join(out_dir, "train.log"), "a") as f:
        f.write(line + "\n")


def read_patch_file(option, path):
    """tm.read_patch_set, with a missing, unreadable or corrupt file reported as a clean error
    naming the option and the file (no traceback)."""
    try:
        return tm.read_patch_set(path)
    except OSError as e:
        raise SystemExit(f"train_tfeat.py: error: {option} {path}: cannot read: "
                         f"{e.strerror or e}")
    except ValueError as e:  # tfeat_model's messages start with the path
        raise SystemExit(f"train_tfeat.py: error: {option}: {e}")


def load_checkpoint(option, path, device):
    try:
        ckpt = torch.load(path, map_location=device)
    except OSError as e:
        raise SystemExit(f"train_tfeat.py: error: {option} {path}: cannot read: "
                         f"{e.strerror or e}")
    except Exception as e:  # torch raises RuntimeError / UnpicklingError on corrupt files
        raise SystemExit(f"train_tfeat.py: error: {option} {path}: not a train_tfeat.py "
                         f"checkpoint ({type(e).__name__}: {e})")
    missing = [k for k in ("model", "optimizer", "epoch", "step", "history", "args")
               if not isinstance(ckpt, dict) or k not in ckpt]
    if missing:
        raise SystemExit(f"train_tfeat.py: error: {option} {path}: not a train_tfeat.py "
                         f"checkpoint (missing {', '.join(missing)})")
    return ckpt


# ----------------------------------------------------------------------------------------------
# Sampling and augmentation

def sample_epoch(starts, counts, num_samples, batch, recipe, rng):
    """Index arrays (into the patch array) for one epoch.

    hardnet: (anchor, positive), one pair per point per batch: every batch comes from one
    random permutation of the points (more permutations when num_samples > points), so a
    batch never holds a point twice.
    plain: (anchor, positive, negative) with the negative from another random point.
    """
    num_points = len(starts)
    per_perm = (num_points // batch) * batch
    reps = int(math.ceil(num_samples / per_perm))
    points = np.concatenate([rng.permutation(num_points)[:per_perm]
                             for _ in range(reps)])[:num_samples]
    c = counts[points]
    i = (rng.random(len(points)) * c).astype(np.int64)
    j = (i + 1 + (rng.random(len(points)) * (c - 1)).astype(np.int64)) % c
    anchor, positive = starts[points] + i, starts[points] + j
    if recipe == "hardnet":
        return anchor, positive, None
    other = (points + 1 + rng.integers(0, num_points - 1, size=len(points))) % num_points
    negative = starts[other] + (rng.random(len(points)) * counts[other]).astype(np.int64)
    return anchor, positive, negative


def augment(x, args, generator):
    """Independent random rotation, scale and shift of each float patch (N, 1, 32, 32)."""
    if args.no_augment:
        return x
    n = x.shape[0]
    u = torch.rand(n, 4, generator=generator) * 2 - 1
    angle = u[:, 0] * math.radians(args.aug_rotation)
    scale = 1 + u[:, 1] * args.aug_scale
    # affine_grid works in [-1, 1] coordinates: a shift of s pixels is 2 s / 32.
    tx, ty = u[:, 2] * args.aug_shift * 2 / tm.PATCH_SIZE, u[:, 3] * args.aug_shift * 2 / tm.PATCH_SIZE
    cos, sin = torch.cos(angle) / scale, torch.sin(angle) / scale
    theta = torch.stack([torch.stack([cos, -sin, tx], 1), torch.stack([sin, cos, ty], 1)], 1)
    grid = F.affine_grid(theta.to(x.device), list(x.shape), align_corners=False)
    return F.grid_sample(x, grid, mode="bilinear", padding_mode="border", align_corners=False)


def batch_input(patches, indices, args, generator, device):
    x = torch.from_numpy(patches[indices]).to(torch.float32).unsqueeze(1)
    x = augment(x, args, generator)
    return tm.normalize_patches(x).to(device)


# ----------------------------------------------------------------------------------------------
# Losses

def distance_matrix(a, b):
    d2 = 2.0 - 2.0 * (a @ b.t())
    return torch.sqrt(d2.clamp(min=1e-8))


def hardnet_loss(a, p, margin):
    """HardNet's hardest-in-batch triplet margin loss on unit descriptors a, p (B, 128)."""
    d = distance_matrix(a, p)
    pos = torch.diagonal(d)
    eye = torch.eye(d.shape[0], device=d.device, dtype=torch.bool)
    # Exclude the pair itself, and near-duplicates (distance < 0.008, as HardNet does).
    masked = d.masked_fill(eye | (d < 0.008), 10.0)
    neg = torch.minimum(masked.min(dim=1).values, masked.min(dim=0).values)
    return F.relu(margin + pos - neg).mean(), pos.mean().item(), neg.mean().item()


def triplet_loss(a, p, n, margin):
    pos = torch.norm(a - p, dim=1)
    neg = torch.norm(a - n, dim=1)
    return F.relu(margin + pos - neg).mean(), pos.mean().item(), neg.mean().item()


# ----------------------------------------------------------------------------------------------
# Checkpoints

def save_checkpoint(path, model, optimizer, epoch, step, history, args):
    tmp = path + ".tmp"
    torch.save({"model": model.state_dict(), "optimizer": optimizer.state_dict(),
                "epoch": epoch, "step": step, "history": history, "args": vars(args)}, tmp)
    os.replace(tmp, path)


def check_resume_compatible(saved, args):
    for key in ("recipe", "batch", "epochs", "pairs_per_epoch", "seed", "lr", "lr_decay",
                "descriptor_bn", "arch"):
        if saved.get(key, "tfeat" if key == "arch" else None) != getattr(args, key):
            raise SystemExit(f"--resume: checkpoint has {key}={saved.get(key)!r}, the command "
                             f"line {getattr(args, key)!r}; use the same settings to resume")


# ----------------------------------------------------------------------------------------------
# Training

def train(args, model, optimizer, start_epoch, step, history, device):
    train_set = read_patch_file("--train", args.train)
    starts, counts = train_set.point_ranges()
    val_set = read_patch_file("--val", args.val) if args.val else None
    extra_sets = []
    for spec in args.extra_val:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            raise SystemExit(f"--extra-val: expected NAME=FILE, got {spec!r}")
        extra_sets.append((name, read_patch_file("--extra-val", path)))
    per_epoch = args.pairs_per_epoch or train_set.num_points
    steps_per_epoch = per_epoch // args.batch
    total_steps = steps_per_epoch * args.epochs
    log(args.out_dir, f"train: {train_set.num_patches} patches, {train_set.num_points} points, "
                      f"{len(set(train_set.source_id.tolist()))} sources; val: "
                      f"{val_set.num_patches if val_set else 0} patches; recipe {args.recipe}, "
                      f"{args.epochs} epochs x {steps_per_epoch} steps of {args.batch}")
    if steps_per_epoch < 1 or train_set.num_points < args.batch:
        raise SystemExit("fewer points or samples per epoch than one batch: lower --batch")
    for epoch in range(start_epoch, args.epochs):
        model.train()
        rng = np.random.default_rng([args.seed, epoch])
        gen = torch.Generator().manual_seed(args.seed * 100003 + epoch)
        anchor, positive, negative = sample_epoch(starts, counts, steps_per_epoch * args.batch,
                                                  args.batch, args.recipe, rng)
        t0, losses = time.time(), []
        for s in range(steps_per_epoch):
            lr = args.lr * (1 - step / total_steps) if args.lr_decay == "linear" else args.lr
            for group in optimizer.param_groups:
                group["lr"] = lr
            sl = slice(s * args.batch, (s + 1) * args.batch)
            parts = [anchor[sl], positive[sl]] + ([negative[sl]] if negative is not None else [])
            x = batch_input(train_set.patches, np.concatenate(parts), args, gen, device)
            desc = model.descriptors(x).reshape(len(parts), args.batch, -1)
            if args.recipe == "hardnet":
                loss, dp, dn = hardnet_loss(desc[0], desc[1], args.margin)
            else:
                loss, dp, dn = triplet_loss(desc[0], desc[1], desc[2], args.margin)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            step += 1
            losses.append(loss.item())
            if (s + 1) % args.log_every == 0 or s + 1 == steps_per_epoch:
                rate = (s + 1) / (time.time() - t0)
                eta = ((steps_per_epoch - s - 1) + steps_per_epoch * (args.epochs - epoch - 1)) / rate
                log(args.out_dir, f"epoch {epoch + 1}/{args.epochs} step {s + 1}/{steps_per_epoch} "
                                  f"loss {np.mean(losses[-args.log_every:]):.4f} d_pos {dp:.3f} "
                                  f"d_neg {dn:.3f} lr {lr:.5f} {rate * args.batch:.0f} samples/s "
                                  f"eta {eta / 60:.1f} min")
        entry = {"epoch": epoch + 1, "step": step, "loss": float(np.mean(losses)),
                 "seconds": time.time() - t0}
        if val_set is not None:
            metrics = tm.evaluate(model, val_set, np.random.default_rng(12345),
                                  max_points=args.val_points, device=device)
            entry.update({f"val_{k}": v for k, v in metrics.items()})
            log(args.out_dir, f"epoch {epoch + 1}: loss {entry['loss']:.4f}, val FPR95 "
                              f"{metrics['fpr95'] * 100:.2f}%, val mAP {metrics['map'] * 100:.2f}% "
                              f"({metrics['points']} points), {entry['seconds']:.0f} s")
        for name, extra in extra_sets:
            metrics = tm.evaluate(model, extra, np.random.default_rng(12345),
                                  max_points=args.val_points, device=device)
            entry.update({f"val_{name}_{k}": v for k, v in metrics.items()})
            log(args.out_dir, f"epoch {epoch + 1}: {name} FPR95 {metrics['fpr95'] * 100:.2f}%, "
                              f"mAP {metrics['map'] * 100:.2f}% ({metrics['points']} points)")
        history.append(entry)
        save_checkpoint(os.path.join(args.out_dir, "checkpoint.pt"), model, optimizer, epoch + 1,
                        step, history, args)
        with open(os.path.join(args.out_dir, "history.json"), "w") as f:
            json.dump(history, f, indent=1)
        if args.stop_after and epoch + 1 >= args.stop_after and epoch + 1 < args.epochs:
            ckpt_path = os.path.join(args.out_dir, "checkpoint.pt")
            log(args.out_dir, f"stopped after epoch {epoch + 1}/{args.epochs} (--stop-after); "
                              f"continue with --resume {ckpt_path}")
            break
    return history


# ----------------------------------------------------------------------------------------------
# Export and checks

def write_descriptor_settings(onnx_path):
    """The Descriptor.* keys dfslam's generic descriptor needs for an exported l2net."""
    with open(onnx_path + ".yaml", "w") as f:
        f.write("# Descriptor keys of %s (train_tfeat.py --arch l2net): TFeat's patches and\n"
                "# input normalisation, 128-D output normalised by dfslam (docs/settings.md).\n"
                "Descriptor.type: \"onnx\"\nDescriptor.model: \"%s\"\n"
                "Descriptor.patchSize: 32\nDescriptor.patchSupport: 32\nDescriptor.rotate: 1\n"
                "Descriptor.normalization: \"patch\"\nDescriptor.outputDims: 128\n"
                "Descriptor.l2Normalize: 1\n" % (os.path.basename(onnx_path),
                                                   os.path.basename(onnx_path)))


def export_onnx(model, path, metadata, arch="tfeat"):
    import onnx
    model = model.cpu().eval()
    dummy = torch.zeros(1, 1, tm.PATCH_SIZE, tm.PATCH_SIZE)
    tmp = path + ".tmp.onnx"
    torch.onnx.export(model, dummy, tmp, opset_version=11, input_names=["patches"],
                      output_names=["descriptors"], do_constant_folding=True,
                      dynamic_axes={"patches": {0: "batch"}, "descriptors": {0: "batch"}})
    proto = onnx.load(tmp)
    onnx.checker.check_model(proto)
    proto.doc_string = (("TFeat" if arch == "tfeat" else arch) +
                        " for dfslam: input N x 1 x 32 x 32 normalised patches "
                        "((p - mean) / (std + 1), include/dfslam/feature/patch.h), output N x 128 "
                        "raw descriptors (L2-normalise them). See models/README.md.")
    for key, value in metadata.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, str(value)
    onnx.save(proto, tmp)
    os.replace(tmp, path)


def check_patches(args):
    """uint8 patches for the checks: held-out patches if there are any, else random texture."""
    path = args.val or args.train
    if path and os.path.exists(path):
        data = tm.read_patch_set(path)
        idx = np.random.default_rng(7).choice(data.num_patches, min(512, data.num_patches),
                                              replace=False)
        return data.patches[np.sort(idx)]
    rng = np.random.default_rng(7)
    return rng.integers(0, 256, size=(256, 32, 32), dtype=np.uint8)


def check_opencv(model, onnx_path, patches):
    import cv2
    x = tm.normalize_patches(torch.from_numpy(patches))
    with torch.no_grad():
        ref = model.cpu().eval()(x).numpy()
    net = cv2.dnn.readNetFromONNX(onnx_path)
    net.setInput(x.numpy())
    out = net.forward()
    diff = float(np.abs(out - ref).max())
    return diff


def find_check_tool(args):
    if args.check_tool:
        return args.check_tool
    for d in sorted(os.listdir(REPO)):
        candidate = os.path.join(REPO, d, "tools", "dfslam_check_tfeat")
        if d.startswith("build") and os.access(candidate, os.X_OK):
            return candidate
    return shutil.which("dfslam_check_tfeat") or ""


def check_cpp(model, onnx_path, patches, tool):
    """Runs dfslam_check_tfeat (C++ normalisation + both executors) on the same patches."""
    with tempfile.TemporaryDirectory() as tmp:
        patch_file = os.path.join(tmp, "check.dfpatch")
        tm.write_patch_set(patch_file, patches, np.arange(len(patches)))
        out_prefix = os.path.join(tmp, "out")
        result = subprocess.run([tool, "--model", onnx_path, "--patches", patch_file,
                                 "--out", out_prefix], capture_output=True, text=True)
        if result.returncode != 0:
            raise SystemExit(f"C++ check failed ({tool}):\n{result.stdout}{result.stderr}")
        x = tm.normalize_patches(torch.from_numpy(patches))
        with torch.no_grad():
            ref = model.cpu().eval().descriptors(x).numpy()
        diffs = {}
        for name in ("opencv", "native"):
            out = np.fromfile(f"{out_prefix}.{name}.f32", dtype="<f4").reshape(-1, 128)
            diffs[name] = float(np.abs(out - ref).max())
        return diffs, result.stdout.strip()


def export_and_check(args, model, history):
    if not args.onnx:
        return
    os.makedirs(os.path.dirname(os.path.abspath(args.onnx)), exist_ok=True)
    last = history[-1] if history else {}
    metadata = {"arch": args.arch, "recipe": args.recipe, "seed": args.seed, "epochs": args.epochs,
                "descriptor_bn_folded": args.descriptor_bn,
                "batch": args.batch, "lr": args.lr, "margin": args.margin,
                "normalisation": "(p - mean) / (std_population + 1.0)",
                "val_fpr95": last.get("val_fpr95", ""), "val_map": last.get("val_map", "")}
    trained = model.cpu().eval()
    model = trained.folded()  # batch norms merged into the layer before them
    patches = check_patches(args)
    x = tm.normalize_patches(torch.from_numpy(patches))
    with torch.no_grad():
        fold_diff = float((trained(x) - model(x)).abs().max())
    log(args.out_dir, f"check: folded vs trained network: max abs diff {fold_diff:.2e}")
    if not fold_diff < 1e-4:
        raise SystemExit(f"folding the descriptor BN changed the outputs by {fold_diff}")
    export_onnx(model, args.onnx, metadata, args.arch)
    log(args.out_dir, f"exported {args.onnx} ({os.path.getsize(args.onnx)} bytes)")
    if args.arch != "tfeat":
        write_descriptor_settings(args.onnx)
        log(args.out_dir, f"wrote {args.onnx}.yaml (its Descriptor.* keys)")
    diff = check_opencv(model, args.onnx, patches)
    log(args.out_dir, f"check: OpenCV DNN vs torch, {len(patches)} patches: max abs diff "
                      f"{diff:.2e} (raw outputs)")
    if not diff < 1e-4:
        raise SystemExit(f"OpenCV DNN disagrees with torch: max abs diff {diff} >= 1e-4")
    if args.skip_cpp_check:
        log(args.out_dir, "check: C++ executors skipped (--skip-cpp-check)")
        return
    if args.arch != "tfeat":
        log(args.out_dir, "check: dfslam_check_tfeat checks TFeat's architecture only; the "
                          "generic descriptor runs this model on OpenCV DNN, checked above")
        return
    tool = find_check_tool(args)
    if not tool:
        log(args.out_dir, "check: C++ executors NOT checked: dfslam_check_tfeat not found "
                          "(build it: ninja -C build dfslam_check_tfeat, or pass --check-tool)")
        return
    diffs, text = check_cpp(model, args.onnx, patches, tool)
    log(args.out_dir, f"check: {text}")
    log(args.out_dir, "check: C++ (C++ normalisation) vs torch, unit descriptors: max abs diff "
                      + ", ".join(f"{k} {v:.2e}" for k, v in diffs.items()))
    bad = {k: v for k, v in diffs.items() if not v < 1e-4}
    if bad:
        raise SystemExit(f"C++ executors disagree with torch: {bad}")


def main(argv=None):
    args = parse_args(argv)
    os.makedirs(args.out_dir, exist_ok=True)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    torch.use_deterministic_algorithms(True, warn_only=True)
    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit("--device cuda: CUDA is not available in this torch build")
    ckpt = load_checkpoint("--resume", args.resume, device) if args.resume else None
    if args.export_only:
        # The network (with or without descriptor BN) is the checkpoint's, not the command line's.
        saved_bn = bool(ckpt["args"].get("descriptor_bn"))
        if saved_bn != bool(args.descriptor_bn):
            log(args.out_dir, f"--export-only: {args.resume} was trained with descriptor_bn="
                              f"{saved_bn}; exporting that network")
        args.descriptor_bn = saved_bn
        args.arch = ckpt["args"].get("arch", "tfeat")
    if args.arch != "tfeat" and args.descriptor_bn:
        raise SystemExit("--descriptor-bn applies to --arch tfeat only (l2net has its own BN)")
    model = tm.build_network(args.arch, descriptor_bn=args.descriptor_bn).to(device)
    optimizer = torch.optim.SGD(model.parameters(), lr=args.lr, momentum=args.momentum,
                                weight_decay=args.weight_decay)
    start_epoch, step, history = 0, 0, []
    if args.init:
        init = load_checkpoint("--init", args.init, device)
        if bool(init["args"].get("descriptor_bn")) != bool(args.descriptor_bn):
            raise SystemExit(f"--init: {args.init} has descriptor_bn="
                             f"{init['args'].get('descriptor_bn')}, the command line "
                             f"{args.descriptor_bn}; use the same network")
        model.load_state_dict(init["model"])
        log(args.out_dir, f"initialised from {args.init} (its epoch {init['epoch']}, step "
                          f"{init['step']}); fresh optimiser and schedule")
    if ckpt is not None:
        if not args.export_only:
            check_resume_compatible(ckpt["args"], args)
        model.load_state_dict(ckpt["model"])
        optimizer.load_state_dict(ckpt["optimizer"])
        start_epoch, step, history = ckpt["epoch"], ckpt["step"], ckpt["history"]
        log(args.out_dir, f"resumed from {args.resume} after epoch {start_epoch}")
    log(args.out_dir, "command: " + " ".join(sys.argv))
    t0 = time.time()
    if not args.export_only:
        history = train(args, model, optimizer, start_epoch, step, history, device)
        log(args.out_dir, f"training time this run: {(time.time() - t0) / 60:.1f} min")
        if history and history[-1]["epoch"] < args.epochs:
            return  # --stop-after: the model is exported when the run is complete
    export_and_check(args, model, history)


if __name__ == "__main__":
    main()
