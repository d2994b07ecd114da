#!/usr/bin/env bash
# Installs every build and test dependency of dfslam from Debian 12 packages.
# Idempotent and non-interactive: packages already present are skipped, and apt is only
# called when something is missing.
#
#   scripts/install_deps.sh             build + test dependencies
#   scripts/install_deps.sh --training  also Python/PyTorch for scripts/train_tfeat.py
#   scripts/install_deps.sh --sanitizers  also clang-14, libFuzzer, lld and ccache for the
#                                         ASan + UBSan build and the fuzz targets (docs/sanitizers.md)
#   scripts/install_deps.sh --onednn    also Debian's oneDNN 2.6 (libdnnl-dev) for the optional
#                                       tools/dfslam_bench_onednn (docs/features.md); not used by CI
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev libceres-dev libsuitesparse-dev libflann-dev
  libgoogle-glog-dev libgflags-dev libgtest-dev libgmock-dev
  opencv-doc   # real image pairs with ground-truth homographies (graf1/graf3) for dfslam_descbench
  # Live viewer and dfslam_report (docs/viewer.md); the browser test drives Chromium.
  libcpp-httplib-dev libjs-three chromium chromium-driver python3-selenium
  # scripts/benchmark_suite.sh runs its jobs with GNU parallel (one host or several); its plots
  # and merge use Debian's python3 with matplotlib.
  parallel python3-matplotlib
)
training_packages=(python3 python3-numpy python3-torch python3-onnx python3-opencv)
sanitizer_packages=(clang-14 libclang-rt-14-dev libfuzzer-14-dev lld ccache)
onednn_packages=(libdnnl-dev)

for arg in "$@"; do
  case "$arg" in
    --training) packages+=("${training_packages[@]}") ;;
    --sanitizers) packages+=("${sanitizer_packages[@]}") ;;
    --onednn) packages+=("${onednn_packages[@]}") ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "install_deps.sh: unknown option '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps.sh: all ${#packages[@]} packages already installed"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
echo "install_deps.sh: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install_deps.sh: done"
