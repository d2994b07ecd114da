#!/usr/bin/env bash
# Reproduces the shipped bag-of-words vocabularies Vocabulary/orb.dfvoc and Vocabulary/tfeat.dfvoc
# (cards: Vocabulary/README.md) and measures their place recognition on the evaluation loops.
#
# Steps (each skipped when its output exists, so a re-run only does what is missing):
#   1. the training photographs (scripts/fetch_training_images.sh: Debian-packaged photographs,
#      sha256-verified);
#   2. the rendered training frames: five suite sequences with seeds 31-35 (dfslam_synth), rendered
#      at a low frame rate so that every frame is used; never the evaluation seeds below;
#   3. the trees (dfslam_train_vocabulary, seed 1);
#   4. with --evaluate: the evaluation loops (seeds 101, 102, 104: no vocabulary is trained on them)
#      and dfslam_train_vocabulary --evaluate on each.
#
# Usage: scripts/train_vocabularies.sh [--build DIR] [--data DIR] [--out DIR] [--only orb|tfeat]
#                                      [--evaluate] [--overwrite]
set -euo pipefail

script_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "${script_dir}/.." && pwd)"
build="${root}/build"
data="${HOME}/.cache/dfslam/vocabulary_data"
out="${root}/Vocabulary"
only=""
evaluate=0
overwrite=()

usage() {
  cat <<EOF
Usage: $0 [options]

Trains Vocabulary/orb.dfvoc and Vocabulary/tfeat.dfvoc exactly as shipped (Vocabulary/README.md).

Options:
  --build DIR     build folder with tools/dfslam_synth and tools/dfslam_train_vocabulary
                  (default: ${root}/build)
  --data DIR      where photographs and rendered frames go (default: \$HOME/.cache/dfslam/
                  vocabulary_data; the photographs themselves: \$HOME/.cache/dfslam/training_images)
  --out DIR       where the vocabularies are written (default: ${root}/Vocabulary)
  --only orb|tfeat  train only one of them
  --evaluate      also render the evaluation loops and measure place recognition
  --overwrite     replace existing vocabularies (default: refuse, and skip that vocabulary)
  -h, --help      this text

Measured on the shared 2-core development machine (nice -n 10, load average 10-20): rendering
~3 min, TFeat ~23 min (extraction 12.5, clustering 10.5), ORB ~6 min; --evaluate adds ~10 min for
the renders (the blurred loop is slow) and ~10 min for TFeat's extraction. Idle cores are faster.
EOF
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --data) data="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    --evaluate) evaluate=1; shift ;;
    --overwrite) overwrite=(--overwrite); shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "$0: unknown option '$1' (see --help)" >&2; exit 1 ;;
  esac
done
if [[ -n "${only}" && "${only}" != orb && "${only}" != tfeat ]]; then
  echo "$0: --only must be orb or tfeat, got '${only}'" >&2; exit 1
fi

synth="${build}/tools/dfslam_synth"
trainer="${build}/tools/dfslam_train_vocabulary"
for tool in "${synth}" "${trainer}"; do
  if [[ ! -x "${tool}" ]]; then
    echo "$0: ${tool} not found: build it first (ninja -C ${build} dfslam_synth_cli dfslam_train_vocabulary)" >&2
    exit 1
  fi
done

photos="${HOME}/.cache/dfslam/training_images"
"${script_dir}/fetch_training_images.sh" --out "${photos}"

mkdir -p "${data}"
# render NAME SEQUENCE SEED FRAMES RATE [extra dfslam_synth options]
render() {
  local name="$1" sequence="$2" seed="$3" frames="$4" rate="$5"
  shift 5
  if [[ -e "${data}/${name}/settings.yaml" ]]; then return; fi
  rm -rf "${data}/${name}"
  "${synth}" --sequence "${sequence}" --seed "${seed}" --frames "${frames}" --rate "${rate}" \
    "$@" --out "${data}/${name}"
}
# Training frames: the whole trajectory of each sequence at 4-6 Hz (every frame used).
render train_tum_handheld_s31 tum_handheld 31 60 6
render train_euroc_corridor_s32 euroc_corridor 32 80 4
render train_euroc_loop_s33 euroc_loop 33 80 4
render train_tum_loop_s34 tum_loop 34 90 6
render train_tum_illumination_s35 tum_illumination 35 60 6

rendered=(--tum "${data}/train_tum_handheld_s31" --tum "${data}/train_tum_loop_s34"
          --tum "${data}/train_tum_illumination_s35" --euroc "${data}/train_euroc_corridor_s32"
          --euroc "${data}/train_euroc_loop_s33" --frame-step 1)

mkdir -p "${out}"
# A vocabulary that exists is kept (and skipped) unless --overwrite was given.
wanted() {
  if [[ -n "${only}" && "${only}" != "$1" ]]; then return 1; fi
  if [[ -e "${out}/$1.dfvoc" && ${#overwrite[@]} -eq 0 ]]; then
    echo "$0: ${out}/$1.dfvoc exists: kept, not retrained (--overwrite replaces it)"
    return 1
  fi
}
if wanted tfeat; then
  "${trainer}" --descriptor tfeat --model "${root}/models/tfeat.onnx" \
    --images "${photos}" --photo-views 15 "${rendered[@]}" \
    --features 1500 --branching 10 --depth 4 --seed 1 "${overwrite[@]}" \
    --output "${out}/tfeat.dfvoc"
fi
if wanted orb; then
  "${trainer}" --descriptor orb \
    --images "${photos}" --photo-views 15 "${rendered[@]}" \
    --features 1500 --branching 16 --depth 4 --seed 1 "${overwrite[@]}" \
    --output "${out}/orb.dfvoc"
fi
(cd "${out}" && sha256sum ./*.dfvoc)

if [[ "${evaluate}" == 1 ]]; then
  render eval_tum_loop_s101 tum_loop 101 450 30
  render eval_euroc_loop_s102 euroc_loop 102 400 20
  render eval_tum_loop_hard_s104 tum_loop 104 450 30 --illumination 1 --blur 0.3
  for descriptor in orb tfeat; do
    if [[ -n "${only}" && "${only}" != "${descriptor}" ]]; then continue; fi
    model=()
    if [[ "${descriptor}" == tfeat ]]; then model=(--model "${root}/models/tfeat.onnx"); fi
    for sequence in tum:eval_tum_loop_s101 euroc:eval_euroc_loop_s102 tum:eval_tum_loop_hard_s104; do
      echo "== ${descriptor} on ${sequence#*:}"
      "${trainer}" --descriptor "${descriptor}" "${model[@]}" --evaluate "${out}/${descriptor}.dfvoc" \
        "--${sequence%%:*}" "${data}/${sequence#*:}" --frame-step 1 --quiet
    done
  done
fi
