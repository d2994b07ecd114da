#!/usr/bin/env bash
# Kidnap test on real images (issue 15): a TUM monocular sequence with a stretch of frames
# replaced by black frames (a covered lens) or removed (a jump), run with mono_tum and evaluated
# per map with dfslam_eval --map-ids. The modified sequences are links to the original images
# plus black PNGs, in a scratch folder; nothing is written into the dataset.
#
#   scripts/kidnap_real.sh [--data DIR] [--out DIR] [--descriptor orb|tfeat] [--from N] [--to N]
#                          [--mode black|jump|both] [--threaded]
#
# Defaults: --data ../shared/data/tum_fr1_rpy_gray, --out results/kidnap_real, ORB, frames
# 200..299 (100 frames, 3.3 s), both modes, deterministic. Prints one summary line per run
# (maps made, merges, frames with a pose, per-map pooled ATE) and keeps every output in --out.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
data="$root/../shared/data/tum_fr1_rpy_gray"
out="$root/results/kidnap_real"
descriptor=orb
from=200
to=299
mode=both
det=(--deterministic)
usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --data) data="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --descriptor) descriptor="$2"; shift 2 ;;
    --from) from="$2"; shift 2 ;;
    --to) to="$2"; shift 2 ;;
    --mode) mode="$2"; shift 2 ;;
    --threaded) det=(); shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "kidnap_real.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
case "$descriptor" in orb|tfeat) ;; *) echo "kidnap_real.sh: --descriptor orb|tfeat" >&2; exit 2 ;; esac
case "$mode" in black|jump|both) ;; *) echo "kidnap_real.sh: --mode black|jump|both" >&2; exit 2 ;; esac
if ! [[ "$from" =~ ^[0-9]+$ && "$to" =~ ^[0-9]+$ ]] || [ "$from" -gt "$to" ]; then
  echo "kidnap_real.sh: --from and --to must be frame indices with from <= to" >&2; exit 2
fi
if [ ! -f "$data/rgb.txt" ] || [ ! -f "$data/groundtruth.txt" ]; then
  echo "kidnap_real.sh: skipped: no TUM sequence with rgb.txt and groundtruth.txt in $data" >&2
  exit 0
fi
bin="$root/build/Examples/mono_tum"
eval_bin="$root/build/tools/dfslam_eval"
for b in "$bin" "$eval_bin"; do
  [ -x "$b" ] || { echo "kidnap_real.sh: $b not built (cmake --build build)" >&2; exit 1; }
done
command -v /usr/bin/python3 >/dev/null || { echo "kidnap_real.sh: needs /usr/bin/python3" >&2; exit 1; }
mkdir -p "$out"

# make_sequence MODE DIR: rgb/ with links (and black PNGs), rgb.txt without / with the stretch.
make_sequence() {
  local kind="$1" dir="$2"
  rm -rf "$dir"; mkdir -p "$dir/rgb"
  /usr/bin/python3 - "$data" "$dir" "$kind" "$from" "$to" <<'PY'
import os, sys, cv2, numpy as np
data, dirn, kind, lo, hi = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
lines = [l for l in open(os.path.join(data, "rgb.txt")) if l.strip() and not l.startswith("#")]
black = None
with open(os.path.join(dirn, "rgb.txt"), "w") as f:
    f.write("# kidnap_real.sh: %s frames %d..%d of %s\n" % (kind, lo, hi, data))
    for i, l in enumerate(lines):
        t, name = l.split()[:2]
        dst = os.path.join(dirn, name)
        if lo <= i <= hi:
            if kind == "jump":
                continue
            if black is None:
                img = cv2.imread(os.path.join(data, name), cv2.IMREAD_UNCHANGED)
                black = np.zeros_like(img)
            cv2.imwrite(dst, black)
        else:
            os.symlink(os.path.join(os.path.abspath(data), name), dst)
        f.write("%s %s\n" % (t, name))
PY
}

modes=("$mode"); [ "$mode" = both ] && modes=(black jump)
for kind in "${modes[@]}"; do
  seq="$out/seq_$kind"
  make_sequence "$kind" "$seq"
  name="${kind}_${descriptor}"
  vocab="$root/Vocabulary/$descriptor.dfvoc"
  model=(); [ "$descriptor" = tfeat ] && model=(--model "$root/models/tfeat.onnx")
  "$bin" "$vocab" "$root/Examples/Monocular/TUM1.yaml" "$seq" --descriptor "$descriptor" \
    "${det[@]}" "${model[@]}" --progress 0 --output "$out/$name.txt" \
    --map-ids "$out/${name}_ids.txt" --summary "$out/$name.json" > "$out/$name.log" 2>&1
  "$eval_bin" --gt "$data/groundtruth.txt" --est "$out/$name.txt" --map-ids "$out/${name}_ids.txt" \
    --align sim3 > "$out/${name}_eval.txt"
  maps=$(grep -o '"maps": [0-9]*' "$out/$name.json" | grep -o '[0-9]*$')
  merges=$(grep -o '"map_merges": [0-9]*' "$out/$name.json" | grep -o '[0-9]*$')
  poses=$(grep -o '"trajectory_poses": [0-9]*' "$out/$name.json" | grep -o '[0-9]*$')
  frames=$(grep -o '"frames": [0-9]*' "$out/$name.json" | grep -o '[0-9]*$')
  pooled=$(grep -o 'ATE per-map aligned \[m\]: rmse [0-9.]*' "$out/${name}_eval.txt" | grep -o '[0-9.]*$')
  reactivated=$(grep -c 'reactivated by relocalization' "$out/$name.log" || true)
  echo "kidnap_real: $kind frames $from..$to, $descriptor: maps $maps, merges $merges, reactivations $reactivated, poses $poses of $frames frames, per-map ATE rmse $pooled m"
done
