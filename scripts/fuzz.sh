#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) in build-fuzz/ when needed and runs each for
# N seconds on a copy of its seed corpus; fuzz/corpus/ is never modified.
# Usage: scripts/fuzz.sh [seconds-per-target, default 30] [target ...]   (targets: sumo_net ...)
# Prints a table and writes build-fuzz/fuzz-summary.{json,md}; a crash leaves its input in
# build-fuzz/fuzz-findings/<target>/ and makes the script exit 1.
# Env: MAPPRIOR_FUZZ_BUILD (build dir), MAPPRIOR_FUZZ_JOBS (build jobs, default 1).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
secs=${1:-30}
shift || true
[[ "$secs" =~ ^[0-9]+$ ]] || { echo "fuzz.sh: seconds must be a whole number, got '$secs'" >&2; exit 2; }
build=${MAPPRIOR_FUZZ_BUILD:-$root/build-fuzz}
jobs=${MAPPRIOR_FUZZ_JOBS:-1}

for tool in clang clang++ cmake ninja; do
  command -v "$tool" >/dev/null ||
    { echo "fuzz.sh: $tool not found; install clang libclang-rt-dev cmake ninja-build" >&2; exit 2; }
done

if [ ! -f "$build/build.ninja" ]; then
  mkdir -p "$build"
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DMAPPRIOR_FUZZ=ON \
    -DMAPPRIOR_BUILD_TESTS=OFF -DMAPPRIOR_BUILD_EXAMPLES=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" \
    >"$build/fuzz-configure.log" 2>&1 || { cat "$build/fuzz-configure.log" >&2; exit 2; }
fi
cmake --build "$build" --target mapprior_fuzz -j "$jobs" >"$build/fuzz-build.log" 2>&1 ||
  { tail -n 40 "$build/fuzz-build.log" >&2; echo "fuzz.sh: build failed (log: $build/fuzz-build.log)" >&2; exit 2; }

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for exe in "$build"/bin/fuzz_*; do targets+=("$(basename "$exe" | sed 's/^fuzz_//')"); done
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/mapprior-fuzz.XXXXXX")
trap 'rm -rf "$work"' EXIT
findings=$build/fuzz-findings
json=$build/fuzz-summary.json
md=$build/fuzz-summary.md
echo "[" >"$json"
{
  echo "| target | seed files | seed bytes | seconds | executions | exec/s | crashes |"
  echo "|---|---:|---:|---:|---:|---:|---:|"
} >"$md"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/fuzz/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=0
first=1
printf '%-20s %10s %12s %8s\n' target executions exec/s crashes
for t in "${targets[@]}"; do
  exe=$build/bin/fuzz_$t
  [ -x "$exe" ] || { echo "fuzz.sh: no target fuzz_$t in $build/bin" >&2; exit 2; }
  corpus=$work/$t
  mkdir -p "$corpus" "$findings/$t"
  seeds=0
  seed_bytes=0
  if [ -d "fuzz/corpus/$t" ]; then
    cp -r "fuzz/corpus/$t/." "$corpus/"
    seeds=$(find "fuzz/corpus/$t" -type f | wc -l)
    seed_bytes=$(find "fuzz/corpus/$t" -type f -printf '%s\n' | awk '{s+=$1} END {print s+0}')
  fi
  log=$work/$t.log
  touch "$log.start"
  rc=0
  # libFuzzer stops at the first finding (crash, sanitizer report, uncaught exception, leak,
  # timeout, out-of-memory) and saves its input as <kind>-<sha1> in the findings directory.
  (cd "$work" && "$exe" -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
     -artifact_prefix="$findings/$t/" "$corpus" >"$log" 2>&1) || rc=$?
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -n1 || true)
  [ -n "$execs" ] || execs=$(grep -oE '^#[0-9]+' "$log" | tail -n1 | tr -d '#' || true)
  execs=${execs:-0}
  crashes=$(find "$findings/$t" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
    -o -name 'oom-*' \) -newer "$log.start" | wc -l)
  [ "$rc" -ne 0 ] && [ "$crashes" -eq 0 ] && crashes=1
  rate=$(( secs > 0 ? execs / secs : execs ))
  printf '%-20s %10s %12s %8s\n' "$t" "$execs" "$rate" "$crashes"
  if [ "$crashes" -ne 0 ]; then
    failed=1
    cp "$log" "$findings/$t/fuzz.log"
    grep -m1 -E 'ERROR|runtime error|deadly signal|out-of-memory|terminate called|what\(\)' "$log" >&2 || true
    echo "  log: $findings/$t/fuzz.log; input: $(ls "$findings/$t" | grep -v fuzz.log | head -n1)" >&2
  fi
  [ $first -eq 1 ] || echo "," >>"$json"
  first=0
  printf '  {"target": "%s", "seed_files": %s, "seed_bytes": %s, "seconds": %s, "executions": %s, "crashes": %s}' \
    "$t" "$seeds" "$seed_bytes" "$secs" "$execs" "$crashes" >>"$json"
  echo "| fuzz_$t | $seeds | $seed_bytes | $secs | $execs | $rate | $crashes |" >>"$md"
done
printf '\n]\n' >>"$json"
echo "summary: $md, $json"
exit $failed
