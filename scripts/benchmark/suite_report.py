"""The deterministic merge of the benchmark suite: reads the jobs in the order of jobs.jsonl (never
in the order they finished), loads each job's job.json and writes the Markdown report, the JSON
beside it and, with a feature-budget sweep, its plots (PNG and SVG).

With meta["no_times"] the report leaves out the date, the load, the wall time and every timing,
so that two suites of deterministic jobs give byte-identical reports, however the jobs were
scheduled (tests/benchmark/suite_merge_test.sh checks that).
"""
import datetime
import json
import math
import os
import statistics

import suite_jobs


def load_results(jobs_file):
    jobs = [json.loads(l) for l in open(jobs_file) if l.strip()]
    runs = []
    for j in jobs:
        if j["kind"] != "run":
            continue
        try:
            with open(os.path.join(j["out"], "job.json")) as f:
                r = json.load(f)
        except (OSError, ValueError):
            r = {"status": "missing", "summary": None}
        runs.append((j, r))
    return runs


def group_runs(runs):
    """{config key: {"job": first job, "det": result or None, "threaded": [results by run]}} in
    the job list's order."""
    groups = {}
    for j, r in runs:
        key = (j["part"], j["dataset"], j["sequence"], j["sensor"], j["descriptor"], j["features"])
        g = groups.setdefault(key, {"job": j, "det": None, "threaded": []})
        if j["mode"] == "det":
            g["det"] = r
        else:
            g["threaded"].append(r)
    return groups


def fmt(v, spec, none="-"):
    return none if v is None else format(v, spec)


def mean_std(values):
    if not values:
        return None, None
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


def stats_of(results):
    """The numbers of a set of runs of one configuration."""
    missing = sum(1 for r in results if r["status"] == "missing")
    n = len(results) - missing  # runs with a result
    ok = [r for r in results if r["status"] == "ok"]
    ates = [r["ate_rmse"] for r in ok]
    drifts = [r["scale_drift_pct_per_100m"] for r in ok
              if r.get("scale_drift_pct_per_100m") is not None]
    pooled = [r["ate_per_map_rmse"] for r in ok if r.get("ate_per_map_rmse") is not None]
    sums = [r["summary"] for r in results if r.get("summary")]
    inits = [s["init_frame"] for s in sums if s["init_frame"] >= 0]
    mean, std = mean_std(ates)
    out = {
        "runs": n, "ok": len(ok),
        "failed": sum(1 for r in results if r["status"] in ("run_failed", "eval_failed")),
        "missing": missing,
        "no_map": sum(1 for r in results if r["status"] == "no_map"),
        "lost_at_end": sum(1 for s in sums if s["init_frame"] >= 0 and s.get("final_state") != "ok"),
        "ate_mean": mean, "ate_std": std, "ate_min": min(ates) if ates else None,
        "ate_max": max(ates) if ates else None, "ate_values": ates,
        "ate_per_map_mean": statistics.fmean(pooled) if pooled else None,
        "drift_mean": statistics.fmean(drifts) if drifts else None,
        "pose_ratio": statistics.fmean([s["trajectory_poses"] / max(1, s.get("frames_in_sequence",
                                        s["frames"])) for s in sums]) if sums else None,
        "poses_min": min(s["trajectory_poses"] for s in sums) if sums else None,
        "poses_max": max(s["trajectory_poses"] for s in sums) if sums else None,
        "frames": sums[0].get("frames_in_sequence", sums[0]["frames"]) if sums else None,
        "init_min": min(inits) if inits else None, "init_max": max(inits) if inits else None,
        "maps_max": max(s["maps"] for s in sums) if sums else None,
        "maps_min": min(s["maps"] for s in sums) if sums else None,
        "merges": sum(s["map_merges"] for s in sums) if sums else None,
        "late_mean": statistics.fmean([s.get("frames_late", 0) for s in sums]) if sums else None,
        "dropped_mean": statistics.fmean([s.get("frames_dropped", 0) for s in sums]) if sums else None,
        "median_ms": statistics.median([s["tracking_ms"]["median"] for s in sums]) if sums else None,
        "p90_ms": statistics.median([s["tracking_ms"].get("p90", 0.0) for s in sums]) if sums else None,
    }
    return out


def range_text(lo, hi, spec="d"):
    if lo is None:
        return "-"
    return format(lo, spec) if lo == hi else "%s-%s" % (format(lo, spec), format(hi, spec))


def ate_text(st):
    if st["ok"] == 0:
        return "no map" if st["no_map"] == st["runs"] and st["runs"] else "-"
    text = "%.4f" % st["ate_mean"]
    if st["runs"] > 1:
        text += " ± %.4f" % st["ate_std"]
    if st["ok"] < st["runs"]:
        text += " (%d of %d)" % (st["ok"], st["runs"])
    return text


def detail_rows(groups, part, no_times):
    head = ["data", "sequence", "sensor", "descriptor", "features", "mode", "runs",
            "ATE mean [m]", "std", "min", "max", "ATE per map [m]", "no map", "lost at end",
            "frames with a pose", "init frame", "maps", "merges", "late / dropped",
            "scale drift [%/100 m]"]
    if not no_times:
        head += ["median track [ms]", "p90 track [ms]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, g in groups.items():
        if key[0] != part:
            continue
        j = g["job"]
        features = j["features"] or suite_jobs.shipped_features(j["shipped_settings"])
        for mode, results in (("deterministic", [g["det"]] if g["det"] else []),
                              ("threaded (%s)" % j_realtime(groups, key), g["threaded"])):
            if not results:
                continue
            st = stats_of(results)
            cells = [j["dataset"], j["sequence"], j["sensor"], j["descriptor"], str(features), mode,
                     str(st["runs"]), fmt(st["ate_mean"], ".4f"),
                     fmt(st["ate_std"], ".4f") if st["runs"] > 1 else "-",
                     fmt(st["ate_min"], ".4f"), fmt(st["ate_max"], ".4f"),
                     fmt(st["ate_per_map_mean"], ".4f"), str(st["no_map"]), str(st["lost_at_end"]),
                     "-" if st["pose_ratio"] is None else "%s/%d (%.1f%%)" % (
                         range_text(st["poses_min"], st["poses_max"]), st["frames"],
                         100 * st["pose_ratio"]),
                     range_text(st["init_min"], st["init_max"]),
                     range_text(st["maps_min"], st["maps_max"]), fmt(st["merges"], "d"),
                     "-" if mode == "deterministic" else "%s / %s" % (
                         fmt(st["late_mean"], ".1f"), fmt(st["dropped_mean"], ".1f")),
                     fmt(st["drift_mean"], ".1f")]
            if not no_times:
                cells += [fmt(st["median_ms"], ".1f"), fmt(st["p90_ms"], ".1f")]
            if st["failed"]:
                cells[5] += " (%d failed)" % st["failed"]
            if st["missing"]:
                cells[5] += " (%d without a result)" % st["missing"]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def j_realtime(groups, key):
    results = groups[key]["threaded"]
    for r in results:
        s = r.get("summary")
        if s:
            return "real time: " + s.get("realtime", "off") if s.get("realtime", "off") != "off" \
                else "as fast as possible"
    return "-"


def paired_rows(groups, part):
    """DF-SLAM style: ATE per sequence, ORB and TFeat side by side, the paired difference of the
    threaded runs (run i of one against run i of the other) and the improvement in %."""
    head = ["data", "sequence", "sensor", "ORB det [m]", "ORB threaded [m]", "TFeat det [m]",
            "TFeat threaded [m]", "TFeat - ORB, paired [m]", "improvement det", "improvement threaded"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    seen = []
    for key in groups:
        if key[0] == part and key[4] == "orb":
            other = key[:4] + ("tfeat",) + key[5:]
            if other in groups:
                seen.append((key, other))
    for ok, tk in seen:
        o, t = groups[ok], groups[tk]
        od = stats_of([o["det"]]) if o["det"] else None
        td = stats_of([t["det"]]) if t["det"] else None
        ot, tt = stats_of(o["threaded"]), stats_of(t["threaded"])
        pairs = [b["ate_rmse"] - a["ate_rmse"] for a, b in zip(o["threaded"], t["threaded"])
                 if a["status"] == "ok" and b["status"] == "ok"]
        pm, ps = mean_std(pairs)

        def improvement(a, b):
            if a is None or b is None or a["ate_mean"] is None or b["ate_mean"] is None:
                return "-"
            return "%+.1f%%" % (100.0 * (a["ate_mean"] - b["ate_mean"]) / a["ate_mean"])

        lines.append("| " + " | ".join([
            ok[1], ok[2], ok[3], ate_text(od) if od else "-", ate_text(ot) if ot["runs"] else "-",
            ate_text(td) if td else "-", ate_text(tt) if tt["runs"] else "-",
            "-" if pm is None else "%+.4f ± %.4f (%d pairs)" % (pm, ps, len(pairs)),
            improvement(od, td), improvement(ot, tt) if ot["runs"] else "-"]) + " |")
    return lines if seen else []


def sweep_section(groups, out_base, no_times):
    sweep = [(k, g) for k, g in groups.items() if k[0] == "sweep"]
    if not sweep:
        return [], {}
    series = {}  # (sequence, sensor) -> descriptor -> [(budget, ate, median_ms, pose_ratio)]
    for key, g in sweep:
        # A sweep point: its threaded runs when there are any (--sweep-runs), else the
        # deterministic run.
        st = stats_of(g["threaded"] if g["threaded"] else [g["det"]])
        series.setdefault((key[2], key[3]), {}).setdefault(key[4], []).append(
            (key[5], st["ate_mean"], st["median_ms"], st["pose_ratio"], st))
    head = ["sequence", "sensor", "nFeatures"]
    descriptors = sorted({d for s in series.values() for d in s})
    for d in descriptors:
        head += ["%s ATE [m]" % d, "%s frames with a pose" % d]
        if not no_times:
            head += ["%s median track [ms]" % d]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (seq, sensor), by_d in series.items():
        budgets = sorted({p[0] for pts in by_d.values() for p in pts})
        for b in budgets:
            cells = [seq, sensor, str(b)]
            for d in descriptors:
                p = next((p for p in by_d.get(d, []) if p[0] == b), None)
                if p is None:
                    cells += ["-", "-"] + ([] if no_times else ["-"])
                    continue
                st = p[4]
                cells += [ate_text(st), "-" if p[3] is None else "%.1f%%" % (100 * p[3])]
                if not no_times:
                    cells += [fmt(p[2], ".1f")]
            lines.append("| " + " | ".join(cells) + " |")
    plots = plot_sweep(series, out_base, no_times)
    return lines, plots


def plot_sweep(series, out_base, no_times):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return {}
    files = {}
    panels = list(series.items())
    what = [("ate", "ATE RMSE [m]", 1)] + ([] if no_times else [("time", "median tracking time [ms]", 2)])
    for name, label, index in what:
        cols = min(3, len(panels))
        rows = int(math.ceil(len(panels) / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
        for ax, ((seq, sensor), by_d) in zip(axes.flat, panels):
            for d, pts in sorted(by_d.items()):
                pts = sorted(p for p in pts if p[index] is not None)
                ax.plot([p[0] for p in pts], [p[index] for p in pts], marker="o", label=d)
                if name == "ate":  # an ATE over a few frames says little: label the share posed
                    for p in pts:
                        if p[3] is not None:
                            ax.annotate("%.0f%%" % (100 * p[3]), (p[0], p[index]), fontsize=6,
                                        textcoords="offset points", xytext=(3, 3))
            ax.set_title("%s %s%s" % (seq, sensor, " (labels: frames with a pose)"
                                      if name == "ate" else ""), fontsize=9)
            ax.set_xlabel("ORBextractor.nFeatures")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        for ax in list(axes.flat)[len(panels):]:
            ax.axis("off")
        fig.tight_layout()
        for ext in ("png", "svg"):
            path = "%s_sweep_%s.%s" % (out_base, name, ext)
            fig.savefig(path, dpi=80, metadata={"Date": None} if ext == "svg" else None)
            files["%s_%s" % (name, ext)] = path
        plt.close(fig)
    return files


def write_report(jobs_file, report, meta):
    runs = load_results(jobs_file)
    groups = group_runs(runs)
    no_times = meta["no_times"]
    out_base = os.path.splitext(report)[0]
    md = ["# dfslam benchmark suite", ""]
    md.append("Command: `%s`; commit %s." % (meta["command"], meta["commit"]))
    if not no_times:
        md.append("Run %s; wall time %.0f s on %s; load average (1, 5, 15 min) %s at the start, %s at "
                  "the end." % (datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"),
                                meta["wall_seconds"], meta["where"],
                                " / ".join("%.2f" % v for v in meta["load_start"]),
                                " / ".join("%.2f" % v for v in meta["load_end"])))
    md += ["", "ATE: RMSE of the camera positions after one SE3 (stereo, RGB-D) or Sim3 (mono) "
           "alignment of the whole trajectory (EuRoC: ground truth of the body mapped to cam0 with "
           "cam0's T_BS; KITTI: poses.txt at the times of times.txt); *per map*: each map's "
           "segment aligned alone, pooled. Threaded values are mean ± std over the runs that made a "
           "map. *No map*: runs that never initialised (a valid result on the static EuRoC slice "
           "with one camera). *Lost at end*: runs that had a map and were not tracking at the last "
           "frame. *Late / dropped*: mean frames per run the tracker could not keep up with in "
           "real-time pacing. Improvement: (ORB - TFeat) / ORB of the ATE (positive: TFeat better).",
           ""]
    md += ["- " + n for n in meta["notes"]] + ([""] if meta["notes"] else [])
    for dataset, title in (("real", "Real sequences"), ("rendered", "Rendered sequences")):
        sub = {k: g for k, g in groups.items() if k[1] == dataset}
        if not sub:
            continue
        md += ["## %s" % title, ""]
        paired = paired_rows(sub, "main")
        if paired:
            md += ["ATE per sequence, ORB and TFeat:", ""] + paired + [""]
        md += ["Per configuration:", ""] + detail_rows(sub, "main", no_times) + [""]
    sweep_lines, plots = sweep_section(groups, out_base, no_times)
    if sweep_lines:
        md += ["## Feature-budget sweep (ORBextractor.nFeatures)", ""] + sweep_lines + [""]
        for key in ("ate_png", "time_png"):
            if key in plots:
                md.append("![%s](%s)" % (key, os.path.basename(plots[key])))
        md.append("")
        md += ["Per configuration:", ""] + detail_rows(groups, "sweep", no_times) + [""]
    failed = [(j, r) for j, r in runs if r["status"] in ("run_failed", "eval_failed")]
    missing = [j["key"] for j, r in runs if r["status"] == "missing"]
    if missing:
        md += ["## Jobs without a result", "", "%d jobs (not run yet, interrupted, or their job "
               "script failed): %s" % (len(missing), ", ".join(missing)), ""]
    if failed:
        md += ["## Failed jobs", ""] + ["- %s: %s %s" % (j["key"], r["status"], r.get("message", ""))
                                        for j, r in failed] + [""]
    text = "\n".join(md)
    with open(report, "w") as f:
        f.write(text)
    rows = []
    for j, r in runs:
        row = {k: j[k] for k in ("key", "part", "dataset", "sequence", "sensor", "descriptor",
                                 "features", "mode", "run", "realtime")}
        row.update({k: r.get(k) for k in ("status", "ate_rmse", "ate_per_map_rmse", "scale",
                                          "scale_drift_ratio", "scale_drift_pct_per_100m",
                                          "summary")})
        if no_times and row["summary"]:
            row["summary"] = {k: v for k, v in row["summary"].items()
                              if k not in ("tracking_ms", "extraction_ms", "total_seconds", "max_lag_ms")}
        rows.append(row)
    with open(out_base + ".json", "w") as f:
        json.dump({"schema": "dfslam_benchmark_suite", "version": 2, "meta": {
            k: v for k, v in meta.items() if not no_times or k in ("command", "commit", "notes")},
            "plots": plots, "runs": rows}, f, indent=1, sort_keys=True)
        f.write("\n")
    return text
