#!/usr/bin/env bash
# The main job, from a fresh Debian 12 machine: install dependencies, build, render the default
# sequence, estimate its trajectory with ORB and with TFeat, and evaluate both against the
# ground truth (ATE table on stdout, trajectory plot as PNG and SVG).
#
#   scripts/quickstart.sh [--sequence NAME] [--frames N]
#
# Outputs: data/quickstart/<sequence>/ (the rendered sequence, reused when present) and
# results/quickstart/ (trajectories, plot, JSON). Both folders are git-ignored.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sequence="tum_handheld"
frames=""
while [ $# -gt 0 ]; do
  case "$1" in
    --sequence) sequence="$2"; shift 2 ;;
    --frames) frames="$2"; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "quickstart.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done

step() { printf '\n== %s\n' "$*"; }

step "1/5 dependencies (Debian packages)"
bash "$root/scripts/install_deps.sh"

step "2/5 build (Release)"
build="${DFSLAM_BUILD_DIR:-$root/build}"
generator=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$build/Makefile" ]; then generator=(-G Ninja); fi
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --parallel "$(nproc)" --target dfslam_synth_cli dfslam_eval_cli rgbd_odometry_tum

seq_dir="$root/data/quickstart/$sequence"
out="$root/results/quickstart"
mkdir -p "$out"

step "3/5 render '$sequence' (ground truth included)"
if [ -f "$seq_dir/associations.txt" ] && [ -f "$seq_dir/groundtruth.txt" ]; then
  echo "reusing $seq_dir"
else
  synth_args=(--sequence "$sequence" --out "$seq_dir" --layout tum)
  [ -n "$frames" ] && synth_args+=(--frames "$frames")
  "$build/tools/dfslam_synth" "${synth_args[@]}"
fi

model="$root/models/tfeat.onnx"
if [ ! -f "$model" ]; then
  model="$root/models/tfeat_random.onnx"
  echo "NOTE: models/tfeat.onnx (the trained model) is not in this checkout yet;"
  echo "      TFeat runs with the random-weight test model, so its numbers mean nothing."
fi

step "4/5 estimate the trajectory with ORB and with TFeat"
for d in orb tfeat; do
  "$build/Examples/rgbd_odometry_tum" "$seq_dir/settings.yaml" "$seq_dir" "$seq_dir/associations.txt" \
    --descriptor "$d" --model "$model" --out "$out/$d.txt" --overwrite
done

step "5/5 evaluate (ATE after SE3 alignment, RPE per frame)"
"$build/tools/dfslam_eval" --gt "$seq_dir/groundtruth.txt" \
  --est "$out/orb.txt" --label ORB --est "$out/tfeat.txt" --label TFeat \
  --align se3 --plot "$out/trajectories.png" --svg "$out/trajectories.svg" --json-out "$out/ate.json"
echo
echo "plot: $out/trajectories.png   JSON: $out/ate.json"
