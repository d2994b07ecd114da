#!/usr/bin/env bash
# Model selection for TFeat on rendered viewpoint pairs (docs/training.md, section 3b): renders
# the session-6 validation sets from the four photographs held out of training, then runs
# dfslam_descbench on them with every given model, ORB on the same keypoints and SIFT. The
# output ends with the paired comparison (pairs only A / only B gets within t px, sign test).
# Never touches the benchmark (graf, HPatches): that stays reserved for the final report.
#
# Usage: scripts/validate_tfeat_models.sh --model [LABEL=]FILE [--model ...] [options]
set -euo pipefail

script_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "${script_dir}/.." && pwd)"
build="${root}/build"
data="${HOME}/.cache/dfslam/validation_pairs"
out=""
models=()
sift=()
python="${PYTHON:-/usr/bin/python3}"
held_out="kde_moss,lom_fig,mate_wood,ocv_aloeL"  # the --val-sources of the shipped model's dataset

usage() {
  cat <<EOF
Usage: $0 --model [LABEL=]FILE [--model [LABEL=]FILE ...] [options]

Renders (once, cached) the validation pairs of the shipped model's selection and compares the
given TFeat models on them with dfslam_descbench:
  valseq6_hard  160 pairs: 8 sequences per held-out photograph, out-of-plane angles
                40,50,58,65,72 deg, zoom up to 1.6x, roll +-30 deg, seed 61
  valseq6_easy  100 pairs: 5 sequences per photograph, angles 15..55 deg, seed 62
(held-out photographs: ${held_out}; docs/training.md 3b describes the rendering)

Options:
  --model [LABEL=]FILE  a TFeat ONNX model (repeatable; at least one)
  --build DIR     build folder with tools/dfslam_descbench (default: ${root}/build)
  --data DIR      where the rendered pairs are cached (default: \$HOME/.cache/dfslam/
                  validation_pairs); the photographs come from scripts/fetch_training_images.sh
  --out PREFIX    write PREFIX.md (tables) and PREFIX.json (every number); PREFIX.md and
                  PREFIX.json must not exist (default: print the tables only)
  --no-sift       leave SIFT out (faster)
  -h, --help      this text

Environment: PYTHON (default /usr/bin/python3) must have cv2 and numpy for the rendering.
Takes about 2 minutes for the rendering (once) and about 30 s per model on 2 idle cores.
EOF
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --model) [[ $# -ge 2 && -n "$2" ]] || { echo "$0: --model needs a value" >&2; exit 1; }
             models+=(--model "$2"); shift 2 ;;
    --build) build="$2"; shift 2 ;;
    --data) data="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --no-sift) sift=(--no-sift); shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "$0: unknown option '$1' (see --help)" >&2; exit 1 ;;
  esac
done
if [[ ${#models[@]} -eq 0 ]]; then
  echo "$0: give at least one --model (see --help)" >&2; exit 1
fi
bench="${build}/tools/dfslam_descbench"
if [[ ! -x "${bench}" ]]; then
  echo "$0: ${bench} not found: build it first (ninja -C ${build} dfslam_descbench)" >&2
  exit 1
fi
if [[ -n "${out}" ]]; then
  for f in "${out}.md" "${out}.json"; do
    if [[ -e "${f}" ]]; then echo "$0: ${f} exists; refusing to overwrite it" >&2; exit 1; fi
  done
fi

photos="${HOME}/.cache/dfslam/training_images"
"${script_dir}/fetch_training_images.sh" --out "${photos}"

# render NAME [render_val_sequences.py options]: into DATA/NAME, via a temporary folder, so that
# an interrupted render is never mistaken for a complete one.
render() {
  local name="$1"; shift
  if [[ -f "${data}/${name}/.complete" ]]; then
    echo "${name}: cached in ${data}/${name}"
    return
  fi
  if [[ -e "${data}/${name}" ]]; then
    echo "$0: ${data}/${name} exists but is not a complete render; remove it or pass another --data" >&2
    exit 1
  fi
  mkdir -p "${data}"
  local tmp
  tmp="$(mktemp -d "${data}/.${name}.XXXXXX")"
  chmod 755 "${tmp}"  # mktemp makes it private; the cache is an ordinary folder
  echo "${name}: rendering into ${data}/${name}"
  "${python}" "${script_dir}/render_val_sequences.py" --images "${photos}" --names "${held_out}" \
      --out "${tmp}" "$@" > /dev/null
  touch "${tmp}/.complete"
  mv "${tmp}" "${data}/${name}"
}
render valseq6_hard --sequences-per-image 8 --angles 40,50,58,65,72 --max-zoom-change 1.6 \
    --max-rotation 30 --seed 61
render valseq6_easy --sequences-per-image 5 --seed 62

args=(--hpatches "${data}/valseq6_hard" --hpatches "${data}/valseq6_easy" "${models[@]}" "${sift[@]}")
if [[ -n "${out}" ]]; then
  "${bench}" "${args[@]}" --json "${out}.json" > "${out}.md"
  cat "${out}.md"
  echo "wrote ${out}.md and ${out}.json (the first 160 pairs are valseq6_hard, the last 100 valseq6_easy)"
else
  "${bench}" "${args[@]}"
fi
