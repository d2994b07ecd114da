#!/usr/bin/env bash
# CTest benchmark.suite_merge (docs/benchmarks.md, "Scale-out"): the benchmark suite's merge does
# not depend on how the jobs were scheduled. The same small suite of deterministic jobs (a
# 20-frame rendered tum_handheld in RGB-D and mono; the first 20 frames of the real EuRoC slice
# and of KITTI 06, stereo and mono, when ../shared/data is present, skipped with a note
# otherwise; ORB) runs
#   A: sequentially (--jobs 1, jobs handed out in list order),
#   B: through GNU parallel's multi-host path (--sshloginfile; ":" is the local host) with two
#      slots ("2/:"), two jobs at a time, and
#   C: the same path with one slot ("1/:") and the jobs handed out in reverse order, so that
#      they finish in exactly the reverse order,
# and the three reports (--no-times) must be byte-identical. The test also checks that the jobs
# finished in the reverse order in C (else it would not test anything): a merge that took the
# results in the order they finished would put the rows of each section in reverse order.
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
printf '2/:\n' > "$work/two_slots.txt"
printf '1/:\n' > "$work/one_slot.txt"
common=(--no-build --build-dir "$build" --sequences tum_handheld --frames 20 --sensors rgbd,mono,stereo
        --descriptors orb --runs 0 --real euroc_v1_01_micro,kitti_06
        --render-dir "$work/render" --no-times --quiet)
bash "$root/scripts/benchmark_suite.sh" "${common[@]}" --jobs 1 --out "$work/sequential.md"
bash "$root/scripts/benchmark_suite.sh" "${common[@]}" --sshloginfile "$work/two_slots.txt" \
  --out "$work/two_slots.md"
bash "$root/scripts/benchmark_suite.sh" "${common[@]}" --sshloginfile "$work/one_slot.txt" \
  --job-order reverse --out "$work/reversed.md"

# Job ids in the order the jobs finished (GNU parallel appends a joblog line as each one ends).
finish_order() { awk -F'\t' '$1 ~ /^[0-9]+$/ {n = split($NF, w, " "); printf "%s ", w[n - 1]}' "$1"; }
order_a="$(finish_order "$work/sequential/joblog.tsv")"
order_b="$(finish_order "$work/two_slots/joblog.tsv")"
order_c="$(finish_order "$work/reversed/joblog.tsv")"
echo "finish order, sequential: $order_a"
echo "finish order, ssh login 2/: : $order_b"
echo "finish order, ssh login 1/:, reversed: $order_c"
# The one render job (id 0) runs first, in its own phase; the run jobs after it must have
# finished in reverse.
runs_a="$(echo "${order_a#0 }" | xargs)"
runs_c="$(echo "${order_c#0 }" | xargs)"
if [ "$(echo "$runs_a" | tr ' ' '\n' | tac | xargs)" != "$runs_c" ] || [ "$runs_a" = "$runs_c" ]; then
  echo "FAIL: the run jobs of C did not finish in the reverse order of A ($runs_c vs $runs_a);"
  echo "the test would not catch an order-dependent merge"
  exit 1
fi
if ! grep -q '| rendered | tum_handheld | rgbd | orb |' "$work/sequential.md"; then
  echo "FAIL: the report has no tum_handheld row:"; cat "$work/sequential.md"; exit 1
fi
if grep -q 'Failed jobs' "$work/sequential.md"; then
  echo "FAIL: jobs failed:"; cat "$work/sequential.md"; exit 1
fi
for other in two_slots reversed; do
  if ! cmp "$work/sequential.md" "$work/$other.md"; then
    echo "FAIL: the merged reports differ ($other):"; diff "$work/sequential.md" "$work/$other.md" || true
    exit 1
  fi
done
grep -q 'not run: its data' "$work/sequential.md" && echo "note: real sequences skipped (no ../shared/data)"
echo "PASS: byte-identical reports ($(wc -l < "$work/sequential.md") lines)"
