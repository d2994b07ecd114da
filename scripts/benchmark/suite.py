#!/usr/bin/env python3
"""The driver of scripts/benchmark_suite.sh (see its --help and docs/benchmarks.md): lists the
jobs, runs them with GNU parallel (one host or several), shows the progress and merges the
results into the report."""
import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import suite_jobs  # noqa: E402
import suite_report  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
JOB_SCRIPT = os.path.join(ROOT, "scripts/benchmark/suite_job.py")


class UsageError(Exception):
    pass


def csv_list(text, allowed=None, what="value"):
    items = [t for t in text.split(",") if t]
    if allowed is not None:
        for t in items:
            if t not in allowed:
                raise UsageError("unknown %s '%s' (expected one of %s)" % (what, t, ", ".join(allowed)))
    return items


def positive_int(text, option, minimum=1):
    try:
        v = int(text)
    except ValueError:
        raise UsageError("%s needs an integer, got '%s'" % (option, text))
    if v < minimum:
        raise UsageError("%s needs an integer >= %d, got %d" % (option, minimum, v))
    return v


def parse_args(argv, usage):
    p = argparse.ArgumentParser(add_help=False)
    p.error = lambda message: (_ for _ in ()).throw(UsageError(message))
    for flag in ("--sequences", "--frames", "--descriptors", "--sensors", "--real", "--runs",
                 "--realtime", "--sweep-features", "--sweep-runs", "--jobs", "--sshloginfile",
                 "--out", "--work", "--render-dir", "--build-dir", "--job-order"):
        p.add_argument(flag)
    p.add_argument("--merge-only")
    for flag in ("--no-real", "--real-only", "--sweep-only", "--no-deterministic", "--no-times",
                 "--resume",
                 "--quiet", "-h", "--help"):
        p.add_argument(flag, action="store_true")
    a, rest = p.parse_known_args(argv)
    if rest:
        raise UsageError("unknown option or argument '%s'" % rest[0])
    if a.help or a.h:
        print(usage)
        sys.exit(0)
    a.frames = positive_int(a.frames, "--frames", 10) if a.frames else None
    a.descriptors = csv_list(a.descriptors or "orb,tfeat", ["orb", "tfeat"], "descriptor")
    a.sensors = csv_list(a.sensors or "rgbd,mono,stereo", ["rgbd", "mono", "stereo"], "sensor")
    a.real = csv_list(a.real, suite_jobs.REAL_SEQUENCES, "real sequence") if a.real is not None \
        else list(suite_jobs.REAL_SEQUENCES)
    if a.no_real:
        a.real = []
    a.runs = positive_int(a.runs, "--runs", 0) if a.runs is not None else 5
    a.sweep_runs = positive_int(a.sweep_runs, "--sweep-runs", 0) if a.sweep_runs is not None else 0
    a.realtime = a.realtime or "wait"
    if a.realtime not in ("wait", "drop", "off"):
        raise UsageError("--realtime: expected wait, drop or off, got '%s'" % a.realtime)
    a.sweep_features = [positive_int(t, "--sweep-features") for t in
                        csv_list(a.sweep_features or "")]
    if a.sweep_only and not a.sweep_features:
        raise UsageError("--sweep-only needs --sweep-features")
    a.jobs = positive_int(a.jobs, "--jobs") if a.jobs else 1
    if a.sshloginfile and not os.path.isfile(a.sshloginfile):
        raise UsageError("--sshloginfile: no file '%s'" % a.sshloginfile)
    a.job_order = a.job_order or "list"
    if a.job_order not in ("list", "reverse", "interleave"):
        raise UsageError("--job-order: expected list, reverse or interleave, got '%s'" % a.job_order)
    a.deterministic = not a.no_deterministic
    a.out = os.path.abspath(a.out or os.path.join(ROOT, "results/benchmark_suite.md"))
    a.work = os.path.abspath(a.work or os.path.splitext(a.out)[0])
    a.render_dir = os.path.abspath(a.render_dir or os.path.join(ROOT, "data/benchmark"))
    a.build_dir = os.path.abspath(a.build_dir or os.environ.get("DFSLAM_BUILD_DIR",
                                                                os.path.join(ROOT, "build")))
    return a


def check_build(build, opt):
    needed = [os.path.join(build, "tools/dfslam_eval")]
    if opt.rendered:
        needed.append(os.path.join(build, "tools/dfslam_synth"))
    for path in needed:
        if not os.access(path, os.X_OK):
            raise UsageError("%s is not built (build the project, or set --build-dir)" % path)


def hand_out_order(opt, jobs):
    """The order in which the jobs are given to GNU parallel (the report's order is the list's,
    whatever this is): list; reverse; interleave: every deterministic run first, then run 1 of
    every configuration, run 2, ... (a suite cut short then has every configuration)."""
    if opt.job_order == "reverse":
        return list(reversed(jobs))
    if opt.job_order == "interleave":
        return sorted(jobs, key=lambda j: (j.get("run", 0), j["id"]))
    return jobs


def run_parallel(opt, jobs_file, ids, progress):
    """Runs the jobs `ids` (in that order) through GNU parallel; calls progress(line) for every
    summary line."""
    if not ids:
        return
    if shutil.which("parallel") is None:
        raise UsageError("GNU parallel is not installed (scripts/install_deps.sh, or "
                         "apt-get install parallel)")
    order = ids
    cmd = ["parallel", "--will-cite", "--line-buffer", "--joblog", "+" + os.path.join(opt.work, "joblog.tsv")]
    if opt.sshloginfile:
        # Hosts share the checkout path: every job is run there by absolute path, writes below
        # opt.work (on the shared file system) and is read back from there by the merge.
        cmd += ["--sshloginfile", opt.sshloginfile]
    else:
        cmd += ["-j", str(opt.jobs)]
    template = "python3 %s %s {} %s" % (shlex.quote(JOB_SCRIPT), shlex.quote(jobs_file),
                                        shlex.quote(opt.build_dir))
    cmd += [template, ":::"] + [str(i) for i in order]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    for line in proc.stdout:
        progress(line.rstrip("\n"))
    if proc.wait() != 0:
        print("benchmark_suite: warning: GNU parallel exited with status %d (a job script failed; "
              "its job is reported as missing)" % proc.returncode, file=sys.stderr)


def main(argv):
    usage = []
    for line in open(os.path.join(ROOT, "scripts/benchmark_suite.sh")).read().split("\n")[1:]:
        if not line.startswith("#"):
            break
        usage.append(line[2:] if line.startswith("# ") else line[1:])
    usage = "\n".join(usage)
    if "--merge-only" in [a.split("=", 1)[0] for a in argv]:
        return merge_only(argv, usage)
    try:
        opt = parse_args(argv, usage)
        synth = os.path.join(opt.build_dir, "tools/dfslam_synth")
        if opt.real_only or opt.sweep_only:
            opt.rendered = []
        elif opt.sequences is not None:
            opt.rendered = csv_list(opt.sequences)
        else:
            opt.rendered = suite_jobs.synth_list(synth) if os.access(synth, os.X_OK) else []
        check_build(opt.build_dir, opt)
        if opt.rendered:
            known = suite_jobs.synth_list(synth)
            for name in opt.rendered:
                if name not in known:
                    raise UsageError("unknown rendered sequence '%s' (dfslam_synth --list: %s)" %
                                     (name, ", ".join(known)))
        shared = os.path.abspath(os.environ.get("DFSLAM_SHARED_DATA",
                                                os.path.join(os.path.dirname(ROOT), "shared/data")))
        notes = []
        if "tfeat" in opt.descriptors and not os.path.isfile(os.path.join(ROOT, "Vocabulary/tfeat.dfvoc")):
            notes.append("TFeat skipped: Vocabulary/tfeat.dfvoc is not in this checkout.")
            opt.descriptors = [d for d in opt.descriptors if d != "tfeat"]
        os.makedirs(opt.work, exist_ok=True)
        render_jobs, run_jobs = suite_jobs.build_jobs(opt, ROOT, shared, opt.work, notes)
    except (UsageError, ValueError, OSError, subprocess.CalledProcessError) as e:
        print("benchmark_suite.sh: error: %s (try --help)" % e, file=sys.stderr)
        return 2
    if not run_jobs:
        print("benchmark_suite.sh: error: no job to run (no sequence with data for the chosen "
              "sensors / descriptors); notes: %s" % " ".join(notes or ["none"]), file=sys.stderr)
        return 2
    jobs_file = os.path.join(opt.work, "jobs.jsonl")
    listed = "".join(json.dumps(j, sort_keys=True) + "\n" for j in render_jobs + run_jobs)
    if opt.resume:
        # Only the run jobs without a result; the list must be the one of the interrupted suite.
        if not os.path.isfile(jobs_file) or open(jobs_file).read() != listed:
            print("benchmark_suite.sh: error: --resume: %s is not the job list these options make "
                  "(run the suite with the same options and --work)" % jobs_file, file=sys.stderr)
            return 2
        run_jobs = [j for j in run_jobs if not os.path.isfile(os.path.join(j["out"], "job.json"))]
    else:
        with open(jobs_file, "w") as f:
            f.write(listed)
        joblog = os.path.join(opt.work, "joblog.tsv")
        if os.path.exists(joblog):
            os.remove(joblog)
    total = len(render_jobs) + len(run_jobs)
    start = launched = time.time()
    load_start = os.getloadavg()
    meta_path = os.path.join(opt.work, "suite_meta.json")
    if opt.resume and os.path.isfile(meta_path):
        resumed = json.load(open(meta_path))
        start, load_start = resumed["start"], resumed["load_start"]  # the first part's start
        notes.append("Resumed (--resume) after an interruption: the wall time includes the pause.")
    with open(meta_path, "w") as f:
        json.dump({"command": what_runs(argv), "commit": os.environ.get("DFSLAM_SUITE_COMMIT", "unknown"),
                   "notes": notes, "load_start": load_start, "start": start, "out": opt.out}, f)
    done = [0]

    def progress(line):
        if not line.startswith("JOB "):
            if not opt.quiet:
                print("  " + line)
            return
        done[0] += 1
        elapsed = time.time() - start
        # The estimate from this invocation's pace (a resumed suite's start is the first part's).
        eta = (time.time() - launched) / done[0] * (total - done[0])
        print("[%d/%d %s elapsed, ~%s left] %s" % (done[0], total, clock(elapsed), clock(eta),
                                                  line[4:]), flush=True)

    where = ("hosts of %s" % opt.sshloginfile) if opt.sshloginfile else "%d job slot(s)" % opt.jobs
    print("benchmark_suite: %d jobs (%d render, %d run) on %s; per-job files in %s" % (
        total, len(render_jobs), len(run_jobs), where, opt.work), flush=True)
    run_parallel(opt, jobs_file, [j["id"] for j in hand_out_order(opt, render_jobs)], progress)
    run_parallel(opt, jobs_file, [j["id"] for j in hand_out_order(opt, run_jobs)], progress)
    wall = time.time() - start
    meta = {"command": what_runs(argv),
            "commit": os.environ.get("DFSLAM_SUITE_COMMIT", "unknown"), "notes": notes,
            "wall_seconds": wall, "load_start": load_start, "load_end": os.getloadavg(),
            "where": where, "no_times": opt.no_times}
    md = suite_report.write_report(jobs_file, opt.out, meta)
    if not opt.quiet:
        print()
        print(md)
    print("benchmark_suite: %d jobs in %s; written: %s and %s" % (
        total, clock(wall), opt.out, os.path.splitext(opt.out)[0] + ".json"))
    return 0


def merge_only(argv, usage):
    """--merge-only WORK [--out FILE.md] [--no-times]: the report of the jobs of an earlier
    (or still running, or interrupted) suite from their files; jobs without results are listed
    as missing."""
    try:
        opt = parse_args(argv, usage)
        meta = json.load(open(os.path.join(opt.merge_only, "suite_meta.json")))
    except (UsageError, OSError, ValueError) as e:
        print("benchmark_suite.sh: error: %s (try --help)" % e, file=sys.stderr)
        return 2
    out = opt.out if "--out" in " ".join(argv) else meta["out"]
    meta.update({"wall_seconds": time.time() - meta["start"], "load_end": os.getloadavg(),
                 "where": "(merged with --merge-only; wall time = since the start)",
                 "no_times": opt.no_times})
    md = suite_report.write_report(os.path.join(opt.merge_only, "jobs.jsonl"), out, meta)
    if not opt.quiet:
        print(md)
    print("benchmark_suite: written: %s and %s" % (out, os.path.splitext(out)[0] + ".json"))
    return 0


# Options that say how or where the suite runs, not what: left out of the report's command line,
# so that the same suite run sequentially or spread over hosts gives the same report.
HOW_OPTIONS = {"--merge-only": 1, "--resume": 0, "--jobs": 1, "--sshloginfile": 1, "--out": 1, "--work": 1, "--render-dir": 1,
               "--build-dir": 1, "--job-order": 1, "--quiet": 0, "--no-build": 0}


def what_runs(argv):
    words, i = [], 0
    while i < len(argv):
        name = argv[i].split("=", 1)[0]
        if name in HOW_OPTIONS:
            i += 1 + (HOW_OPTIONS[name] if "=" not in argv[i] else 0)
            continue
        words.append(shlex.quote(argv[i]))
        i += 1
    return " ".join(["scripts/benchmark_suite.sh"] + words)


def clock(seconds):
    seconds = int(round(seconds))
    return "%d:%02d:%02d" % (seconds // 3600, seconds // 60 % 60, seconds % 60)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
