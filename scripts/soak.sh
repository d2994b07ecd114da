#!/usr/bin/env bash
# Soak run (docs/benchmarks.md, "Soak"): dfslam_soak per sensor on the rendered loop sequences,
# threaded, lap after lap, sampling resident memory, per-frame tracking time and map size every
# --sample-every frames. Writes OUT/<sensor>.csv, OUT/<sensor>.log, OUT/summary.txt (the
# SUMMARY lines: RSS growth after lap 1, tracking-time slope) and OUT/soak.svg (RSS and
# tracking time over the frames, one line per sensor). A benchmark script, not a CI test.
#
#   scripts/soak.sh [options]
#
#   --frames N          frames per sensor (default 20000)
#   --sample-every N    sampling period in frames (default 500)
#   --sensors LIST      comma-separated subset of mono,stereo,rgbd (default all three)
#   --descriptor D      orb | tfeat (default orb)
#   --build-dir DIR     Release build folder (default build); dfslam_soak is built there
#   --no-build          use the dfslam_soak already built there
#   --out DIR           output folder (default results/soak)
#
# Environment: DFSLAM_JOBS (build jobs, default 2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
frames=20000
sample_every=500
sensors="mono,stereo,rgbd"
descriptor=orb
build="$root/build"
do_build=1
out="$root/results/soak"
while [ $# -gt 0 ]; do
  case "$1" in
    --frames) frames="$2"; shift 2 ;;
    --sample-every) sample_every="$2"; shift 2 ;;
    --sensors) sensors="$2"; shift 2 ;;
    --descriptor) descriptor="$2"; shift 2 ;;
    --build-dir) build="$(realpath -m "$2")"; shift 2 ;;
    --no-build) do_build=0; shift ;;
    --out) out="$(realpath -m "$2")"; shift 2 ;;
    -h|--help) sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "soak.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
if [ "$do_build" = 1 ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$build" --parallel "${DFSLAM_JOBS:-2}" --target dfslam_soak
fi
soak="$(find "$build" -name dfslam_soak -type f -perm -u+x -print -quit)"
[ -n "$soak" ] || { echo "soak.sh: dfslam_soak is not built in $build" >&2; exit 1; }
mkdir -p "$out"
: >"$out/summary.txt"
for sensor in ${sensors//,/ }; do
  echo "== $sensor: $frames frames" >&2
  start=$(date +%s)
  "$soak" --sensor "$sensor" --frames "$frames" --sample-every "$sample_every" \
    --descriptor "$descriptor" --source-dir "$root" --csv "$out/$sensor.csv" \
    >"$out/$sensor.log" 2>"$out/$sensor.stderr"
  grep '^SUMMARY' "$out/$sensor.log" | sed "s/\$/ seconds=$(( $(date +%s) - start ))/" \
    >>"$out/summary.txt"
done
cat "$out/summary.txt"

# The plot: RSS (top) and windowed mean tracking time (bottom) over the frame index.
python3 - "$out" ${sensors//,/ } <<'EOF'
import csv, sys
out, sensors = sys.argv[1], sys.argv[2:]
colours = {"mono": "#1f77b4", "stereo": "#d62728", "rgbd": "#2ca02c"}
runs = {s: list(csv.DictReader(open(f"{out}/{s}.csv"))) for s in sensors}
W, H, L, T, PH = 760, 520, 70, 30, 200
xmax = max(float(r["frame"]) for rows in runs.values() for r in rows)
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-size="12">',
       '<rect width="100%" height="100%" fill="white"/>']
for panel, (key, label) in enumerate([("rss_mb", "RSS (MB)"), ("track_ms", "tracking ms/frame")]):
    top = T + panel * (PH + 50)
    ymax = 1.1 * max(float(r[key]) for rows in runs.values() for r in rows)
    svg.append(f'<rect x="{L}" y="{top}" width="{W - L - 20}" height="{PH}" fill="none" stroke="black"/>')
    svg.append(f'<text x="5" y="{top + 12}">{label}</text><text x="5" y="{top + PH}">0</text>')
    svg.append(f'<text x="5" y="{top + 26}">max {ymax:.1f}</text>')
    for s, rows in runs.items():
        pts = " ".join(f'{L + (W - L - 20) * float(r["frame"]) / xmax:.1f},'
                       f'{top + PH - PH * float(r[key]) / ymax:.1f}' for r in rows)
        svg.append(f'<polyline fill="none" stroke="{colours.get(s, "black")}" points="{pts}"/>')
svg.append(f'<text x="{L}" y="{H - 8}">frame 0 .. {int(xmax)}; ' +
           ", ".join(f'<tspan fill="{colours.get(s, "black")}">{s}</tspan>' for s in sensors) +
           '</text></svg>')
open(f"{out}/soak.svg", "w").write("\n".join(svg) + "\n")
print(f"plot: {out}/soak.svg")
EOF
