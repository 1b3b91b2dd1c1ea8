#!/usr/bin/env bash
# The test suites once under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/, gcc,
# -DAEROASIS_SANITIZE=ON); any sanitizer report fails its test and so this script.
#   bash scripts/sanitize.sh [MODULE...]     e.g. core data uplink (default: every suite)
# CI runs the suites of the modules that read outside data or keep state (core, vehicle, sim (the
# scenario file), exec, planning, data, uplink) and the science analysis and report suites (about
# 150 s more): the perception, mission and apps suites fly whole missions and replay real
# flights, which under the sanitizers would take most of CI's time on 2 cores (mission alone:
# 250 s, measured).
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-asan
bash scripts/deps.sh
# RelWithDebInfo with -O1 and no NDEBUG: asserts stay on, -O1 keeps the Eigen/OpenCV-heavy tests
# near Release speed under the sanitizers, and -g1's line tables name the line of a report.
cmake -S . -B "$build" -G Ninja -DAEROASIS_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" >/dev/null
ctest_args=()
if (($#)); then
  targets=()
  for m in "$@"; do targets+=("aeroasis_${m}_tests"); done
  cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"
  ctest_args+=(-L "^($(IFS='|'; echo "$*"))\$")
else
  cmake --build "$build" -j "$(nproc)"
fi
# halt_on_error: a UBSan report stops the test (UBSan alone would print and carry on).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# StoreCrashTest is left out: it SIGKILLs a store writer at random moments and expects most kills
# to land after some Puts, which the sanitizers' slowdown defeats (measured: 2 of 40 kills landed
# mid-run); a killed process cannot report a sanitizer error anyway. The normal suite runs it.
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 1200 -E 'StoreCrashTest\.' \
  "${ctest_args[@]}"
