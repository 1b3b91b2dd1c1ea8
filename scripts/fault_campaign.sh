#!/usr/bin/env bash
# Fault campaign: flies field-demo with every fault `aeroasis fly` can inject -- a GPS
# outage, a battery capacity loss, both, a camera failure (both cameras), a gust above the maximum
# airspeed, a full product store, and all of them in one flight -- and without, over a few seeds.
# It reports, per run, the exit status, the lowest true state of charge against the energy
# reserve, the reserve violations and safe mode (summary.json), the goals achieved and the fault
# events logged (events.jsonl); a run is kept when it exited 0 and the charge never went below the
# reserve (summary.json: min_battery_soc >= energy_reserve_fraction).
# Usage: [FAULT_KINDS="gust all"] scripts/fault_campaign.sh [SEED...]   (default seeds 1 2 3, every
# kind; needs build/aeroasis). Each run is a full field-demo mission (about a minute of CPU);
# outputs in out/fault-campaign/KIND-seedS/. Invocations with different seeds or kinds may run side
# by side. Exit status 0 only when every run was kept.
set -euo pipefail
cd "$(dirname "$0")/.."
cli=build/aeroasis
[[ -x $cli ]] || { echo "fault_campaign: $cli not built (bash scripts/build.sh)" >&2; exit 2; }
seeds=("$@")
[[ ${#seeds[@]} -gt 0 ]] || seeds=(1 2 3)
# The field aerobot's maximum airspeed is 13 m/s: the gust adds 20 m/s to the wind for 3 minutes.
gps="--gps-outage-at 600 --gps-outage 600"
battery="--battery-loss-at 900 --battery-loss 0.3"
camera="--camera-failure-at 600 --camera-failure 600"
gust="--gust-at 1500 --gust 180 --gust-speed 20"
storage="--storage-full-at 1200"
kinds=(none gps-outage battery-loss gps-and-battery camera-failure gust storage-full all)
if [[ -n ${FAULT_KINDS:-} ]]; then
  read -r -a kinds <<<"$FAULT_KINDS"
fi
declare -A faults=(
  [none]=""
  [gps-outage]="$gps"
  [battery-loss]="$battery"
  [gps-and-battery]="$gps $battery"
  [camera-failure]="$camera"
  [gust]="$gust"
  [storage-full]="$storage"
  [all]="$gps $battery $camera $gust $storage"
)
# The value of a field of summary.json (written by nlohmann's dump(2): one field a line).
field() { sed -n "s/^  \"$2\": \\([-0-9.e+a-z]*\\),\\{0,1\\}\$/\\1/p" "$1"; }

mkdir -p out/fault-campaign/logs
runs=0
kept=0
format='%-16s %5s %5s %16s %8s %10s %6s %6s %7s %s\n'
# shellcheck disable=SC2059  # the format is the table's
printf "$format" fault seed exit min_battery_soc reserve violations safe goals faults kept
for fault in "${kinds[@]}"; do
  [[ -n ${faults[$fault]+set} ]] || { echo "fault_campaign: unknown fault kind '$fault'" >&2; exit 2; }
  for seed in "${seeds[@]}"; do
    out=out/fault-campaign/$fault-seed$seed
    set +e
    # shellcheck disable=SC2086  # the fault's flags are words
    "$cli" fly --scenario field-demo --seed "$seed" ${faults[$fault]} --out "$out" --overwrite \
      >"out/fault-campaign/logs/$fault-seed$seed.log" 2>&1
    rc=$?
    set -e
    runs=$((runs + 1))
    soc=?; reserve=?; violations=?; safe=?; goals=?; nfaults=?; ok=no
    if [[ $rc -eq 0 && -f $out/summary.json ]]; then
      soc=$(field "$out/summary.json" min_battery_soc)
      reserve=$(field "$out/summary.json" energy_reserve_fraction)
      violations=$(field "$out/summary.json" reserve_violations)
      safe=$(field "$out/summary.json" safe_mode)
      goals=$(field "$out/summary.json" goals_achieved)
      nfaults=$(grep -c '"type":"fault"' "$out/events.jsonl" || true)
      if awk -v s="$soc" -v r="$reserve" 'BEGIN { exit !(s >= r) }'; then
        ok=yes
        kept=$((kept + 1))
      fi
    fi
    # shellcheck disable=SC2059
    printf "$format" "$fault" "$seed" "$rc" "$soc" "$reserve" "$violations" "$safe" "$goals" \
      "$nfaults" "$ok"
  done
done
echo "fault_campaign: $kept of $runs runs kept the energy reserve (and exited 0)"
[[ $kept -eq $runs ]]
