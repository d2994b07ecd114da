#!/usr/bin/env bash
# The benchmark suite (docs/benchmarks.md): renders the rendered sequences of `dfslam_synth --list`,
# runs each with both descriptors for every sensor its layout supports (TUM layout: RGB-D and
# monocular; EuRoC layout: stereo and monocular), in deterministic mode, evaluates each run against
# the exact ground truth, and does the same on the real EuRoC slice ../shared/data/euroc_v1_01_micro
# when it is present. Writes results/benchmark_suite.md and .json and prints the table.
#
#   scripts/benchmark_suite.sh [options]
#
#   --sequences A,B     rendered sequences to run (default: all of dfslam_synth --list)
#   --frames N          frame cap: render and run only the first N frames of each sequence
#                       (default: each sequence's own length, 300-450 frames)
#   --descriptors LIST  orb,tfeat (default both; tfeat is skipped with a note while
#                       Vocabulary/tfeat.dfvoc is absent)
#   --sensors LIST      any of rgbd,mono,stereo (default all; each sequence runs those its
#                       layout supports)
#   --no-real           do not run the real EuRoC slice
#   --real-only         run only the real EuRoC slice
#   --out FILE.md       the report (default results/benchmark_suite.md; FILE.json beside it)
#   --no-build          use the binaries already built
#
# Per-run files (trajectory, run summary, evaluation JSON, log) go to results/benchmark_suite/;
# rendered sequences to data/benchmark/<sequence>_<frames>/ (reused when present). Environment:
# DFSLAM_BUILD_DIR (default build), DFSLAM_JOBS (build jobs, default nproc), DFSLAM_SHARED_DATA
# (default ../shared/data beside the checkout).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DFSLAM_BUILD_DIR:-$root/build}"
sequences=""
frames=""
descriptors="orb,tfeat"
sensors="rgbd,mono,stereo"
run_real=1
run_synth=1
report="$root/results/benchmark_suite.md"
do_build=1
while [ $# -gt 0 ]; do
  case "$1" in
    --sequences) sequences="$2"; shift 2 ;;
    --frames) frames="$2"; shift 2 ;;
    --descriptors) descriptors="$2"; shift 2 ;;
    --sensors) sensors="$2"; shift 2 ;;
    --no-real) run_real=0; shift ;;
    --real-only) run_synth=0; shift ;;
    --out) report="$2"; shift 2 ;;
    --no-build) do_build=0; shift ;;
    -h|--help) sed -n '2,27p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "benchmark_suite.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
if [ -n "$frames" ] && ! [[ "$frames" =~ ^[0-9]+$ && "$frames" -ge 10 ]]; then
  echo "benchmark_suite.sh: --frames needs an integer >= 10, got '$frames'" >&2; exit 2
fi
for d in ${descriptors//,/ }; do
  case "$d" in orb|tfeat) ;; *) echo "benchmark_suite.sh: unknown descriptor '$d'" >&2; exit 2 ;; esac
done
for s in ${sensors//,/ }; do
  case "$s" in rgbd|mono|stereo) ;; *) echo "benchmark_suite.sh: unknown sensor '$s'" >&2; exit 2 ;; esac
done
has() { [[ ",$1," == *",$2,"* ]]; }

# The checkout the run starts from (before building), for the report.
commit="$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)"
dirty="$(git -C "$root" status --porcelain --untracked-files=no 2>/dev/null | head -1)"
[ -n "$dirty" ] && commit="$commit (with uncommitted changes)"
[ "$do_build" = 0 ] && commit="$commit; binaries not rebuilt (--no-build)"

if [ "$do_build" = 1 ]; then
  generator=()
  if command -v ninja >/dev/null 2>&1 && [ ! -f "$build/Makefile" ]; then generator=(-G Ninja); fi
  cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$build" --parallel "${DFSLAM_JOBS:-$(nproc)}" --target dfslam_synth_cli dfslam_eval_cli \
    rgbd_tum mono_tum stereo_euroc mono_euroc
fi
synth="$build/tools/dfslam_synth"
evaluate="$build/tools/dfslam_eval"
examples="$build/Examples"
[ -z "$sequences" ] && sequences="$("$synth" --list | awk '{print $1}' | paste -sd, -)"

runs_dir="$root/results/benchmark_suite"
mkdir -p "$runs_dir" "$(dirname "$report")"
runs_file="$runs_dir/runs.tsv"
: > "$runs_file"
notes=()
if has "$descriptors" tfeat && [ ! -f "$root/Vocabulary/tfeat.dfvoc" ]; then
  notes+=("TFeat skipped: Vocabulary/tfeat.dfvoc is not in this checkout yet.")
  descriptors="$(echo ",$descriptors," | sed 's/,tfeat,/,/; s/^,//; s/,$//')"
fi
model="$root/models/tfeat.onnx"

# run_one DATASET SEQUENCE SENSOR DESCRIPTOR EXAMPLE GT ALIGN EXTRINSIC ARGS...
run_one() {
  local dataset="$1" name="$2" sensor="$3" d="$4" example="$5" gt="$6" align="$7" extrinsic="$8"
  shift 8
  local base="$runs_dir/${name}_${sensor}_${d}"
  local ext=txt
  case "$example" in *euroc) ext=csv ;; esac
  local model_args=()
  [ "$d" = tfeat ] && model_args=(--model "$model")
  printf '%-22s %-7s %-6s ' "$name" "$sensor" "$d"
  local status=ok
  if "$examples/$example" "$root/Vocabulary/$d.dfvoc" "$@" --descriptor "$d" "${model_args[@]}" \
      --deterministic --output "$base.$ext" --summary "$base.summary.json" --progress 100 \
      > "$base.log" 2>&1; then
    local eval_args=(--gt "$gt" --est "$base.$ext" --label "$d" --align "$align" --json --json-out "$base.eval.json")
    [ -n "$extrinsic" ] && eval_args+=(--gt-extrinsic-file "$extrinsic")
    rm -f "$base.eval.json"
    if [ "$(grep -cv '^#' "$base.$ext" || true)" -lt 3 ]; then
      status=too_few_poses  # e.g. a monocular run that never initialised: nothing to evaluate
    elif ! "$evaluate" "${eval_args[@]}" > /dev/null 2>> "$base.log"; then
      status=eval_failed
    fi
  else
    status=run_failed
    rm -f "$base.summary.json" "$base.eval.json"
  fi
  echo "$status ($(grep -o 'tracked [0-9]* ([0-9.]*%)' "$base.log" | tail -1))"
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$dataset" "$name" "$sensor" "$d" "$status" "$base" "$ext" "$gt" "$align" >> "$runs_file"
}

if [ "$run_synth" = 1 ]; then
  for name in ${sequences//,/ }; do
    n="${frames:-default}"
    seq_dir="$root/data/benchmark/${name}_${n}"
    if [ ! -f "$seq_dir/settings.yaml" ]; then
      echo "rendering $name ($n frames) into $seq_dir"
      synth_args=(--sequence "$name" --out "$seq_dir" --overwrite --quiet)
      [ -n "$frames" ] && synth_args+=(--frames "$frames")
      "$synth" "${synth_args[@]}"
    fi
    for d in ${descriptors//,/ }; do
      if [ -f "$seq_dir/associations.txt" ]; then  # TUM layout
        gt="$seq_dir/groundtruth.txt"
        has "$sensors" rgbd && run_one rendered "$name" rgbd "$d" rgbd_tum "$gt" se3 "" \
          "$seq_dir/settings.yaml" "$seq_dir" "$seq_dir/associations.txt"
        has "$sensors" mono && run_one rendered "$name" mono "$d" mono_tum "$gt" sim3 "" \
          "$seq_dir/settings.yaml" "$seq_dir"
      else  # EuRoC layout
        gt="$seq_dir/mav0/state_groundtruth_estimate0/data.csv"
        has "$sensors" stereo && run_one rendered "$name" stereo "$d" stereo_euroc "$gt" se3 "" \
          "$seq_dir/settings.yaml" "$seq_dir"
        has "$sensors" mono && run_one rendered "$name" mono "$d" mono_euroc "$gt" sim3 "" \
          "$seq_dir/settings.yaml" "$seq_dir"
      fi
    done
  done
fi

shared="${DFSLAM_SHARED_DATA:-$(dirname "$root")/shared/data}"
real="$shared/euroc_v1_01_micro"
if [ "$run_real" = 1 ]; then
  if [ -d "$real/mav0" ]; then
    gt="$real/groundtruth_body_tum.txt"
    extrinsic="$real/mav0/cam0/sensor.yaml"
    for d in ${descriptors//,/ }; do
      has "$sensors" stereo && run_one real euroc_v1_01_micro stereo "$d" stereo_euroc "$gt" se3 "$extrinsic" \
        "$root/Examples/Stereo/EuRoC.yaml" "$real"
      has "$sensors" mono && run_one real euroc_v1_01_micro mono "$d" mono_euroc "$gt" sim3 "$extrinsic" \
        "$root/Examples/Monocular/EuRoC.yaml" "$real"
    done
  else
    notes+=("Real EuRoC slice not run: $real is absent.")
  fi
fi

notes_text="$(printf '%s\n' "${notes[@]+"${notes[@]}"}")"

python3 - "$runs_file" "$report" "$commit" "$frames" "$notes_text" <<'PY'
import json, math, os, sys, datetime

runs_file, report, commit, frames, notes_text = sys.argv[1:6]
notes = [n for n in notes_text.split("\n") if n.strip()]

def read_traj(path):
    """[(t_seconds, x, y, z)] from a TUM or EuRoC-CSV trajectory file."""
    poses = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            if "," in line:
                v = line.split(",")
                poses.append((int(v[0]) * 1e-9, float(v[1]), float(v[2]), float(v[3])))
            else:
                v = line.split()
                poses.append((float(v[0]), float(v[1]), float(v[2]), float(v[3])))
    return poses

def path_length(poses, t0=None, t1=None):
    sel = [p for p in poses if (t0 is None or p[0] >= t0 - 1e-3) and (t1 is None or p[0] <= t1 + 1e-3)]
    return sum(math.dist(a[1:], b[1:]) for a, b in zip(sel, sel[1:]))

def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None

rows = []
with open(runs_file) as f:
    for line in f:
        dataset, name, sensor, desc, status, base, ext, gt, align = line.rstrip("\n").split("\t")
        row = {"dataset": dataset, "sequence": name, "sensor": sensor, "descriptor": desc,
               "status": status, "alignment": align, "trajectory": base + "." + ext}
        s = load(base + ".summary.json")
        if s:
            row.update({k: s[k] for k in ("frames", "frames_tracked", "frames_lost", "tracked_ratio",
                                         "init_frame", "keyframes", "map_points", "resets",
                                         "trajectory_poses")})
            row.update({k: s.get(k) for k in ("relocalizations", "loops_closed")})
            row["tracking_ms_median"] = s["tracking_ms"]["median"]
        e = load(base + ".eval.json")
        if e:
            r = e["results"][0]
            row["ate_rmse"] = r["ate"]["rmse"]
            row["ate_matched"] = r["ate"]["matched"]
            row["scale"] = r["alignment"]["scale"]
            row["rpe_trans_rmse"] = r["rpe"]["translation"]["rmse"]
        if s and os.path.exists(row["trajectory"]):
            est = read_traj(row["trajectory"])
            if est:
                gtp = read_traj(gt)
                row["gt_length_m"] = path_length(gtp, est[0][0], est[-1][0])
                span = [p for p in gtp if est[0][0] - 1e-3 <= p[0] <= est[-1][0] + 1e-3]
                if span:
                    row["gt_start_end_m"] = math.dist(span[0][1:], span[-1][1:])
                row["est_start_end_m"] = math.dist(est[0][1:], est[-1][1:])
        rows.append(row)

def fmt(v, spec):
    return "-" if v is None else format(v, spec)

head = ("| data | sequence | sensor | descriptor | ATE rmse [m] | align | GT length [m] | tracked | "
        "init frame | keyframes | loops | median track [ms] | status |")
sep = "|" + "---|" * 13
lines = [head, sep]
for r in rows:
    tracked = ("%d/%d (%.0f%%)" % (r["frames_tracked"], r["frames"], 100 * r["tracked_ratio"])
               if "frames" in r else "-")
    init = r.get("init_frame")
    init_text = "-" if init is None else ("never" if init < 0 else str(init))
    lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
        r["dataset"], r["sequence"], r["sensor"], r["descriptor"], fmt(r.get("ate_rmse"), ".4f"),
        r["alignment"] + ("" if r.get("scale") is None or r["alignment"] != "sim3" else " (s=%.3g)" % r["scale"]),
        fmt(r.get("gt_length_m"), ".2f"), tracked, init_text, fmt(r.get("keyframes"), "d"),
        fmt(r.get("loops_closed"), "d"),
        fmt(r.get("tracking_ms_median"), ".1f"), r["status"]))
table = "\n".join(lines)

real = [r for r in rows if r["dataset"] == "real"]
real_lines = []
if real:
    real_lines = ["", "Real EuRoC slice (V1_01_easy, 95 frames, the vehicle nearly static: ground truth moves "
                  "about 2.5 mm): drift = distance between the first and last estimated camera positions "
                  "(stereo: metres; mono: map units), to compare with the same distance of the ground truth "
                  "(GT start-end, of the IMU body); a monocular run should not initialise here.", "",
                  "| sensor | descriptor | initialised | init frame | drift (start-end) | GT start-end [m] | ATE rmse [m] | tracked |",
                  "|---|---|---|---|---|---|---|---|"]
    for r in real:
        init = r.get("init_frame")
        real_lines.append("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
            r["sensor"], r["descriptor"], "-" if init is None else ("yes" if init >= 0 else "no"),
            "-" if init is None or init < 0 else init, fmt(r.get("est_start_end_m"), ".4f"),
            fmt(r.get("gt_start_end_m"), ".4f"), fmt(r.get("ate_rmse"), ".4f"),
            "%d/%d" % (r["frames_tracked"], r["frames"]) if "frames" in r else "-"))

now = datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC")
md = ["# dfslam benchmark suite", "",
      "Generated by `scripts/benchmark_suite.sh` on %s, commit %s; deterministic mode; frame cap: %s." % (
          now, commit, frames or "none (each sequence's own length)"),
      "ATE: RMSE of camera positions after SE3 (stereo, RGB-D) or Sim3 (mono) alignment; GT length: "
      "ground-truth path length over the estimate's time span; median track: median System tracking "
      "time per frame (the whole Track call: feature extraction and, in deterministic mode, the inline "
      "local mapping). See docs/benchmarks.md.", ""]
md += ["- " + n for n in notes] + ([""] if notes else [])
md += [table] + real_lines + [""]
with open(report, "w") as f:
    f.write("\n".join(md))
with open(os.path.splitext(report)[0] + ".json", "w") as f:
    json.dump({"schema": "dfslam_benchmark_suite", "version": 1, "generated": now, "commit": commit,
               "frame_cap": int(frames) if frames else None, "notes": notes, "runs": rows}, f, indent=2)
print()
print("\n".join(md))
print("written: %s and %s" % (report, os.path.splitext(report)[0] + ".json"))
PY
