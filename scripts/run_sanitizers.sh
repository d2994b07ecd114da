#!/usr/bin/env bash
# ThreadSanitizer checks of the threaded SLAM (docs/sanitizers.md): builds the TSan configuration
# (-DDFSLAM_SANITIZE=thread, RelWithDebInfo) and runs the threaded tests of the mapping, loop and
# system modules and threaded example runs of the rendered suite (RGB-D, stereo, monocular; ORB
# and TFeat; loop closing on), plus dfslam_loop_benchmark --threaded (a detected loop with its
# global BA). Prints one line per run (exit status, TSan reports, seconds) and a PASS / FAIL
# summary; exits 0 only when every run exited 0 with no TSan report. Benchmark-style: slow (TSan
# runs 5-15x slower), not part of CI.
#
#   scripts/run_sanitizers.sh [options]
#
#   --build-dir DIR     TSan build folder (default build-tsan)
#   --no-build          use the binaries already built there
#   --orb-frames N      frame cap of the ORB example runs (default 150)
#   --tfeat-frames N    frame cap of the TFeat example runs (default 40)
#   --timeout S         per-run limit in seconds; a run past it counts as a deadlock (default 900)
#   --only LIST         comma-separated run-name substrings to run (default: all)
#   --quick             tests only (no example runs, no loop benchmark)
#   --logs DIR          per-run logs (default results/sanitizers/)
#
# Environment: DFSLAM_JOBS (build jobs, default 2), CCACHE_DIR (passed through), TSAN_OPTIONS
# (default "halt_on_error=0 second_deadlock_stack=1 history_size=4"; suppressions=tsan.supp is
# always added). Rendered sequences come from data/benchmark/<seq>_default (rendered with
# dfslam_synth when absent).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-tsan"
do_build=1
orb_frames=150
tfeat_frames=40
timeout_s=900
only=""
quick=0
logs="$root/results/sanitizers"
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build="$(realpath -m "$2")"; shift 2 ;;
    --no-build) do_build=0; shift ;;
    --orb-frames) orb_frames="$2"; shift 2 ;;
    --tfeat-frames) tfeat_frames="$2"; shift 2 ;;
    --timeout) timeout_s="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    --quick) quick=1; shift ;;
    --logs) logs="$(realpath -m "$2")"; shift 2 ;;
    -h|--help) sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "run_sanitizers.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done

# dfslam_synth_cli makes the dfslam_synth binary (only used when a sequence must be rendered).
targets=(dfslam_mapping_test dfslam_loop_test dfslam_system_test rgbd_tum stereo_euroc mono_tum
         dfslam_synth_cli dfslam_loop_benchmark)
binaries=(dfslam_mapping_test dfslam_loop_test dfslam_system_test rgbd_tum stereo_euroc mono_tum
          dfslam_loop_benchmark)
if [ "$do_build" = 1 ]; then
  echo "== configuring and building the TSan configuration in $build"
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDFSLAM_SANITIZE=thread \
    $(command -v ccache >/dev/null && echo -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
      -DCMAKE_C_COMPILER_LAUNCHER=ccache) >/dev/null || { echo "FAIL: configure"; exit 1; }
  ninja -C "$build" -j "${DFSLAM_JOBS:-2}" "${targets[@]}" || { echo "FAIL: build"; exit 1; }
fi
for t in "${binaries[@]}"; do
  [ -n "$(find "$build" -name "$t" -type f -perm -u+x -print -quit)" ] ||
    { echo "FAIL: $t is not built in $build"; exit 1; }
done
bin() { find "$build" -name "$1" -type f -perm -u+x -print -quit; }

export TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=0 second_deadlock_stack=1 history_size=4} suppressions=$root/tsan.supp"
mkdir -p "$logs"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
results=()
total_reports=0
failed=0

# run NAME COMMAND...: runs under the timeout, logs to $logs/NAME.log, records the result.
run() {
  local name="$1"; shift
  if [ -n "$only" ]; then
    local keep=0 o
    for o in ${only//,/ }; do [[ "$name" == *"$o"* ]] && keep=1; done
    [ "$keep" = 1 ] || return 0
  fi
  local log="$logs/$name.log" start end rc reports
  echo "== $name: $*" >&2
  start=$(date +%s)
  (cd "$work" && timeout --signal=TERM --kill-after=30 "$timeout_s" "$@") >"$log" 2>&1
  rc=$?
  end=$(date +%s)
  reports=$(grep -c '^WARNING: ThreadSanitizer:' "$log")
  local verdict=ok
  if [ "$rc" = 124 ] || [ "$rc" = 137 ]; then verdict="TIMEOUT (deadlock?)"
  elif [ "$rc" != 0 ] || [ "$reports" != 0 ]; then verdict=FAIL; fi
  [ "$verdict" = ok ] || failed=$((failed + 1))
  total_reports=$((total_reports + reports))
  results+=("$(printf '%-34s rc=%-3s tsan_reports=%-3s %5ss  %s' "$name" "$rc" "$reports" \
    $((end - start)) "$verdict")")
  echo "   rc=$rc tsan_reports=$reports $((end - start)) s ($log)" >&2
}

# Threaded tests (the deterministic ones exercise no threads).
run mapping_test "$(bin dfslam_mapping_test)" --gtest_filter='*Threaded*:*StopOwner*'
run loop_test "$(bin dfslam_loop_test)" --gtest_filter='LoopCloserThreaded*:LoopStopOwners*'
run system_test "$(bin dfslam_system_test)" \
  --gtest_filter='*Threaded*:*SavingWhileThreads*:*Destructor*:*Overrides*'

if [ "$quick" = 0 ]; then
  seq_dir() {  # seq_dir NAME: data/benchmark/NAME_default, rendered when absent
    local d="$root/data/benchmark/$1_default"
    if [ ! -d "$d" ]; then
      "$(bin dfslam_synth)" --sequence "$1" --out "$d" >/dev/null 2>&1 ||
        { echo "cannot render $1" >&2; return 1; }
    fi
    echo "$d"
  }
  ex() {  # ex EXAMPLE SEQUENCE DESCRIPTOR FRAMES [ASSOCIATIONS]: one threaded example run
    local example="$1" seq="$2" desc="$3" frames="$4" d
    d="$(seq_dir "$seq")" || return 0
    local voc="$root/Vocabulary/$desc.dfvoc"
    local extra=()
    [ "$desc" = tfeat ] && extra=(--model "$root/models/tfeat.onnx")
    # TUM layout: SEQUENCE holds rgb/ (and depth/); EuRoC layout: SEQUENCE holds mav0/.
    run "${example}_${seq}_${desc}" "$(bin "$example")" "$voc" "$d/settings.yaml" "$d" \
      --descriptor "$desc" "${extra[@]}" --max-frames "$frames" \
      --output "$work/${example}_${seq}_${desc}.txt" --overwrite --progress 0
  }
  for desc in orb tfeat; do
    frames=$orb_frames
    [ "$desc" = tfeat ] && frames=$tfeat_frames
    for seq in tum_handheld tum_loop tum_illumination; do ex rgbd_tum "$seq" "$desc" "$frames"; done
    for seq in euroc_loop euroc_corridor; do ex stereo_euroc "$seq" "$desc" "$frames"; done
    ex mono_tum tum_handheld "$desc" "$frames"
  done
  # A detected loop with its global BA, threaded (ORB; the rendered tum_loop closing its ellipse
  # at 60%, every 2nd frame, as tests/loop/loop_rendered_test.cc: the suite's own 90% revisit is
  # too short for detection). Loop closing on and off, 225 frames each.
  run loop_benchmark_tum_loop_orb "$(bin dfslam_loop_benchmark)" --sequence tum_loop \
    --descriptor orb --threaded --loop-fraction 0.6 --step 2 --source-dir "$root"
  # The same with TFeat, every 3rd frame (150 frames each).
  run loop_benchmark_tum_loop_tfeat "$(bin dfslam_loop_benchmark)" --sequence tum_loop \
    --descriptor tfeat --threaded --loop-fraction 0.6 --step 3 --source-dir "$root"
fi

echo
echo "== ThreadSanitizer summary ($build)"
for line in "${results[@]}"; do echo "  $line"; done
echo "  runs: ${#results[@]}, failed: $failed, TSan reports: $total_reports (logs: $logs)"
if [ "$failed" = 0 ] && [ "${#results[@]}" -gt 0 ]; then
  echo "PASS"
  exit 0
fi
echo "FAIL"
exit 1
