#!/usr/bin/env bash
# Installs what is missing, builds, and runs the test suite (without the slow label).
# Usage: scripts/test.sh [--all]   (--all also runs tests labelled slow)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
label=(-LE slow)
[ "${1:-}" = "--all" ] && label=()
ctest --test-dir build "${label[@]}" --output-on-failure -j "$(nproc)" --timeout 1500
