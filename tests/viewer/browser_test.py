#!/usr/bin/python3
"""Browser test of the live viewer and the offline report (docs/viewer.md, "Tests").

Renders a short sequence, runs rgbd_tum with --viewer (the frames played forwards, backwards
and forwards again) while headless Chromium (driven through
chromium-driver / Selenium) shows the live page, then writes a report with dfslam_report and
opens it from disk. Reads back what each page drew from its test hook (#dfslam-drawn) and
compares it with the map: points, keyframes and poses must equal the run's summary and the
trajectory file. Also fetches paths outside the viewer's assets (refused) and takes screenshots.

Exit status 0 pass, 1 fail, 77 skipped (Chromium / chromium-driver / Selenium missing, only
when CI is not set: in CI a missing browser is a failure).
"""
import argparse
import http.client
import json
import os
import re
import subprocess
import sys
import tempfile
import time

CHROMIUM = "/usr/bin/chromium"
DRIVER = "/usr/bin/chromedriver"


def fail(message):
    print("browser_test: FAIL: " + message, flush=True)
    sys.exit(1)


def browser_or_skip():
    missing = [p for p in (CHROMIUM, DRIVER) if not os.path.exists(p)]
    try:
        from selenium import webdriver  # noqa: F401
    except ImportError:
        missing.append("python3-selenium")
    if missing:
        message = "missing " + ", ".join(missing) + " (scripts/install_deps.sh installs them)"
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            fail(message + "; CI must run this test")
        print("browser_test: SKIP: " + message)
        sys.exit(77)


def start_browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for a in ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--window-size=1280,800", "--user-data-dir=" + tempfile.mkdtemp(prefix="dfslam_chrome_")]:
        options.add_argument(a)
    return webdriver.Chrome(service=Service(DRIVER), options=options)


def drawn(driver):
    """The page's test hook as a dict of ints, e.g. {'points': 812, 'keyframes': 6, ...}."""
    text = driver.execute_script(
        "var e = document.getElementById('dfslam-drawn'); return e ? e.textContent : '';")
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", text or "")}


def wait_for(driver, predicate, seconds, what):
    end = time.time() + seconds
    while time.time() < end:
        d = drawn(driver)
        if predicate(d):
            return d
        time.sleep(0.1)
    fail("timed out waiting for %s; the page shows %s" % (what, drawn(driver)))


def run(cmd, **kw):
    print("+ " + " ".join(cmd), flush=True)
    return subprocess.run(cmd, check=True, **kw)


def count_poses(path):
    with open(path) as f:
        return sum(1 for line in f if line.strip() and not line.startswith("#"))


def ping_pong(sequence, frames, out):
    """`frames` frames of the sequence played forwards, backwards, forwards... with increasing
    timestamps (1/30 s apart): out/ping_pong.txt (associations) and, when the sequence has one,
    out/ping_pong_gt.txt (its ground truth at the new timestamps). A long run without rendering
    more frames. Returns the two paths."""
    with open(os.path.join(sequence, "associations.txt")) as f:
        rows = [line.split() for line in f if line.strip() and not line.startswith("#")]
    gt = {}
    if os.path.exists(os.path.join(sequence, "groundtruth.txt")):
        with open(os.path.join(sequence, "groundtruth.txt")) as f:
            gt = {l.split()[0]: l.split()[1:] for l in f if l.strip() and not l.startswith("#")}
    order = rows + rows[-2:0:-1]
    paths = (os.path.join(out, "ping_pong.txt"), os.path.join(out, "ping_pong_gt.txt"))
    with open(paths[0], "w") as a, open(paths[1], "w") as g:
        for i in range(frames):
            r = order[i % len(order)]
            t = "%.6f" % (i / 30.0)
            a.write("%s %s %s %s\n" % (t, r[1], t, r[3]))
            if r[0] in gt:
                g.write("%s %s\n" % (t, " ".join(gt[r[0]])))
    return paths


def refused_paths(port):
    """Every request outside the asset table must be refused (404 / 400), never a file."""
    for target in ["/../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/etc/passwd",
                   "/three.js", "/examples/js/controls/OrbitControls.js", "/CMakeLists.txt",
                   "/usr/share/javascript/three/three.min.js"]:
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
        c.request("GET", target)
        r = c.getresponse()
        body = r.read()
        if r.status not in (400, 404) or b"root:" in body:
            fail("GET %s returned %d (expected 404)" % (target, r.status))
        c.close()
    print("browser_test: 7 paths outside the assets refused")


def live(args, seq, out, driver):
    # 3 x the rendered frames (forwards, backwards, forwards): the run lasts long enough for the
    # page to load and draw live snapshots even on a loaded machine.
    associations, _ = ping_pong(seq, 3 * args.frames, out)
    cmd = [args.rgbd_tum, args.vocabulary, seq + "/settings.yaml", seq, associations,
           "--viewer=0", "--viewer-wait", "60", "--progress", "0",
           "--output", out + "/trajectory.txt", "--summary", out + "/summary.json",
           "--save-map", out + "/map.dfmap", "--overwrite"]
    print("+ " + " ".join(cmd), flush=True)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    try:
        url = None
        for line in proc.stdout:
            m = re.match(r"viewer: (http://\S+)", line)
            if m:
                url = m.group(1)
                break
        if url is None:
            fail("rgbd_tum printed no viewer URL")
        port = int(url.rsplit(":", 1)[1].strip("/"))
        driver.get(url)
        during = wait_for(driver, lambda d: "frame" in d, 120, "a first live snapshot")
        if during.get("final", 1) == 0:
            driver.save_screenshot(out + "/live.png")
            for k in ("points", "keyframes"):
                if during[k] != during["map_" + k]:
                    fail("live: drew %d %s, the snapshot's map has %d" % (during[k], k, during["map_" + k]))
            if during["keypoints"] <= 0:
                fail("live: no keypoints drawn on the image")
            print("browser_test: during the run (frame %d): %s" % (during["frame"], during))
        else:
            fail("the run ended before the page showed a live snapshot (machine too slow?)")
        for line in proc.stdout:
            if "serving the final map" in line:
                break
        final = wait_for(driver, lambda d: d.get("final") == 1, 30, "the final snapshot")
        driver.save_screenshot(out + "/live_final.png")
        refused_paths(port)
    finally:
        proc.terminate()
        proc.wait(30)
    with open(out + "/summary.json") as f:
        summary = json.load(f)
    expected = {"points": summary["map_points"], "keyframes": summary["keyframes"],
                "poses": count_poses(out + "/trajectory.txt")}
    for k, v in expected.items():
        if final[k] != v:
            fail("live (final): drew %d %s, the map / trajectory has %d" % (final[k], k, v))
    print("browser_test: live final drawn %s == map %s" % (final, expected))
    return expected


def report(args, seq, out, driver, expected):
    html, ply = out + "/report.html", out + "/map.ply"
    run([args.report, "--map", out + "/map.dfmap", "--est", out + "/trajectory.txt",
         "--gt", out + "/ping_pong_gt.txt", "--out", html, "--ply", ply])
    driver.get("file://" + os.path.abspath(html))
    d = wait_for(driver, lambda d: d.get("ready") == 1, 60, "the report to draw")
    driver.save_screenshot(out + "/report.png")
    for k, v in expected.items():
        if d[k] != v:
            fail("report: drew %d %s, the map / trajectory has %d" % (d[k], k, v))
    with open(ply) as f:
        header = f.read(600)
    vertices = int(re.search(r"element vertex (\d+)", header).group(1))
    if vertices != expected["points"] + expected["keyframes"]:
        fail("PLY has %d vertices, expected %d" % (vertices, expected["points"] + expected["keyframes"]))
    print("browser_test: report drawn %s == map; PLY %d vertices" % (d, vertices))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--synth", required=True, help="dfslam_synth binary")
    p.add_argument("--rgbd-tum", required=True, help="rgbd_tum binary")
    p.add_argument("--report", required=True, help="dfslam_report binary")
    p.add_argument("--vocabulary", required=True, help="Vocabulary/orb.dfvoc")
    p.add_argument("--frames", type=int, default=30, help="frames to render (played 3 times)")
    p.add_argument("--out", default="", help="keep outputs (screenshots) here; default: a temp dir")
    args = p.parse_args()
    browser_or_skip()
    out = os.path.abspath(args.out or tempfile.mkdtemp(prefix="dfslam_browser_"))
    os.makedirs(out, exist_ok=True)
    seq = out + "/seq"
    if not os.path.exists(seq + "/associations.txt"):
        run([args.synth, "--sequence", "tum_handheld", "--out", seq, "--layout", "tum",
             "--frames", str(args.frames), "--overwrite"], stdout=subprocess.DEVNULL)
    driver = start_browser()
    try:
        expected = live(args, seq, out, driver)
        report(args, seq, out, driver, expected)
    finally:
        driver.quit()
    print("browser_test: PASS (screenshots in %s)" % out)


if __name__ == "__main__":
    main()
