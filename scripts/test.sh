#!/usr/bin/env bash
# README command 2: build, then run the whole test suite; non-zero exit on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 600
