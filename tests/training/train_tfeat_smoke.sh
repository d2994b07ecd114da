#!/usr/bin/env bash
# CTest training.train_tfeat_smoke (tests/CMakeLists.txt): the TFeat training pipeline
# (dfslam_make_patches -> scripts/train_tfeat.py -> ONNX -> OpenCV DNN / C++ checks) end to end
# on a tiny procedural dataset. The checks are in train_tfeat_smoke.py; this wrapper only makes
# the test SKIP (exit 77) when there is no /usr/bin/python3 (the Python modules are checked
# there).
#   train_tfeat_smoke.sh --make-patches PATH --check-tool PATH [--keep DIR]
set -euo pipefail
python=/usr/bin/python3
if [ ! -x "$python" ]; then
  echo "SKIP: $python not found (install the training dependencies:" \
       "bash scripts/install_deps.sh --training)"
  exit 77
fi
exec "$python" "$(dirname "${BASH_SOURCE[0]}")/train_tfeat_smoke.py" "$@"
