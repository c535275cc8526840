#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install what is missing, build, then generate a
# 30 km map along a curvy route with the shipped default models (the prior, the unconditional
# sampler and the sketch model in assets/models/) and export it: out/generate/map.tif (GeoTIFF layers),
# overview.png, strips/*.png, flythrough.gif, map.glb (glTF), route.geojson and run.json.
# Usage: scripts/quickstart.sh   (set THREADS=N to limit threads, SEED=S for another map)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bin=build/bin/mapprior
threads=${THREADS:-0}
seed=${SEED:-7}
rm -rf out/generate
$bin --threads "$threads" generate --length 30km --route curvy --seed "$seed" --out out/generate
echo "quickstart: done. See out/generate/ (strips/, flythrough.gif, map.glb, map.tif, run.json)"
