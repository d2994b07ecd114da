#!/usr/bin/python3
"""Cost of the live viewer to tracking, and its memory over a long run (docs/viewer.md).

  scripts/benchmark_viewer.py --build build --sequence SEQ [--runs 5] [--frames N]
  scripts/benchmark_viewer.py --build build --sequence SEQ --memory 2000

Overhead: runs rgbd_tum on a TUM-layout RGB-D sequence (e.g. one rendered by dfslam_synth)
alternately without the viewer and with --viewer and a headless Chromium page connected
(A B A B ...), and prints each run's median tracking time per frame (the --summary JSON's
tracking_ms.median) and the medians over the runs. Memory: one run of N frames with the viewer
and a connected page over the sequence played forwards and backwards (an association file that
repeats its frames with increasing timestamps), sampling the resident memory (VmRSS) every
0.5 s; prints it at each tenth of the run.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "viewer"))
import browser_test  # noqa: E402  (the same Chromium set-up as the browser test)


def rgbd_command(args, associations, out, viewer):
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    cmd = [os.path.join(args.build, "Examples", "rgbd_tum"), os.path.join(root, "Vocabulary", "orb.dfvoc"),
           os.path.join(args.sequence, "settings.yaml"), args.sequence, associations,
           "--progress", "0", "--output", out + ".txt", "--summary", out + ".json"]
    if args.frames:
        cmd += ["--max-frames", str(args.frames)]
    if viewer:
        cmd += ["--viewer=0"]
    return cmd


def run_once(args, associations, out, driver, rss=None):
    cmd = rgbd_command(args, associations, out, driver is not None)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    connected = False
    samples = []
    if driver is not None:
        for line in proc.stdout:
            m = re.match(r"viewer: (http://\S+)", line)
            if m:
                driver.get(m.group(1))
                connected = True
                break
    start = time.time()
    while proc.poll() is None:
        if rss is not None:
            try:
                with open("/proc/%d/status" % proc.pid) as f:
                    kb = int(re.search(r"VmRSS:\s+(\d+)", f.read()).group(1))
                samples.append((time.time() - start, kb / 1024.0))
            except (OSError, AttributeError):
                pass
        time.sleep(0.5 if rss is not None else 0.05)
    proc.stdout.read()
    if proc.returncode != 0:
        sys.exit("benchmark_viewer: %s failed (%d)" % (" ".join(cmd), proc.returncode))
    with open(out + ".json") as f:
        summary = json.load(f)
    drawn = browser_test.drawn(driver) if driver is not None else {}
    return summary, connected, drawn, samples


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build", default="build")
    p.add_argument("--sequence", required=True, help="TUM-layout RGB-D sequence folder")
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--frames", type=int, default=0, help="--max-frames of each run (0: all)")
    p.add_argument("--memory", type=int, default=0, help="frames of the memory run instead")
    args = p.parse_args()
    browser_test.browser_or_skip()
    tmp = tempfile.mkdtemp(prefix="dfslam_viewer_bench_")
    driver = browser_test.start_browser()
    try:
        if args.memory:
            associations, _ = browser_test.ping_pong(args.sequence, args.memory, tmp)
            args.frames = 0
            s, connected, drawn, samples = run_once(args, associations, tmp + "/mem", driver, rss=True)
            print("memory run: %d frames, page connected %s, last drawn %s" % (s["frames"], connected, drawn))
            for k in range(1, 11):
                t_end = samples[-1][0] * k / 10
                near = min(samples, key=lambda x: abs(x[0] - t_end))
                print("  %3d%%  t=%6.1f s  VmRSS %7.1f MiB" % (10 * k, near[0], near[1]))
            return
        associations = os.path.join(args.sequence, "associations.txt")
        plain, viewer = [], []
        for i in range(args.runs):
            a, _, _, _ = run_once(args, associations, "%s/a%d" % (tmp, i), None)
            b, connected, drawn, _ = run_once(args, associations, "%s/b%d" % (tmp, i), driver)
            plain.append(a["tracking_ms"]["median"])
            viewer.append(b["tracking_ms"]["median"])
            print("run %d: without %.2f ms, with viewer %.2f ms (page connected %s, drew frame %s)"
                  % (i + 1, plain[-1], viewer[-1], connected, drawn.get("frame")), flush=True)
        mp, mv = statistics.median(plain), statistics.median(viewer)
        print("median of %d runs: without %.2f ms, with viewer + page %.2f ms: %+.1f%%"
              % (args.runs, mp, mv, 100 * (mv / mp - 1)))
    finally:
        driver.quit()


if __name__ == "__main__":
    main()
