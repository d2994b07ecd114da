#!/usr/bin/python3
"""CTest feature.onnx_descriptor_end_to_end (tests/CMakeLists.txt; issue 20's acceptance test).

A descriptor network of an architecture dfslam does not ship (3 strided 3x3 convolutions, ReLU,
40 x 40 input, 64-D output, fixed x/255 - 0.5 input normalisation; random weights from
scripts/make_random_onnx_descriptor.py) runs end to end by settings alone:
  1. dfslam_descriptor_distances --settings --write-settings derives its Matcher.onnx.*
     thresholds on warped frames of a short rendered sequence;
  2. dfslam_train_vocabulary --descriptor onnx --settings trains its vocabulary;
  3. rgbd_tum runs the rendered sequence with them; the run must track nearly every frame with
     a small ATE (dfslam_eval, SE3);
  4. mismatches are clear errors: a settings key that disagrees with the graph names the key,
     and a vocabulary of another model names both files.
Exits 77 (CTest SKIP) when numpy / onnx are missing for /usr/bin/python3.

  onnx_descriptor_end_to_end.py --bin-dir BUILD --source-dir SRC [--keep DIR]
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

try:
    import numpy  # noqa: F401
    import onnx  # noqa: F401
except ImportError as e:
    print("SKIP: the generic ONNX descriptor test needs numpy and onnx for /usr/bin/python3 "
          "(bash scripts/install_deps.sh --training): %s" % e)
    sys.exit(77)

FRAMES = 40
MIN_TRACKED = 0.9
MAX_ATE_M = 0.05


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def run(cmd, expect_ok=True, **kw):
    print("$ " + " ".join(cmd), flush=True)
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)
    if expect_ok and p.returncode != 0:
        print(p.stdout)
        fail("%s exited with %d" % (os.path.basename(cmd[0]), p.returncode))
    return p


def expect_error(cmd, needles):
    p = run(cmd, expect_ok=False)
    if p.returncode == 0:
        fail("%s succeeded, expected an error naming %s" % (os.path.basename(cmd[0]), needles))
    for n in needles:
        if n not in p.stdout:
            print(p.stdout)
            fail("the error does not name '%s'" % n)
    print("  refused as expected: " + p.stdout.strip().splitlines()[-1])


def settings_without_descriptor(path):
    """The rendered sequence's settings without the keys the model's snippet sets."""
    keep = []
    with open(path) as f:
        for line in f:
            if re.match(r"\s*(Descriptor\.|Matcher\.onnx\.|Vocabulary\.path)", line):
                continue
            keep.append(line)
    return "".join(keep)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--bin-dir", required=True)
    p.add_argument("--source-dir", required=True)
    p.add_argument("--keep", help="work in this folder and keep it")
    a = p.parse_args()
    tools = os.path.join(a.bin_dir, "tools")
    synth = os.path.join(tools, "dfslam_synth")
    distances = os.path.join(tools, "dfslam_descriptor_distances")
    train = os.path.join(tools, "dfslam_train_vocabulary")
    evaluate = os.path.join(tools, "dfslam_eval")
    rgbd = os.path.join(a.bin_dir, "Examples", "rgbd_tum")
    maker = os.path.join(a.source_dir, "scripts", "make_random_onnx_descriptor.py")
    work = a.keep or tempfile.mkdtemp(prefix="dfslam_onnx_e2e_")
    os.makedirs(work, exist_ok=True)
    try:
        seq = os.path.join(work, "seq")
        run([synth, "--sequence", "tum_handheld", "--out", seq, "--layout", "tum",
             "--frames", str(FRAMES), "--overwrite"])
        base = settings_without_descriptor(os.path.join(seq, "settings.yaml"))

        model = os.path.join(work, "small.onnx")
        keys = os.path.join(work, "small_keys.yaml")
        run([sys.executable, maker, "--out", model, "--settings", keys, "--seed", "1"])
        model_settings = os.path.join(work, "small.yaml")
        with open(model_settings, "w") as f:
            f.write(base + open(keys).read())

        # 1. Thresholds from warped frames (every 8th of the sequence).
        frames = os.path.join(work, "frames")
        os.makedirs(frames, exist_ok=True)
        rgb = sorted(os.listdir(os.path.join(seq, "rgb")))
        for name in rgb[::8]:
            shutil.copy(os.path.join(seq, "rgb", name), frames)
        thresholds = os.path.join(work, "thresholds.yaml")
        run([distances, "--images", frames, "--settings", model_settings, "--write-settings",
             thresholds, "--features", "500", "--pairs-per-image", "1", "--no-opencv-orb"])
        text = open(thresholds).read()
        print(text)
        values = dict(re.findall(r"^(Matcher\.onnx\.\w+): ([0-9.]+)$", text, re.M))
        if len(values) != 3:
            fail("the thresholds snippet lacks Matcher.onnx.strict / loose / ratio")
        strict, loose = float(values["Matcher.onnx.strict"]), float(values["Matcher.onnx.loose"])
        if not (0.0 < strict <= loose <= 2.0):
            fail("implausible thresholds strict %g loose %g" % (strict, loose))
        run_settings = os.path.join(work, "run.yaml")
        with open(run_settings, "w") as f:
            f.write(open(model_settings).read() + text)

        # 2. Its vocabulary.
        vocabulary = os.path.join(work, "small.dfvoc")
        out = run([train, "--descriptor", "onnx", "--settings", run_settings, "--tum", seq,
                   "--frame-step", "2", "--branching", "8", "--depth", "3", "--output",
                   vocabulary, "--overwrite", "--quiet"]).stdout
        print(out)
        if "hash 0x" not in out:
            fail("dfslam_train_vocabulary did not report the model hash")

        # 3. The example, by settings alone.
        trajectory = os.path.join(work, "trajectory.txt")
        summary = os.path.join(work, "summary.json")
        out = run([rgbd, vocabulary, run_settings, seq, "--deterministic", "--output", trajectory,
                   "--summary", summary, "--progress", "0"]).stdout
        print(out)
        if "onnx 64-D 40x40" not in out:
            fail("the run does not describe the onnx descriptor")
        s = json.load(open(summary))
        tracked = s["tracked_ratio"]
        ate_json = os.path.join(work, "ate.json")
        run([evaluate, "--gt", os.path.join(seq, "groundtruth.txt"), "--est", trajectory,
             "--align", "se3", "--json-out", ate_json])
        ate = json.load(open(ate_json))
        ate_rmse = ate["results"][0]["ate"]["rmse"] if ate.get("results") else None
        print("tracked %.3f of %d frames, ATE RMSE %s m" % (tracked, s["frames"], ate_rmse))
        if tracked < MIN_TRACKED:
            fail("tracked only %.3f of the frames (expected >= %.2f)" % (tracked, MIN_TRACKED))
        if ate_rmse is None or not ate_rmse < MAX_ATE_M:
            fail("ATE RMSE %s m (expected < %g m)" % (ate_rmse, MAX_ATE_M))

        # 4. Clear errors. A settings key that disagrees with the graph names the key.
        for key, wrong in (("Descriptor.patchSize", "32"), ("Descriptor.outputDims", "32")):
            bad = os.path.join(work, "bad_%s.yaml" % key.split(".")[1])
            with open(bad, "w") as f:
                f.write(re.sub(r"^%s: .*$" % re.escape(key), "%s: %s" % (key, wrong),
                               open(run_settings).read(), flags=re.M))
            expect_error([rgbd, vocabulary, bad, seq, "--max-frames", "2", "--output",
                          os.path.join(work, "bad.txt")], [key, model])
        # A vocabulary of another model (other weights, same shape) names both files.
        other = os.path.join(work, "other.onnx")
        run([sys.executable, maker, "--out", other, "--seed", "2"])
        other_settings = os.path.join(work, "other.yaml")
        with open(other_settings, "w") as f:
            f.write(open(run_settings).read().replace(model, other))
        expect_error([rgbd, vocabulary, other_settings, seq, "--max-frames", "2", "--output",
                      os.path.join(work, "other.txt")], [vocabulary, other])
        print("PASS")
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
