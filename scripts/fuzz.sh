#!/usr/bin/env bash
# Runs the libFuzzer harnesses of dfslam's file readers (fuzz/, docs/sanitizers.md "Fuzzing")
# under AddressSanitizer + UndefinedBehaviorSanitizer. Configures and builds the combined
# sanitizer + fuzz configuration (clang-14, -DDFSLAM_SANITIZE=address,undefined -DDFSLAM_FUZZ=ON)
# unless --no-build, assembles each target's corpus (fuzz/corpus/<target>, the generated seeds
# of dfslam_fuzz_seeds and shipped files, copied in again before every run) in
# BUILD/fuzz/corpus/<target>, and runs every target for --seconds on it. New coverage stays in
# that corpus (a later run continues from it);
# findings go to BUILD/fuzz/artifacts/<target>/. The reproducers of fixed findings
# (fuzz/regressions/<target>/) are replayed first. Prints one line per target (executions,
# edge coverage "cov", features "ft", the execution at which cov last grew, corpus size,
# seconds, result) and PASS / FAIL; exits 0 only with no finding.
#
#   scripts/fuzz.sh [options] [TARGET...]     (default: every target)
#
#   --seconds N       run time per target (default 60)
#   --build-dir DIR   build folder (default build-asan, shared with the sanitized test suite)
#   --no-build        use the binaries already built there
#   --fresh           start each corpus again from the seeds (drops what earlier runs found)
#   --list            print the target names and exit
#
# Targets: vocabulary map onnx settings trajectory dataset_index hpatches patch_dataset image.
# Environment: DFSLAM_JOBS (build jobs, default 2), ASAN_OPTIONS / UBSAN_OPTIONS (added to the
# defaults below), FUZZ_RSS_MB (libFuzzer -rss_limit_mb, default 2048: a larger peak is an
# out-of-memory finding), FUZZ_TIMEOUT_S (-timeout per input, default 10: longer is a hang).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-asan"
seconds=60
do_build=1
fresh=0
all_targets=(vocabulary map onnx settings trajectory dataset_index hpatches patch_dataset image)
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --build-dir) build="$(realpath -m "$2")"; shift 2 ;;
    --no-build) do_build=0; shift ;;
    --fresh) fresh=1; shift ;;
    --list) printf '%s\n' "${all_targets[@]}"; exit 0 ;;
    -h|--help) sed -n '2,25p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "fuzz.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
    *) [[ " ${all_targets[*]} " == *" $1 "* ]] ||
         { echo "fuzz.sh: unknown target '$1' (try --list)" >&2; exit 2; }
       targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=("${all_targets[@]}")

if [ "$do_build" = 1 ]; then
  echo "== configuring and building the fuzz targets in $build"
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDFSLAM_BUILD_TESTS=ON \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
    -DCMAKE_CXX_FLAGS=-gline-tables-only -DCMAKE_EXE_LINKER_FLAGS=-fuse-ld=lld \
    -DDFSLAM_SANITIZE=address,undefined -DDFSLAM_FUZZ=ON \
    $(command -v ccache >/dev/null && echo -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
      -DCMAKE_C_COMPILER_LAUNCHER=ccache) >/dev/null || { echo "FAIL: configure"; exit 1; }
  ninja -C "$build" -j "${DFSLAM_JOBS:-2}" dfslam_fuzz_seeds \
    $(printf 'dfslam_fuzz_%s ' "${targets[@]}") || { echo "FAIL: build"; exit 1; }
fi
bin="$build/fuzz"
for t in "${targets[@]}"; do
  [ -x "$bin/dfslam_fuzz_$t" ] || { echo "FAIL: $bin/dfslam_fuzz_$t is not built"; exit 1; }
done

# Corpora: committed text seeds, generated binary seeds, shipped example files.
work="$build/fuzz"
seeds="$work/generated_seeds"
rm -rf "$seeds"
"$bin/dfslam_fuzz_seeds" "$seeds" || { echo "FAIL: dfslam_fuzz_seeds"; exit 1; }
# Run before every run, also on a corpus kept from earlier runs: the generated seeds follow the
# current formats (a .dfmap seed carries the tiny vocabulary's hash and the map version), and
# entries an earlier build wrote may all be refused at the header now. Adding only to a new corpus
# once left the map target on 1,081 stale entries refused at the vocabulary check (cov 338).
corpus_init() {  # corpus_init TARGET DIR
  local t="$1" dir="$2" f
  mkdir -p "$dir"
  [ -d "$root/fuzz/corpus/$t" ] && cp "$root/fuzz/corpus/$t"/* "$dir"/
  [ -d "$seeds/$t" ] && cp "$seeds/$t"/* "$dir"/
  if [ "$t" = settings ]; then  # the shipped settings, each asked for as every sensor
    for f in "$root"/Examples/*/*.yaml; do
      for s in 0 1 2 3; do
        { printf '%s' "$s"; cat "$f"; } >"$dir/$(basename "$(dirname "$f")")_$(basename "$f")_$s"
      done
    done
  fi
}

export ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
results=()
failed=0
for t in "${targets[@]}"; do
  corpus="$work/corpus/$t"
  artifacts="$work/artifacts/$t"
  [ "$fresh" = 1 ] && rm -rf "$corpus"
  corpus_init "$t" "$corpus"
  mkdir -p "$artifacts"
  log="$work/$t.log"
  dict=()
  [ -f "$root/fuzz/dict/$t.dict" ] && dict=(-dict="$root/fuzz/dict/$t.dict")
  # Reproducers of fixed findings (fuzz/regressions/<target>/) must stay fixed.
  if [ -d "$root/fuzz/regressions/$t" ] &&
     ! "$bin/dfslam_fuzz_$t" "$root/fuzz/regressions/$t"/* >"$work/$t.regressions.log" 2>&1; then
    results+=("$(printf '%-14s FAIL: a fixed reproducer fails again (see %s)' "$t" \
      "$work/$t.regressions.log")")
    failed=$((failed + 1))
    continue
  fi
  echo "== $t: ${seconds}s on $(ls "$corpus" | wc -l) inputs" >&2
  start=$(date +%s)
  # -max_len 65536: the binary seeds are a few kB; larger inputs only slow every execution.
  "$bin/dfslam_fuzz_$t" "$corpus" "${dict[@]}" -max_total_time="$seconds" -max_len=65536 \
    -rss_limit_mb="${FUZZ_RSS_MB:-2048}" -malloc_limit_mb="${FUZZ_RSS_MB:-2048}" \
    -timeout="${FUZZ_TIMEOUT_S:-10}" -print_final_stats=1 -artifact_prefix="$artifacts/" \
    >"$log" 2>&1
  rc=$?
  end=$(date +%s)
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' <<<"$last" | grep -o '[0-9]*')
  ft=$(grep -o 'ft: [0-9]*' <<<"$last" | grep -o '[0-9]*')
  # The execution at which the edge coverage last grew (a plateau: far below execs).
  cov_at=$(awk '/^#[0-9]+/ { n = substr($1, 2); for (i = 1; i < NF; ++i) if ($i == "cov:" && $(i + 1) > c) { c = $(i + 1); at = n } } END { print at }' "$log")
  verdict=ok
  if [ "$rc" != 0 ] || [ -n "$(ls -A "$artifacts")" ]; then verdict="FAIL (see $log)"; failed=$((failed + 1)); fi
  results+=("$(printf '%-14s execs=%-9s cov=%-6s ft=%-6s cov_last_grew_at=%-9s corpus=%-6s %5ss  %s' \
    "$t" "${execs:-?}" "${cov:-?}" "${ft:-?}" "${cov_at:-?}" "$(ls "$corpus" | wc -l)" \
    $((end - start)) "$verdict")")
done

# The shipped models are larger than -max_len: each is run once as a single input.
if [[ " ${targets[*]} " == *" onnx "* ]]; then
  if ! "$bin/dfslam_fuzz_onnx" "$root"/models/*.onnx >"$work/onnx_shipped.log" 2>&1; then
    results+=("onnx (shipped models/*.onnx)  FAIL (see $work/onnx_shipped.log)")
    failed=$((failed + 1))
  fi
fi

echo
echo "== fuzz summary ($build, ${seconds}s per target)"
for line in "${results[@]}"; do echo "  $line"; done
if [ "$failed" = 0 ]; then echo "PASS"; exit 0; fi
echo "FAIL: $failed target(s) with findings (artifacts in $work/artifacts/)"
exit 1
