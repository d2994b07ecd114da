#!/usr/bin/env bash
# CTest benchmark.suite_merge (docs/benchmarks.md, "Scale-out"): the benchmark suite's merge does
# not depend on how the jobs were scheduled. The same small suite of deterministic jobs (a
# 20-frame rendered tum_handheld in RGB-D; the first 20 stereo frames of the real EuRoC slice and
# of KITTI 06 when ../shared/data is present, skipped with a note otherwise; ORB) runs
#   A: sequentially (--jobs 1, jobs handed out in list order), and
#   B: through GNU parallel's multi-host path (--sshloginfile with "2/:", the local host with two
#      slots) with the jobs handed out in reverse order,
# and the two reports (--no-times) must be byte-identical. The test also checks that the jobs
# really finished in a different order in B (else it would not test anything).
#
#   suite_merge_test.sh --build-dir DIR --work DIR
#
# Exit 77 (skipped) without GNU parallel, except under CI=true where that is a failure.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build=""
work=""
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "suite_merge_test.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
[ -n "$build" ] && [ -n "$work" ] || { echo "suite_merge_test.sh: --build-dir and --work are required" >&2; exit 2; }
if ! command -v parallel >/dev/null 2>&1; then
  if [ "${CI:-}" = true ]; then echo "FAIL: GNU parallel is not installed (scripts/install_deps.sh)"; exit 1; fi
  echo "SKIPPED: GNU parallel is not installed (scripts/install_deps.sh)"; exit 77
fi
rm -rf "$work"; mkdir -p "$work"
printf '2/:\n' > "$work/sshlogins.txt"
common=(--no-build --build-dir "$build" --sequences tum_handheld --frames 20 --sensors rgbd,stereo
        --descriptors orb --runs 0 --real euroc_v1_01_micro,kitti_06
        --render-dir "$work/render" --no-times --quiet)
bash "$root/scripts/benchmark_suite.sh" "${common[@]}" --jobs 1 --out "$work/sequential.md"
bash "$root/scripts/benchmark_suite.sh" "${common[@]}" --sshloginfile "$work/sshlogins.txt" \
  --job-order reverse --out "$work/hosts.md"

# Job ids in the order the jobs finished (GNU parallel appends a joblog line as each one ends).
finish_order() { awk -F'\t' '$1 ~ /^[0-9]+$/ {n = split($NF, w, " "); printf "%s ", w[n - 1]}' "$1"; }
order_a="$(finish_order "$work/sequential/joblog.tsv")"
order_b="$(finish_order "$work/hosts/joblog.tsv")"
echo "finish order, sequential: $order_a"
echo "finish order, 2 slots, reversed: $order_b"
if [ "$order_a" = "$order_b" ]; then
  echo "FAIL: the jobs finished in the same order both times; the test would not catch an order-dependent merge"
  exit 1
fi
if ! grep -q '| rendered | tum_handheld | rgbd | orb |' "$work/sequential.md"; then
  echo "FAIL: the report has no tum_handheld row:"; cat "$work/sequential.md"; exit 1
fi
if grep -q 'Failed jobs' "$work/sequential.md"; then
  echo "FAIL: jobs failed:"; cat "$work/sequential.md"; exit 1
fi
if ! cmp "$work/sequential.md" "$work/hosts.md"; then
  echo "FAIL: the merged reports differ:"; diff "$work/sequential.md" "$work/hosts.md" || true
  exit 1
fi
grep -q 'not run: its data' "$work/sequential.md" && echo "note: real sequences skipped (no ../shared/data)"
echo "PASS: byte-identical reports ($(wc -l < "$work/sequential.md") lines)"
