#!/usr/bin/env bash
# Measures the realism statistics of real EuRoC frames (FAST corner counts at thresholds 20 / 7
# and Sobel gradient-magnitude percentiles), with the same code the realism test uses, and prints
# them in the format of tests/data/realism_reference.txt. Run once; commit the numbers, never the
# images.
#   scripts/measure_realism_reference.sh [BUILD_DIR] [EUROC_CAM0_DATA_DIR]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$here/build}"
data="${2:-$here/../shared/data/euroc_v1_01_micro/mav0/cam0/data}"
tool="$build/tools/dfslam_synth"
[ -x "$tool" ] || { echo "no $tool: build the dfslam_synth_cli target first" >&2; exit 1; }
[ -d "$data" ] || { echo "no folder $data" >&2; exit 1; }
out="$("$tool" --stats "$data")"
count="$(echo "$out" | awk '$1 == "images" {print $2}')"
echo "# measured from $count images in $data"
# Each summary line: mean|min|max fast20 N fast7 N grad_p50 X grad_p90 X grad_p99 X mean X std X
echo "$out" | awk '
  $1 == "mean" || $1 == "min" || $1 == "max" {
    for (i = 2; i < NF; i += 2) v[$1, $i] = $(i + 1); keys = ""
  }
  END {
    split("fast20 fast7 grad_p50 grad_p90 grad_p99 mean std", k, " ")
    for (j = 1; j <= 7; ++j) printf "%s %s %s %s\n", k[j], v["mean", k[j]], v["min", k[j]], v["max", k[j]]
  }'
