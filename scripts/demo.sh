#!/usr/bin/env bash
# README command 1: build, then fly the main job -- the full onboard autonomy -- on the embedded
# default scenario (field-demo).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
out=out/field-demo
build/aeroasis fly --scenario field-demo --out "$out" "$@"
echo "aeroasis: report in $out/report.html (also events.jsonl, summary.json, store/, downlink/)"
