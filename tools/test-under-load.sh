#!/usr/bin/env bash
# The integration tests on a loaded machine: ctest -j$(nproc) on a ctest label (default
# `integration`) beside N CPU-bound busy loops (default: one per core), ROUNDS times. The tests
# assert protocol facts, not wall-clock bounds, so they must pass here as on a quiet machine; a
# test that fails only here is a bug (a flaky test). Prints each round's failures and a summary.
#
#   tools/test-under-load.sh [--busy N] [--rounds R] [--label L] [--build DIR] [-- CTEST_ARGS...]
#
# Exit codes: 0 every round passed, 1 a test failed in some round, 64 usage, 66 no build.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
busy="$(nproc)"
rounds=1
label=integration
build="$here/build"
extra=()

usage() {
  sed -n '2,9p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --busy) busy="${2:?--busy needs a count}"; shift 2 ;;
    --rounds) rounds="${2:?--rounds needs a count}"; shift 2 ;;
    --label) label="${2:?--label needs a ctest label}"; shift 2 ;;
    --build) build="${2:?--build needs a directory}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    --) shift; extra=("$@"); break ;;
    *) echo "test-under-load: unknown argument '$1' (--help lists them)" >&2; exit 64 ;;
  esac
done
for n in "$busy" "$rounds"; do
  if ! [[ "$n" =~ ^[0-9]+$ ]]; then
    echo "test-under-load: '$n' is not a count (a whole number >= 0)" >&2
    exit 64
  fi
done
if [[ ! -f "$build/CTestTestfile.cmake" ]]; then
  echo "test-under-load: no ctest tree in $build (build first: tools/test.sh, or --build DIR)" >&2
  exit 66
fi

pids=()
stop_load() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
}
trap stop_load EXIT INT TERM

failed_rounds=0
for ((r = 1; r <= rounds; ++r)); do
  for ((i = 0; i < busy; ++i)); do
    bash -c 'while :; do :; done' &
    pids+=("$!")
  done
  echo "round $r/$rounds: ctest -j$(nproc) -L $label beside $busy busy loops" >&2
  log="$(mktemp)"
  rc=0
  (cd "$build" && ctest -j"$(nproc)" -L "$label" "${extra[@]}") >"$log" 2>&1 || rc=$?
  stop_load
  grep -E '\*\*\*Failed|\*\*\*Timeout|Exception|tests passed' "$log" || true
  if [[ $rc -ne 0 ]]; then
    failed_rounds=$((failed_rounds + 1))
    echo "round $r: failures above; output in $build/Testing/Temporary/LastTest.log" >&2
    cp "$build/Testing/Temporary/LastTest.log" "$build/Testing/Temporary/LastTest-load-round$r.log"
  fi
  rm -f "$log"
done
echo "test-under-load: $((rounds - failed_rounds)) of $rounds rounds passed ($busy busy loops, label $label)"
[[ $failed_rounds -eq 0 ]]
