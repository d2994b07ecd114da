#!/usr/bin/env bash
# The main job, from a fresh Debian 12 machine: install dependencies, build, render the default
# sequence, run the SLAM system (rgbd_tum, deterministic mode) with ORB and with TFeat, and
# evaluate both against the ground truth (ATE table on stdout, trajectory plot as PNG and SVG),
# and write a 3-D report of the ORB run (report.html, docs/viewer.md).
#
#   scripts/quickstart.sh [--sequence NAME] [--frames N] [--with-odometry] [--no-deps]
#
#   --sequence NAME   a TUM-layout sequence of the suite (default tum_handheld; dfslam_synth --list)
#   --frames N        render and run only the first N frames (default 300, the whole sequence)
#   --with-odometry   also run the frame-to-frame odometry baseline (rgbd_odometry_tum) and
#                     add it to the table as a third estimate
#   --no-deps         skip the dependency step (scripts/install_deps.sh)
#
# Outputs: data/quickstart/<sequence>_<N>/ (the rendered sequence, reused when present) and
# results/quickstart/ (trajectories, run summaries, maps, logs, plot, JSON, report.html); both are
# git-ignored. Environment: DFSLAM_BUILD_DIR (default build), DFSLAM_JOBS (default nproc).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sequence="tum_handheld"
frames="300"
with_odometry=0
deps=1
while [ $# -gt 0 ]; do
  case "$1" in
    --sequence) sequence="$2"; shift 2 ;;
    --frames) frames="$2"; shift 2 ;;
    --with-odometry) with_odometry=1; shift ;;
    --no-deps) deps=0; shift ;;
    -h|--help) sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "quickstart.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
case "$sequence" in
  tum_*) ;;
  *) echo "quickstart.sh: --sequence must be a TUM-layout (RGB-D) sequence (tum_*), got '$sequence'" >&2; exit 2 ;;
esac

step() { printf '\n== %s\n' "$*"; }
start_time=$(date +%s)

step "1/5 dependencies (Debian packages)"
if [ "$deps" = 1 ]; then bash "$root/scripts/install_deps.sh"; else echo "skipped (--no-deps)"; fi

step "2/5 build (Release): dfslam_synth, dfslam_eval, rgbd_tum"
build="${DFSLAM_BUILD_DIR:-$root/build}"
jobs="${DFSLAM_JOBS:-$(nproc)}"
generator=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$build/Makefile" ]; then generator=(-G Ninja); fi
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
targets=(dfslam_synth_cli dfslam_eval_cli rgbd_tum dfslam_report)
[ "$with_odometry" = 1 ] && targets+=(rgbd_odometry_tum)
cmake --build "$build" --parallel "$jobs" --target "${targets[@]}"

seq_dir="$root/data/quickstart/${sequence}_${frames}"
out="$root/results/quickstart"
mkdir -p "$out"

step "3/5 render '$sequence', $frames frames (ground truth included)"
if [ -f "$seq_dir/associations.txt" ] && [ -f "$seq_dir/groundtruth.txt" ] && [ -f "$seq_dir/settings.yaml" ]; then
  echo "reusing $seq_dir"
else
  "$build/tools/dfslam_synth" --sequence "$sequence" --out "$seq_dir" --layout tum --frames "$frames" --overwrite
fi

model="$root/models/tfeat.onnx"
descriptors=(orb)
if [ -f "$root/Vocabulary/tfeat.dfvoc" ]; then
  descriptors+=(tfeat)
else
  echo
  echo "NOTE: Vocabulary/tfeat.dfvoc (the TFeat bag-of-words vocabulary) is not in this checkout"
  echo "      yet, so only ORB runs; TFeat joins the table once the vocabulary is committed."
fi

step "4/5 SLAM (rgbd_tum --deterministic) with: ${descriptors[*]}"
eval_args=()
for d in "${descriptors[@]}"; do
  echo "-- $d"
  model_args=()
  [ "$d" = tfeat ] && model_args=(--model "$model")
  "$build/Examples/rgbd_tum" "$root/Vocabulary/$d.dfvoc" "$seq_dir/settings.yaml" "$seq_dir" \
    "$seq_dir/associations.txt" --descriptor "$d" "${model_args[@]}" --deterministic \
    --output "$out/$d.txt" --summary "$out/$d.summary.json" \
    --save-map "$out/$d.dfmap" --overwrite 2> >(tee "$out/$d.log" >&2)
  label=$([ "$d" = orb ] && echo ORB || echo TFeat)
  eval_args+=(--est "$out/$d.txt" --label "$label")
done
if [ "$with_odometry" = 1 ]; then
  echo "-- odometry baseline (rgbd_odometry_tum, ORB, no map)"
  "$build/Examples/rgbd_odometry_tum" "$seq_dir/settings.yaml" "$seq_dir" "$seq_dir/associations.txt" \
    --descriptor orb --model "$model" --out "$out/odometry.txt" --overwrite
  eval_args+=(--est "$out/odometry.txt" --label odometry)
fi

step "5/5 evaluate (ATE after SE3 alignment, RPE per frame)"
"$build/tools/dfslam_eval" --gt "$seq_dir/groundtruth.txt" "${eval_args[@]}" \
  --align se3 --title "$sequence ($frames frames)" \
  --plot "$out/trajectories.png" --svg "$out/trajectories.svg" --json-out "$out/ate.json"
# The 3-D report of the ORB run (map, keyframes, trajectory coloured by ATE; docs/viewer.md).
"$build/tools/dfslam_report" --map "$out/orb.dfmap" --est "$out/orb.txt" \
  --gt "$seq_dir/groundtruth.txt" --title "$sequence ($frames frames), ORB" \
  --out "$out/report.html" --ply "$out/orb_map.ply"
echo
echo "plot: $out/trajectories.png   JSON: $out/ate.json   run summaries: $out/*.summary.json"
echo "3-D report (open in a browser): $out/report.html   map points: $out/orb_map.ply"
echo "quickstart took $(( $(date +%s) - start_time )) s"
