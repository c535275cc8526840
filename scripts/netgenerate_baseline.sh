#!/usr/bin/env bash
# Procedural baseline for eval realism (issue 5, docs/realism.md): a random SUMO network from
# netgenerate, rasterized by our own renderer, evaluated exactly like a generated map.
#
# Usage: scripts/netgenerate_baseline.sh [--seed N] [--data D] [--out DIR] [--bin MAPPRIOR]
#                                        [--iterations N]
#   --seed N        netgenerate's random seed (default 1); the same seed gives the same numbers
#   --data D        dataset with train.mpw and val.mpw (default data/ds)
#   --out DIR       output directory (default out/netgenerate-seed<N>)
#   --bin MAPPRIOR  the mapprior binary (default build/bin/mapprior)
#   --iterations N  roads netgenerate adds (default 300: about 3.5 km across, 65 km of road)
#
# Writes DIR/net.net.xml, DIR/map.tif, DIR/overview.png, DIR/route.geojson (the net's longest
# straight-on road chain), DIR/realism-route.json (windows along that chain from the straightened
# view, as along a generated strip), DIR/realism-route-rotated.json (the same windows cut turned
# by a random angle, --rotate) and DIR/realism-grid.json (non-overlapping windows over the whole
# net with >= 5% drivable area, the dataset's rule), and prints the headline numbers. About
# 2 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."

seed=1 data=data/ds out="" bin=build/bin/mapprior iterations=300
while [ $# -gt 0 ]; do
  case "$1" in
    --seed) seed="$2"; shift 2 ;;
    --data) data="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --iterations) iterations="$2"; shift 2 ;;
    -h|--help) sed -n '2,18p' "$0"; exit 0 ;;
    *) echo "netgenerate_baseline.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
out="${out:-out/netgenerate-seed$seed}"
command -v netgenerate > /dev/null || { echo "netgenerate not found: apt-get install sumo" >&2; exit 3; }
[ -x "$bin" ] || { echo "$bin: not built (cmake --build build --target mapprior_cli)" >&2; exit 3; }
[ -f "$data/val.mpw" ] && [ -f "$data/train.mpw" ] ||
  { echo "$data: no train.mpw/val.mpw (mapprior dataset build --out $data)" >&2; exit 3; }
mkdir -p "$out"

# A random urban network: netgenerate's random-net defaults (edges 100-250 m, 3- to 6-way
# nodes, 50 km/h), one or two lanes per direction, sidewalks and crossings guessed from the
# speed, traffic lights guessed from the lane speeds, rounded junction corners, no U-turn lanes.
netgenerate --rand --seed "$seed" --rand.iterations "$iterations" \
  --default.lanenumber 2 --random-lanenumber \
  --sidewalks.guess --crossings.guess --tls.guess \
  --junctions.corner-detail 5 --no-turnarounds true \
  --no-warnings --output-file "$out/net.net.xml" > "$out/netgenerate.log" 2>&1

"$bin" -q render "$out/net.net.xml" --out "$out" --route-chain --json > "$out/render.json"
"$bin" -q eval realism --generated "$out/map.tif" --data "$data" --json > "$out/realism-route.json"
"$bin" -q eval realism --generated "$out/map.tif" --data "$data" --rotate --json \
  > "$out/realism-route-rotated.json"
"$bin" -q eval realism --generated "$out/map.tif" --data "$data" --grid --json \
  > "$out/realism-grid.json"

python3 - "$out" <<'EOF'
import json, sys
out = sys.argv[1]
for mode in ("route", "route-rotated", "grid"):
    j = json.load(open(f"{out}/realism-{mode}.json"))
    f = j["floor"]
    print(f"{mode:13s} {j['windows']['generated']:4d} windows: linear MMD {j['mmd_linear']:.1f} "
          f"(unbiased {j['mmd_linear_unbiased']:.1f}), RBF MMD² {j['mmd_rbf']:.5f}; floor "
          f"{f['mmd_linear']:.1f} ({f['mmd_linear_unbiased']:.1f}), {f['mmd_rbf']:.5f}")
EOF
