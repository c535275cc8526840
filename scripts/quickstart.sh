#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install what is missing, build, then
#   1. build the training dataset from the real SUMO road networks (data/ds),
#   2. render Berlin DRT as a GeoTIFF + overview PNG (out/berlin),
#   3. write a contact sheet of training windows (out/preview-train.png).
# Usage: scripts/quickstart.sh   (set THREADS=N to limit threads)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bin=build/bin/mapprior
threads=${THREADS:-0}
$bin --threads "$threads" dataset build --out data/ds
$bin --threads "$threads" render /usr/share/sumo/tools/game/DRT/osm.net.xml --out out/berlin
$bin dataset preview --data data/ds --split train --out out/preview-train.png
$bin dataset preview --data data/ds --split val --out out/preview-val.png
echo "quickstart: done. See out/berlin/overview.png, out/berlin/map.tif and out/preview-*.png"
