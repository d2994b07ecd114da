#!/usr/bin/env python3
"""Runs one job of the benchmark suite: suite_job.py JOBS.jsonl ID [BUILD_DIR]

Called by GNU parallel (scripts/benchmark/suite.py), on this host or on another one that shares
the checkout path. A render job renders a sequence; a run job runs the example binary, evaluates
the trajectory with dfslam_eval and writes OUT/job.json (status and the numbers the report uses).
Everything it writes is below the job's own folder, so jobs never share a file. Prints one
summary line ("JOB <id> <key>: ...") on stdout and exits 0 unless the job file itself is unusable
(a failed run is a result: status run_failed, eval_failed, no_map).
"""
import json
import os
import socket
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def load_job(jobs_file, job_id):
    with open(jobs_file) as f:
        for line in f:
            job = json.loads(line)
            if job["id"] == job_id:
                return job
    raise SystemExit("suite_job.py: no job %d in %s" % (job_id, jobs_file))


def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def write_json_atomically(path, value):
    tmp = path + ".tmp.%d" % os.getpid()
    with open(tmp, "w") as f:
        json.dump(value, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)


def render(job, build):
    seq_dir = job["out"]
    if os.path.isfile(os.path.join(seq_dir, "settings.yaml")):
        return "reused %s" % seq_dir
    cmd = [os.path.join(build, "tools/dfslam_synth"), "--sequence", job["sequence"], "--out",
           seq_dir, "--overwrite", "--quiet"]
    if job["frames"]:
        cmd += ["--frames", str(job["frames"])]
    subprocess.run(cmd, check=True)
    return "rendered into %s" % seq_dir


def count_poses(path):
    try:
        with open(path) as f:
            return sum(1 for l in f if l.strip() and not l.startswith("#"))
    except OSError:
        return 0


def run(job, build):
    out = job["out"]
    os.makedirs(out, exist_ok=True)
    for name in os.listdir(out):  # a rerun replaces every output of the previous one
        os.remove(os.path.join(out, name))
    traj = os.path.join(out, "trajectory.txt")
    summary_path = os.path.join(out, "summary.json")
    ids = os.path.join(out, "map_ids.txt")
    d = job["descriptor"]
    cmd = [os.path.join(build, "Examples", job["example"]),
           os.path.join(ROOT, "Vocabulary", d + ".dfvoc"), job["settings"]] + job["dataset_args"]
    cmd += ["--descriptor", d, "--output", traj, "--format", "tum", "--summary", summary_path,
            "--map-ids", ids, "--progress", "0"]
    if d == "tfeat":
        cmd += ["--model", os.path.join(ROOT, "models/tfeat.onnx")]
    if job["mode"] == "det":
        cmd.append("--deterministic")
    if job["realtime"] != "off":
        cmd.append("--realtime=" + job["realtime"])
    if job["max_frames"]:
        cmd += ["--max-frames", str(job["max_frames"])]
    result = {"id": job["id"], "key": job["key"], "host": socket.gethostname()}
    start = time.time()
    with open(os.path.join(out, "run.log"), "w") as log:
        log.write(" ".join(cmd) + "\n")
        log.flush()
        rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=out).returncode
    result["run_seconds"] = time.time() - start
    summary = load_json(summary_path)
    result["summary"] = summary
    if rc != 0 or summary is None:
        result["status"] = "run_failed"
        result["message"] = "exit status %d, see %s" % (rc, os.path.join(out, "run.log"))
        return result
    if summary["init_frame"] < 0 or count_poses(traj) < 3:
        result["status"] = "no_map"  # e.g. monocular on the static EuRoC slice: a valid result
        return result
    eval_json = os.path.join(out, "eval.json")
    ecmd = [os.path.join(build, "tools/dfslam_eval"), "--gt", job["gt"], "--est", traj,
            "--label", d, "--map-ids", ids, "--align", job["align"], "--json", "--json-out", eval_json]
    if job["extrinsic"]:
        ecmd += ["--gt-extrinsic-file", job["extrinsic"]]
    with open(os.path.join(out, "eval.log"), "w") as log:
        rc = subprocess.run(ecmd, stdout=subprocess.DEVNULL, stderr=log).returncode
    evaluation = load_json(eval_json)
    if rc != 0 or evaluation is None:
        result["status"] = "eval_failed"
        result["message"] = "see %s" % os.path.join(out, "eval.log")
        return result
    r = evaluation["results"][0]
    result["status"] = "ok"
    result["ate_rmse"] = r["ate"]["rmse"]
    result["ate_matched"] = r["ate"]["matched"]
    result["scale"] = r["alignment"]["scale"]
    seg = r.get("segments")
    result["ate_per_map_rmse"] = seg["ate"]["rmse"] if seg and seg.get("ate") else None
    drift = r.get("scale_drift")
    valid = bool(drift and drift.get("valid"))
    result["scale_drift_ratio"] = drift.get("ratio") if valid else None
    # Sim3 only: (last third's scale / first third's - 1) in % per 100 m of path (dfslam_eval).
    result["scale_drift_pct_per_100m"] = drift.get("percent_per_100m") if valid else None
    return result


def summary_line(job, result):
    s = result.get("summary") or {}
    text = "JOB %d %s: %s" % (job["id"], job["key"], result["status"])
    if "ate_rmse" in result:
        text += ", ATE %.4f m" % result["ate_rmse"]
    if s:
        text += ", %d/%d poses, init %d, maps %d, median %.1f ms" % (
            s["trajectory_poses"], s.get("frames_in_sequence", s["frames"]), s["init_frame"],
            s["maps"], s["tracking_ms"]["median"])
        if s.get("realtime", "off") != "off":
            text += ", late %d, dropped %d" % (s["frames_late"], s["frames_dropped"])
    text += ", %.1f s on %s" % (result.get("run_seconds", 0.0), result["host"])
    if result.get("message"):
        text += " (%s)" % result["message"]
    return text


def main():
    if len(sys.argv) not in (3, 4) or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(sys.argv) == 2 else 2
    job = load_job(sys.argv[1], int(sys.argv[2]))
    build = sys.argv[3] if len(sys.argv) == 4 else os.path.join(ROOT, "build")
    if job["kind"] == "render":
        start = time.time()
        what = render(job, build)
        print("JOB %d %s: ok, %s, %.1f s on %s" % (job["id"], job["key"], what, time.time() - start,
                                                   socket.gethostname()))
        return 0
    result = run(job, build)
    write_json_atomically(os.path.join(job["out"], "job.json"), result)
    print(summary_line(job, result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
