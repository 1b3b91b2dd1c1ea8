#!/usr/bin/env bash
# Builds the libFuzzer harnesses (fuzz/; clang, ASan + UBSan) into build-fuzz/ and runs each one
# for SECONDS (default 60). Seeds: fuzz/corpus/<harness>/, the repo's scenarios and signature
# sets, and ../shared/data (orienteering instances, poses.csv and JPEGs of the real flights) when
# it is there. Prints executions and crashes per harness; non-zero exit if any harness crashed.
#   bash scripts/fuzz.sh [SECONDS] [HARNESS...]     (env FUZZ_RUNS, FUZZ_SEED, FUZZ_JOBS: see below)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
build=build-fuzz
shared=../shared/data

bash scripts/deps.sh
# RelWithDebInfo with -O1 and no NDEBUG: asserts stay on (a failed one is a finding), line tables
# name the crashing line, and -O1 keeps the build quick on 2 cores.
cmake -S . -B "$build" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DAEROASIS_FUZZ=ON -DAEROASIS_BUILD_TESTS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" >/dev/null
# harness -> max input length in bytes (larger seeds are cut to it) and dictionary.
declare -A max_len=([scenario]=4096 [goals]=4096 [signatures]=4096 [orienteering]=4096
                    [manifest]=4096 [poses_csv]=4096 [camera_yaml]=1024 [exif]=16384
                    [image]=4096 [uplink]=4096)
declare -A dict=([scenario]=scenario [goals]=goals [signatures]=signatures [manifest]=manifest
                 [poses_csv]=poses_csv [camera_yaml]=camera_yaml [exif]=jpeg [image]=jpeg)
harnesses=(scenario goals signatures orienteering manifest poses_csv camera_yaml exif image uplink)
(($#)) && harnesses=("$@")
cmake --build "$build" -j "$(nproc)" --target "${harnesses[@]/#/fuzz_}"

# Seed folders of links (libFuzzer reads folders; it never writes into these).
seeds="$build/seeds"
rm -rf "$seeds"
link_seeds() {  # harness, files...
  local dir="$seeds/$1"
  shift
  mkdir -p "$dir"
  local f
  for f in "$@"; do
    [[ -f $f ]] && ln -sf "$(realpath "$f")" "$dir/$(echo "$f" | tr '/' '_')"
  done
  return 0
}
link_seeds scenario mission/scenarios/*.yaml
link_seeds goals fuzz/corpus/goals/*
link_seeds signatures analysis/signatures/*.yaml
link_seeds image fuzz/corpus/exif/*
if [[ -d $shared ]]; then
  link_seeds orienteering "$shared"/orienteering/*/*.txt
  link_seeds poses_csv "$shared"/aerial/*/poses.csv
  for flight in "$shared"/aerial/*/; do
    link_seeds exif $(ls "$flight"*.jpg 2>/dev/null | head -2)
  done
else
  echo "fuzz: $shared not found; seeding from fuzz/corpus only"
fi

# One harness: its executions, executions per second and whether it crashed, into $build/fuzz-$h.result.
run_harness() {
  local h=$1 corpus="$build/corpus/$1" crashes="$build/crashes/$1" log="$build/fuzz-$1.log"
  mkdir -p "$corpus" "$crashes"
  local args=(-max_total_time="$seconds" -max_len="${max_len[$h]}" -timeout=10 -rss_limit_mb=2048
              -print_final_stats=1 -artifact_prefix="$crashes/")
  ((runs_target > 0)) && args+=(-runs="$runs_target")
  [[ -n $fuzz_seed ]] && args+=(-seed="$fuzz_seed")
  [[ -n ${dict[$h]:-} ]] && args+=(-dict="fuzz/dict/${dict[$h]}.dict")
  local dirs=("$corpus") d
  for d in "fuzz/corpus/$h" "$seeds/$h"; do [[ -d $d ]] && dirs+=("$d"); done
  local rc=0
  "$build/fuzz/fuzz_$h" "${args[@]}" "${dirs[@]}" >"$log" 2>&1 || rc=$?
  local runs rate
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  echo "${runs:-0} ${rate:-0} $rc" >"$build/fuzz-$h.result"
}

# /dev/shm keeps the harnesses' scratch files (poses.csv, frame.jpg) off the disk.
[[ -w /dev/shm ]] && export TMPDIR=/dev/shm
# A small quarantine and no allocation stacks: several times the executions per second (freed
# memory is reused instead of faulting in fresh pages). Every error is still caught; replay a
# crash input without these options for the allocation and free stacks.
export ASAN_OPTIONS=${ASAN_OPTIONS:-quarantine_size_mb=16:malloc_context_size=0:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
# FUZZ_SEED: libFuzzer's random seed; with FUZZ_RUNS and a fresh build-fuzz/corpus, a run is the
# same sequence of inputs every time (CI uses this, so it tests what was tested before landing).
# FUZZ_RUNS: stop a harness after this many executions (SECONDS still bounds it); FUZZ_JOBS:
# harnesses run at once (default: one per core).
runs_target=${FUZZ_RUNS:-0}
fuzz_seed=${FUZZ_SEED:-}
jobs=${FUZZ_JOBS:-$(nproc)}
for h in "${harnesses[@]}"; do
  while (($(jobs -rp | wc -l) >= jobs)); do wait -n || true; done
  rm -f "$build/fuzz-$h.result"
  run_harness "$h" &
done
wait || true

failed=0
printf '%-13s %12s %8s %8s\n' harness executions "exec/s" crashes
for h in "${harnesses[@]}"; do
  read -r runs rate rc <"$build/fuzz-$h.result" || { runs=0 rate=0 rc=1; }
  printf '%-13s %12s %8s %8s\n' "$h" "$runs" "$rate" "$((rc != 0))"
  if ((rc != 0)); then
    failed=1
    echo "fuzz: $h failed (exit $rc); its input is in $build/crashes/$h/, log $build/fuzz-$h.log:"
    grep -E "ERROR|SUMMARY|runtime error|terminate called|what\(\)" "$build/fuzz-$h.log" | head -10
  fi
done
exit "$failed"
