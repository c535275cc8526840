#!/bin/bash
# The 30 km realism protocol of docs/realism.md: the default run and a 136 m strip, measured
# straightened, turned (--rotate) and on the grid (--grid) against the val windows.
#   scripts/realism_30km.sh [DATA] [OUT]       (build/bin/mapprior, shipped models)
set -u
D=${1:-data/ds} O=${2:-out/realism30}
B=${MAPPRIOR:-build/bin/mapprior}
rm -rf "$O"; mkdir -p "$O"
$B --threads 2 generate --length 30km --route curvy --seed 7 --out "$O/g30s" > "$O/g30s.log" 2>&1
$B --threads 2 generate --length 30km --route curvy --seed 7 --width 136 --out "$O/g136s" > "$O/g136s.log" 2>&1
$B --threads 2 eval realism --generated "$O/g30s/map.tif" --data "$D" --json > "$O/straight.json"
$B --threads 2 eval realism --generated "$O/g136s/map.tif" --data "$D" --rotate --json > "$O/rotate.json"
$B --threads 2 eval realism --generated "$O/g136s/map.tif" --data "$D" --grid --json > "$O/grid.json"
