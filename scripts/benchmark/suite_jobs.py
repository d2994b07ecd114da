"""The job list of the benchmark suite (docs/benchmarks.md): which sequences, sensors, descriptors,
feature budgets and repetitions run, as independent jobs in a fixed order.

A job is a dict written as one JSON line of WORK/jobs.jsonl. Its position in that file is its
place in the report: the merge (suite_report.py) reads the file in order, never the order in
which the jobs finished.

Job kinds:
  render  renders one sequence with dfslam_synth (skipped when already rendered)
  run     runs one example binary once (deterministic or threaded) and evaluates the trajectory
"""
import math
import os
import subprocess

# Real sequences of ../shared/data (its README.md), in the report's order. Each entry: where it
# lives below the shared data folder, the file that must exist, and per sensor the example binary,
# settings file, dataset arguments, ground truth and alignment.
REAL_SEQUENCES = ["tum_fr1_rpy_gray", "kitti_06", "kitti_01", "euroc_v1_01_micro"]


def real_configs(name, shared, root, prepared):
    """[(sensor, example, settings, dataset_args, gt, align, extrinsic)] of real sequence `name`,
    or None when its data is absent. `prepared` is the folder of converted ground truths."""
    ex = os.path.join(root, "Examples")
    if name == "tum_fr1_rpy_gray":
        d = os.path.join(shared, "tum_fr1_rpy_gray")
        if not (os.path.isfile(os.path.join(d, "rgb.txt")) and
                os.path.isfile(os.path.join(d, "groundtruth.txt"))):
            return None
        return [("mono", "mono_tum", os.path.join(ex, "Monocular/TUM1.yaml"), [d],
                 os.path.join(d, "groundtruth.txt"), "sim3", "")]
    if name.startswith("kitti_"):
        seq = name.split("_", 1)[1]
        d = os.path.join(shared, "kitti_snippets", seq)
        if not (os.path.isfile(os.path.join(d, "poses.txt")) and
                os.path.isfile(os.path.join(d, "times.txt"))):
            return None
        settings = "KITTI00-02.yaml" if seq in ("00", "01", "02") else (
            "KITTI03.yaml" if seq == "03" else "KITTI04-12.yaml")
        gt = os.path.join(prepared, "kitti_%s_groundtruth_tum.txt" % seq)
        return [("stereo", "stereo_kitti", os.path.join(ex, "Stereo", settings), [d], gt, "se3", ""),
                ("mono", "mono_kitti", os.path.join(ex, "Monocular", settings), [d], gt, "sim3", "")]
    if name == "euroc_v1_01_micro":
        d = os.path.join(shared, "euroc_v1_01_micro")
        if not os.path.isfile(os.path.join(d, "mav0/cam0/data.csv")):
            return None
        gt = os.path.join(d, "groundtruth_body_tum.txt")
        extrinsic = os.path.join(d, "mav0/cam0/sensor.yaml")  # T_BS: body_from_cam0
        return [("stereo", "stereo_euroc", os.path.join(ex, "Stereo/EuRoC.yaml"), [d], gt, "se3",
                 extrinsic),
                ("mono", "mono_euroc", os.path.join(ex, "Monocular/EuRoC.yaml"), [d], gt, "sim3",
                 extrinsic)]
    raise ValueError("unknown real sequence '%s' (known: %s)" % (name, ", ".join(REAL_SEQUENCES)))


def kitti_ground_truth_tum(sequence_dir, out_path):
    """Writes KITTI poses.txt (left camera world_from_cam, 3x4 per line) with the times of
    times.txt as a TUM trajectory, so that it is associated by time like the estimate."""
    times = [float(l.split()[0]) for l in open(os.path.join(sequence_dir, "times.txt")) if l.strip()]
    poses = [[float(v) for v in l.split()] for l in open(os.path.join(sequence_dir, "poses.txt"))
             if l.strip()]
    if len(times) != len(poses):
        raise ValueError("%s: %d times but %d poses" % (sequence_dir, len(times), len(poses)))
    lines = []
    for t, p in zip(times, poses):
        r = [[p[0], p[1], p[2]], [p[4], p[5], p[6]], [p[8], p[9], p[10]]]
        qw, qx, qy, qz = rotation_to_quaternion(r)
        lines.append("%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f" % (t, p[3], p[7], p[11], qx, qy, qz, qw))
    tmp = out_path + ".tmp.%d" % os.getpid()
    with open(tmp, "w") as f:
        f.write("# KITTI %s poses.txt with times.txt (scripts/benchmark/suite_jobs.py)\n" % sequence_dir)
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, out_path)


def rotation_to_quaternion(r):
    """(w, x, y, z) of a 3x3 rotation matrix (Shepperd's method)."""
    tr = r[0][0] + r[1][1] + r[2][2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return 0.25 * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s
    if r[0][0] > r[1][1] and r[0][0] > r[2][2]:
        s = 2.0 * math.sqrt(1.0 + r[0][0] - r[1][1] - r[2][2])
        return (r[2][1] - r[1][2]) / s, 0.25 * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s
    if r[1][1] > r[2][2]:
        s = 2.0 * math.sqrt(1.0 + r[1][1] - r[0][0] - r[2][2])
        return (r[0][2] - r[2][0]) / s, (r[0][1] + r[1][0]) / s, 0.25 * s, (r[1][2] + r[2][1]) / s
    s = 2.0 * math.sqrt(1.0 + r[2][2] - r[0][0] - r[1][1])
    return (r[1][0] - r[0][1]) / s, (r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25 * s


def settings_with_features(settings, features, out_dir):
    """A copy of `settings` with ORBextractor.nFeatures set to `features`, in out_dir (the user's
    file is never modified). Refuses a settings file without that key."""
    lines = open(settings).read().split("\n")
    found = 0
    for i, line in enumerate(lines):
        if line.split(":", 1)[0].strip() == "ORBextractor.nFeatures":
            lines[i] = "ORBextractor.nFeatures: %d" % features
            found += 1
    if found != 1:
        raise ValueError("%s: expected one ORBextractor.nFeatures line, found %d" % (settings, found))
    os.makedirs(out_dir, exist_ok=True)
    base = os.path.splitext(os.path.basename(settings))[0]
    sub = os.path.basename(os.path.dirname(settings))
    out = os.path.join(out_dir, "%s_%s_nFeatures%d.yaml" % (sub, base, features))
    text = "\n".join(lines)
    if not (os.path.isfile(out) and open(out).read() == text):
        tmp = out + ".tmp.%d" % os.getpid()
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, out)
    return out


def shipped_features(settings):
    for line in open(settings):
        if line.split(":", 1)[0].strip() == "ORBextractor.nFeatures":
            return int(line.split(":", 1)[1].split("#")[0])
    return None


def rendered_configs(name, seq_dir, sensors):
    """The sensors a rendered sequence's layout supports (TUM: RGB-D, mono; EuRoC: stereo, mono)."""
    settings = os.path.join(seq_dir, "settings.yaml")
    if name.startswith("tum_"):
        gt = os.path.join(seq_dir, "groundtruth.txt")
        out = [("rgbd", "rgbd_tum", settings, [seq_dir, os.path.join(seq_dir, "associations.txt")],
                gt, "se3", ""),
               ("mono", "mono_tum", settings, [seq_dir], gt, "sim3", "")]
    else:
        gt = os.path.join(seq_dir, "mav0/state_groundtruth_estimate0/data.csv")
        out = [("stereo", "stereo_euroc", settings, [seq_dir], gt, "se3", ""),
               ("mono", "mono_euroc", settings, [seq_dir], gt, "sim3", "")]
    return [c for c in out if c[0] in sensors]


def build_jobs(opt, root, shared, work, notes):
    """(render_jobs, run_jobs) for the options `opt` (suite.py's parsed arguments)."""
    render_jobs, run_jobs = [], []
    prepared = os.path.join(work, "prepared")
    os.makedirs(prepared, exist_ok=True)
    configs = []  # (dataset, sequence, sensor, example, settings, args, gt, align, extrinsic, cap)
    for name in opt.rendered:
        n = opt.frames or "default"
        seq_dir = os.path.join(opt.render_dir, "%s_%s" % (name, n))
        render_jobs.append({"kind": "render", "sequence": name, "frames": opt.frames,
                            "out": seq_dir, "key": "render_%s_%s" % (name, n)})
        for c in rendered_configs(name, seq_dir, opt.sensors):
            configs.append(("rendered", name) + c + (0,))
    for name in opt.real:
        found = real_configs(name, shared, root, prepared)
        if found is None:
            notes.append("Real sequence %s not run: its data is not in %s." % (name, shared))
            continue
        if name.startswith("kitti_"):
            kitti_ground_truth_tum(found[0][3][0], found[0][4])
        for c in found:
            if c[0] in opt.sensors:
                configs.append(("real", name) + c + (opt.frames or 0,))
    sweep = [("sweep", b) for b in opt.sweep_features]
    for dataset, name, sensor, example, settings, args, gt, align, extrinsic, cap in configs:
        plan = [("main", None)] if not opt.sweep_only else []
        if dataset == "real":
            plan += sweep
        for part, budget in plan:
            runs = opt.runs if part == "main" else opt.sweep_runs
            for d in opt.descriptors:
                job_settings = settings
                features = None
                if budget is not None:
                    job_settings = settings_with_features(settings, budget,
                                                          os.path.join(work, "settings"))
                    features = budget
                modes = ([("det", 0)] if opt.deterministic else []) + [
                    ("threaded", r) for r in range(1, runs + 1)]
                for mode, r in modes:
                    key = "%s_%s_%s_%s" % (name, sensor, d, "f%d" % features if features else "shipped")
                    key += "_det" if mode == "det" else "_r%d" % r
                    run_jobs.append({
                        "kind": "run", "key": key, "part": part, "dataset": dataset,
                        "sequence": name, "sensor": sensor, "descriptor": d,
                        "features": features, "mode": mode, "run": r, "example": example,
                        "settings": job_settings, "shipped_settings": settings,
                        "dataset_args": args, "gt": gt, "align": align, "extrinsic": extrinsic,
                        "max_frames": cap,
                        "realtime": opt.realtime if mode == "threaded" else "off",
                        "out": os.path.join(work, "runs", key)})
    for i, j in enumerate(render_jobs + run_jobs):
        j["id"] = i
    return render_jobs, run_jobs


def synth_list(synth):
    out = subprocess.run([synth, "--list"], check=True, capture_output=True, text=True).stdout
    return [l.split()[0] for l in out.splitlines() if l.strip()]
