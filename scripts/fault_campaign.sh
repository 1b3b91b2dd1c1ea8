#!/usr/bin/env bash
# Fault campaign (issue 17): flies field-demo with each fault `aeroasis fly` can inject today
# (a GPS outage, a battery capacity loss, both) and without, over a few seeds, and reports how many
# runs exited cleanly with the energy reserve kept (summary.json: min_battery_soc >=
# energy_reserve_fraction). Camera failure, gusts above the maximum airspeed and a full store have
# no injection yet (gusts and storage are scenario parameters), so they are not flown here.
# Usage: scripts/fault_campaign.sh [SEED...]   (default seeds 1 2 3; needs build/aeroasis)
# Each run is a full field-demo mission (about a minute of CPU); outputs in out/fault-campaign/.
# Exit status 0 only when every run kept the reserve.
set -euo pipefail
cd "$(dirname "$0")/.."
cli=build/aeroasis
[[ -x $cli ]] || { echo "fault_campaign: $cli not built (bash scripts/build.sh)" >&2; exit 2; }
seeds=("$@")
[[ ${#seeds[@]} -gt 0 ]] || seeds=(1 2 3)
declare -A faults=(
  [none]=""
  [gps-outage]="--gps-outage-at 600 --gps-outage 600"
  [battery-loss]="--battery-loss-at 900 --battery-loss 0.3"
  [gps-and-battery]="--gps-outage-at 600 --gps-outage 600 --battery-loss-at 900 --battery-loss 0.3"
)
# The value of a number field of summary.json (written by nlohmann's dump(2): one field a line).
field() { sed -n "s/^  \"$2\": \\([-0-9.e+]*\\),\\{0,1\\}\$/\\1/p" "$1"; }

mkdir -p out/fault-campaign/logs
runs=0
kept=0
printf '%-16s %5s %5s %16s %8s %s\n' fault seed exit min_battery_soc reserve kept
for fault in none gps-outage battery-loss gps-and-battery; do
  for seed in "${seeds[@]}"; do
    out=out/fault-campaign/$fault-seed$seed
    # shellcheck disable=SC2086  # the fault's flags are words
    set +e
    "$cli" fly --scenario field-demo --seed "$seed" ${faults[$fault]} --out "$out" --overwrite \
      >"out/fault-campaign/logs/$fault-seed$seed.log" 2>&1
    rc=$?
    set -e
    runs=$((runs + 1))
    soc=?; reserve=?; ok=no
    if [[ $rc -eq 0 && -f $out/summary.json ]]; then
      soc=$(field "$out/summary.json" min_battery_soc)
      reserve=$(field "$out/summary.json" energy_reserve_fraction)
      if awk -v s="$soc" -v r="$reserve" 'BEGIN { exit !(s >= r) }'; then
        ok=yes
        kept=$((kept + 1))
      fi
    fi
    printf '%-16s %5s %5s %16s %8s %s\n' "$fault" "$seed" "$rc" "$soc" "$reserve" "$ok"
  done
done
echo "fault_campaign: $kept of $runs runs kept the energy reserve (and exited 0)"
[[ $kept -eq $runs ]]
