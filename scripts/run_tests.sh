#!/usr/bin/env bash
# Builds dfslam (Release) and runs the whole test suite with CTest.
#   scripts/run_tests.sh [extra ctest arguments]
# Environment: DFSLAM_BUILD_DIR (default: build), DFSLAM_JOBS (default: number of cores).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DFSLAM_BUILD_DIR:-$root/build}"
jobs="${DFSLAM_JOBS:-$(nproc)}"

generator=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$build/Makefile" ]; then generator=(-G Ninja); fi
# ccache (installed by install_deps.sh --sanitizers) makes rebuilds of an unchanged tree cheap.
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DDFSLAM_BUILD_TESTS=ON \
  "${launcher[@]}"
cmake --build "$build" --parallel "$jobs"
cd "$build"
ctest --output-on-failure --parallel "$jobs" "$@"
