#!/usr/bin/env bash
# The benchmark suite (docs/benchmarks.md): every real sequence of ../shared/data and every
# rendered sequence of `dfslam_synth --list`, with each sensor it supports and both descriptors,
# N threaded runs (fed in real time) plus one deterministic run per configuration, evaluated
# against the ground truth; optionally a sweep of ORBextractor.nFeatures. The work is a list of
# independent jobs (render, run + evaluate) run with GNU parallel, on this machine or on several,
# followed by a deterministic merge into results/benchmark_suite.md (and .json).
#
#   scripts/benchmark_suite.sh [options]
#
# what runs:
#   --real LIST          real sequences (default all whose data exists: tum_fr1_rpy_gray,
#                        kitti_06, kitti_01, euroc_v1_01_micro; absent ones are skipped with a note)
#   --no-real            no real sequence
#   --real-only          no rendered sequence
#   --sequences A,B      rendered sequences (default all of dfslam_synth --list)
#   --frames N           frame cap: rendered sequences are rendered with N frames, real ones
#                        run their first N frames (default: whole sequences)
#   --descriptors LIST   orb,tfeat (default both)
#   --sensors LIST       any of rgbd,mono,stereo (default all; each sequence runs those it supports)
#   --runs N             threaded runs per configuration (default 5), besides the deterministic one
#   --no-deterministic   no deterministic run
#   --realtime MODE      pacing of the threaded runs: wait (default: frames fed at the dataset's
#                        timestamps, late frames counted), drop (late frames dropped), off
#   --sweep-features L   also run the real sequences with ORBextractor.nFeatures set to each of
#                        L (e.g. 300,500,700,1000,1500) through a copy of the settings file
#   --sweep-runs N       threaded runs per sweep point (default 0: the deterministic run only)
#   --sweep-only         only the sweep
# how it runs:
#   --jobs N             job slots on this machine (default 1: one job at a time)
#   --sshloginfile FILE  run the jobs on the hosts of FILE (GNU parallel's format: "[N/]host"
#                        per line, ":" is this machine). Every host needs the same checkout at the
#                        same path on a shared file system, built (the same build folder), with
#                        GNU parallel's ssh access and python3; results come back through that
#                        file system (each job writes only its own folder)
#   --out FILE.md        report (default results/benchmark_suite.md; FILE.json and the sweep
#                        plots FILE_sweep_{ate,time}.{png,svg} beside it)
#   --work DIR           per-job files (default: the report path without .md)
#   --render-dir DIR     rendered sequences (default data/benchmark; reused when present)
#   --build-dir DIR      binaries (default $DFSLAM_BUILD_DIR or build)
#   --no-build           use the binaries already built (default: build them first)
#   --no-times           leave the date, load, wall time and every timing out of the report, so
#                        that suites of deterministic jobs give byte-identical reports
#   --quiet              no report on stdout at the end
#   --resume             run only the jobs of WORK that have no result yet (an interrupted suite:
#                        same options), then merge them all
#   --job-order ORDER    order the jobs are handed out in: list (default), reverse, interleave
#                        (every deterministic run, then run 1 of every configuration, ...); the
#                        report's order does not depend on it
#   --merge-only WORK    only merge the job results already in WORK (an earlier, interrupted or
#                        still running suite; jobs without a result are listed as missing)
#   -h, --help           this text
#
# Shows "[done/total elapsed, ~left] JOB <id> <key>: <status>, ATE, poses, ..." per finished job.
# Environment: DFSLAM_SHARED_DATA (default ../shared/data beside the checkout), DFSLAM_JOBS (build
# jobs, default nproc).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
args=()
do_build=1
build="${DFSLAM_BUILD_DIR:-$root/build}"
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) do_build=0; shift ;;
    --build-dir) build="$2"; args+=("$1" "$2"); shift 2 ;;
    -h|--help) exec /usr/bin/python3 "$root/scripts/benchmark/suite.py" --help ;;
    *) args+=("$1"); shift ;;
  esac
done

# The checkout the run starts from (before building), for the report.
commit="$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)"
if [ -n "$(git -C "$root" status --porcelain --untracked-files=no 2>/dev/null | head -1)" ]; then
  commit="$commit (with uncommitted changes)"
fi
[ "$do_build" = 0 ] && commit="$commit; binaries not rebuilt (--no-build)"

if [ "$do_build" = 1 ]; then
  generator=()
  if command -v ninja >/dev/null 2>&1 && [ ! -f "$build/Makefile" ]; then generator=(-G Ninja); fi
  cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$build" --parallel "${DFSLAM_JOBS:-$(nproc)}" --target dfslam_synth_cli \
    dfslam_eval_cli rgbd_tum mono_tum stereo_euroc mono_euroc stereo_kitti mono_kitti
fi
DFSLAM_SUITE_COMMIT="$commit" exec /usr/bin/python3 "$root/scripts/benchmark/suite.py" \
  --build-dir "$build" "${args[@]+"${args[@]}"}"
