#!/usr/bin/env bash
# README command 1: build, then run the main job on the embedded default scenario.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
out=out/field-demo
build/aeroasis sim --scenario field-demo --out "$out" "$@"
echo "aeroasis: output in $out/ (recorded flight: NAV_*.jpg, poses.csv, truth.csv; science/; events.jsonl; sim_summary.json)"
