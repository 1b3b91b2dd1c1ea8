#!/usr/bin/env bash
# README command 1: build, then fly the main job -- the full onboard autonomy -- on the embedded
# default scenario (field-demo).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
out=out/field-demo
# --overwrite: running the demo again replaces its own earlier outputs (only a folder a run made).
build/aeroasis fly --scenario field-demo --out "$out" --overwrite "$@"
echo "aeroasis: report in $out/report.html (also events.jsonl, summary.json, store/, downlink/)"
