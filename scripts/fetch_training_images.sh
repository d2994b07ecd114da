#!/usr/bin/env bash
# Fetches the training photographs for the TFeat patch dataset (docs/training.md).
#
# The images come from Debian packages that are downloaded with `apt-get download` and unpacked
# with `dpkg -x` into a cache folder; nothing is installed. The list of images (package, path,
# sha256, output name, why) is scripts/training_images.txt. Each file is verified against its
# sha256 and written as <output-name>.png (colour, longest side at most --max-side px, area
# interpolation). Re-running is cheap: images already converted from a verified original are
# kept, and downloaded .deb files are reused.
#
# Usage: scripts/fetch_training_images.sh [--out DIR] [--list FILE] [--max-side N] [--keep-debs]
set -euo pipefail

script_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
out_dir="${HOME}/.cache/dfslam/training_images"
list_file="${script_dir}/training_images.txt"
max_side=1600
keep_debs=0
python="${PYTHON:-/usr/bin/python3}"

usage() {
  cat <<EOF
Usage: $0 [options]

Downloads (apt-get download, never installs) the Debian packages named in the image list,
unpacks them (dpkg -x), verifies the sha256 of every listed photograph and writes it as PNG.

Options:
  --out DIR       output folder for the PNG images (default: \$HOME/.cache/dfslam/training_images);
                  the .deb files and unpacked trees go to DIR/.work
  --list FILE     image list (default: scripts/training_images.txt; format in its header)
  --max-side N    downscale so that the longest side is at most N pixels (default: 1600)
  --keep-debs     keep the downloaded .deb files and unpacked trees (default: delete them
                  once every image of the package is written)
  -h, --help      this text

Environment: PYTHON (default /usr/bin/python3) must have cv2 (OpenCV) for the conversion.
A listed file that is installed on this system (same path, same sha256) is read from there
instead of downloading its package.
Output: DIR/<output-name>.png per listed image, and DIR/MANIFEST.tsv (name, source sha256,
png sha256, width, height).
EOF
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out_dir="$2"; shift 2 ;;
    --list) list_file="$2"; shift 2 ;;
    --max-side) max_side="$2"; shift 2 ;;
    --keep-debs) keep_debs=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "error: unknown option '$1' (see --help)" >&2; exit 1 ;;
  esac
done

[[ -f "${list_file}" ]] || { echo "error: image list '${list_file}' not found" >&2; exit 1; }
[[ "${max_side}" =~ ^[0-9]+$ && "${max_side}" -ge 64 ]] || {
  echo "error: --max-side must be an integer >= 64, got '${max_side}'" >&2; exit 1; }
command -v apt-get >/dev/null || { echo "error: apt-get not found (Debian/Ubuntu only)" >&2; exit 1; }
command -v dpkg >/dev/null || { echo "error: dpkg not found" >&2; exit 1; }
"${python}" -c "import cv2" 2>/dev/null || {
  echo "error: ${python} cannot import cv2 (set PYTHON to a Python with OpenCV)" >&2; exit 1; }

mkdir -p "${out_dir}"
out_dir="$(cd "${out_dir}" && pwd)"
work_dir="${out_dir}/.work"
mkdir -p "${work_dir}/debs" "${work_dir}/root"

# Converts $1 (verified original) into $2 (PNG), longest side <= max_side.
convert_image() {
  "${python}" - "$1" "$2" "${max_side}" <<'PY'
import sys
import cv2
src, dst, max_side = sys.argv[1], sys.argv[2], int(sys.argv[3])
image = cv2.imread(src, cv2.IMREAD_COLOR)
if image is None:
    sys.exit(f"error: OpenCV cannot read {src}")
h, w = image.shape[:2]
scale = min(1.0, max_side / max(h, w))
if scale < 1.0:
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
tmp = dst + ".tmp.png"
if not cv2.imwrite(tmp, image, [cv2.IMWRITE_PNG_COMPRESSION, 6]):
    sys.exit(f"error: cannot write {tmp}")
import os
os.replace(tmp, dst)
print(f"{image.shape[1]}\t{image.shape[0]}")
PY
}

# Unpacks package $1 (version $2) into work_dir/root/$1 unless already there; echoes the root.
unpack_package() {
  local pkg="$1" version="$2" root="${work_dir}/root/$1"
  if [[ ! -f "${root}/.unpacked" ]]; then
    local deb
    deb="$(ls "${work_dir}/debs/${pkg}_"*.deb 2>/dev/null | head -n1 || true)"
    if [[ -z "${deb}" ]]; then
      echo "  downloading ${pkg} (apt-get download)" >&2
      # Try the listed version first, then whatever the archive has now (the sha256 check
      # below tells whether the file is still the same).
      (cd "${work_dir}/debs" && { apt-get download -q "${pkg}=${version}" >/dev/null 2>&1 ||
                                   apt-get download -q "${pkg}" >/dev/null; }) || {
        echo "error: apt-get download ${pkg} failed (is the Debian archive reachable?)" >&2
        return 1; }
      deb="$(ls "${work_dir}/debs/${pkg}_"*.deb | head -n1)"
    fi
    rm -rf "${root}"
    mkdir -p "${root}"
    dpkg -x "${deb}" "${root}"
    touch "${root}/.unpacked"
  fi
  echo "${root}"
}

sha_of() { sha256sum "$1" | cut -d' ' -f1; }

manifest="${out_dir}/MANIFEST.tsv"
manifest_tmp="${manifest}.tmp"
printf 'name\tsource_sha256\tpng_sha256\twidth\theight\n' >"${manifest_tmp}"
declare -A used_packages=()
count=0
failed=0
total="$(grep -v '^#' "${list_file}" | grep -c . || true)"

while IFS=$'\t' read -r pkg version path sha name why; do
  [[ -z "${pkg}" || "${pkg}" == \#* ]] && continue
  count=$((count + 1))
  png="${out_dir}/${name}.png"
  stamp="${out_dir}/.${name}.source_sha256"
  # The stamp holds: source sha256, png sha256, width, height (of the last conversion).
  if [[ -f "${png}" && -f "${stamp}" ]]; then
    IFS=$'\t' read -r stamp_sha stamp_png stamp_w stamp_h <"${stamp}" || true
    if [[ "${stamp_sha}" == "${sha}" && "${stamp_png}" == "$(sha_of "${png}")" ]]; then
      printf '%s\t%s\t%s\t%s\t%s\n' "${name}" "${sha}" "${stamp_png}" "${stamp_w}" "${stamp_h}" \
        >>"${manifest_tmp}"
      echo "[${count}/${total}] ${name}: up to date"
      continue
    fi
  fi
  src=""
  if [[ -f "${path}" && "$(sha_of "${path}")" == "${sha}" ]]; then
    src="${path}"  # installed on this system: same file, no download needed
  else
    root="$(unpack_package "${pkg}" "${version}")" || { failed=$((failed + 1)); continue; }
    used_packages["${pkg}"]=1
    src="${root}${path}"
    if [[ ! -f "${src}" ]]; then
      echo "error: ${pkg} has no file ${path} (package changed?)" >&2
      failed=$((failed + 1)); continue
    fi
    got="$(sha_of "${src}")"
    if [[ "${got}" != "${sha}" ]]; then
      echo "error: ${pkg}:${path}: sha256 ${got}, expected ${sha} (package changed?)" >&2
      failed=$((failed + 1)); continue
    fi
  fi
  dims="$(convert_image "${src}" "${png}")" || { failed=$((failed + 1)); continue; }
  png_sha="$(sha_of "${png}")"
  printf '%s\t%s\t%s\n' "${sha}" "${png_sha}" "${dims}" >"${stamp}"
  printf '%s\t%s\t%s\t%s\n' "${name}" "${sha}" "${png_sha}" "${dims}" >>"${manifest_tmp}"
  echo "[${count}/${total}] ${name}: written (${dims/$'\t'/x}) from ${pkg}"
done <"${list_file}"

mv "${manifest_tmp}" "${manifest}"
if [[ "${keep_debs}" -eq 0 && "${failed}" -eq 0 ]]; then
  rm -rf "${work_dir}"
fi
if [[ "${failed}" -ne 0 ]]; then
  echo "error: ${failed} of ${total} images failed (see above)" >&2
  exit 1
fi
echo "done: ${total} images in ${out_dir} (manifest: ${manifest})"
