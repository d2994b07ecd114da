#!/usr/bin/env bash
# The CI sanitizer stage (docs/sanitizers.md, "AddressSanitizer + UBSan in CI"): one configure
# and one build of the combined configuration (clang-14, -DDFSLAM_SANITIZE=address,undefined,
# UBSan without recovery, -DDFSLAM_FUZZ=ON, ccache when installed) serves both parts:
#   1. the test suite under ASan + UBSan (CTest; a test with any sanitizer report fails);
#   2. every fuzz target for --fuzz-seconds on its corpus (scripts/fuzz.sh --no-build).
#
#   scripts/run_sanitized_tests.sh [options] [extra ctest arguments]
#
#   --build-dir DIR     build folder (default build-asan)
#   --fuzz-seconds N    seconds per fuzz target (default 15; 0 skips the fuzz smoke)
#   --no-build          use the binaries already built there
#   --all-labels        run every test, also the labels left out by default (see below)
#
# By default the labels in SLOW_LABELS below are left out (docs/sanitizers.md, "Test selection":
# the whole-system runs on rendered sequences: system, loop and regression, which alone would
# take longer under ASan than the rest of .ci/run together, and regression's 300 s timeouts are
# for a Release build; and slow_accuracy, the 8 slowest accuracy tests of other labels, a third
# of the remaining test time); everything else runs. This is what .ci/run calls.
# Environment: DFSLAM_JOBS (build and ctest jobs, default: number of cores).
# Extra arguments go to ctest, e.g. -R 'TwoView' or -L '^geometry$'.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-asan"
fuzz_seconds=15
do_build=1
all_labels=0
ctest_args=()
# Left out by default (docs/sanitizers.md, "Test selection"), a ctest -LE regex.
SLOW_LABELS='^(system|loop|regression|slow_accuracy)$'
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build="$(realpath -m "$2")"; shift 2 ;;
    --fuzz-seconds) fuzz_seconds="$2"; shift 2 ;;
    --no-build) do_build=0; shift ;;
    --all-labels) all_labels=1; shift ;;
    -h|--help) sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) ctest_args+=("$1"); shift ;;
  esac
done
jobs="${DFSLAM_JOBS:-$(nproc)}"
stage_start=$(date +%s)

if [ "$do_build" = 1 ]; then
  start=$(date +%s)
  # -O1: the usual sanitizer level, and much quicker to compile than the Release -O3.
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDFSLAM_BUILD_TESTS=ON \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
    -DCMAKE_CXX_FLAGS=-gline-tables-only -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" \
    -DCMAKE_C_FLAGS_RELEASE="-O1 -DNDEBUG" -DCMAKE_EXE_LINKER_FLAGS=-fuse-ld=lld \
    -DDFSLAM_SANITIZE=address,undefined -DDFSLAM_FUZZ=ON \
    $(command -v ccache >/dev/null && echo -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
      -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  cmake --build "$build" --parallel "$jobs"
  echo "run_sanitized_tests.sh: build $(( $(date +%s) - start )) s"
fi

# detect_leaks: LeakSanitizer runs at each test's exit. UBSan aborts at the first report (the
# build has -fno-sanitize-recover=undefined; halt_on_error covers what is recoverable anyway).
export ASAN_OPTIONS="detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=0:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
# Every test of the selected labels runs: the accuracy tests once left out here failed in the
# clang build because of test scenes drawn with an unspecified argument evaluation order (fixed),
# and install.find_package builds its consumer with this build's -fsanitize flags.
label_args=()
[ "$all_labels" = 1 ] || label_args=(-LE "$SLOW_LABELS")
start=$(date +%s)
(cd "$build" && ctest --output-on-failure --parallel "$jobs" --timeout 1500 "${label_args[@]}" \
  "${ctest_args[@]}")
echo "run_sanitized_tests.sh: sanitized ctest $(( $(date +%s) - start )) s"

if [ "$fuzz_seconds" != 0 ]; then
  start=$(date +%s)
  bash "$root/scripts/fuzz.sh" --no-build --build-dir "$build" --seconds "$fuzz_seconds"
  echo "run_sanitized_tests.sh: fuzz smoke $(( $(date +%s) - start )) s"
fi
echo "run_sanitized_tests.sh: PASS, whole stage $(( $(date +%s) - stage_start )) s"
