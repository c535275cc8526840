#!/bin/bash
# The streaming benchmark of docs/benchmarks.md ("Streaming to disk"): an in-memory build and a
# streaming build on the same 30 km run (same models), then the streaming build at 100 and
# 300 km, each under /usr/bin/time -v. Results: OUT/summary.txt and OUT/<run>/run.json.
#   scripts/bench_stream.sh OLD_BINARY NEW_BINARY PRIOR [OUT]
# Session 6 ran it with OLD = a build of 3a8bf5b, NEW = build/bin/mapprior and PRIOR = the
# prior 7d7dc362aefa1c59, the one both binaries accept.
set -u
OLD=$1 NEW=$2 P=$3 OUT=${4:-out/bench-stream}
rm -rf "$OUT"; mkdir -p "$OUT"
run() {  # name binary km
  local name=$1 bin=$2 km=$3
  /usr/bin/time -v "$bin" --threads 2 generate --length "${km}km" --seed 7 --prior "$P" \
    --out "$OUT/$name" > "$OUT/$name.log" 2>&1
  echo "$name rc=$? $(grep -E 'Maximum resident' "$OUT/$name.log") $(grep -E 'Elapsed' "$OUT/$name.log")" >> "$OUT/summary.txt"
}
run old30 "$OLD" 30
run new30 "$NEW" 30
run new100 "$NEW" 100
run new300 "$NEW" 300
