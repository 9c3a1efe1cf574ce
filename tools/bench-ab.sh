#!/usr/bin/env bash
# Interleaved A/B of Google Benchmark binaries on a noisy machine: runs each binary in turn,
# ROUNDS times (default 7), and prints per benchmark the lowest of its 5-repetition medians, so
# every binary sees the same machine phases.
#   tools/bench-ab.sh 'FullSlice|PlantStep' /tmp/bench_sim_before build/bin/bench_sim
set -euo pipefail
if [[ $# -lt 2 || "$1" == "-h" || "$1" == "--help" ]]; then
  echo "usage: tools/bench-ab.sh FILTER BINARY [BINARY ...]   (ROUNDS=7 by default)" >&2
  exit 64
fi
filter=$1
shift
for b in "$@"; do
  [[ -x "$b" ]] || { echo "bench-ab: $b is not an executable benchmark binary" >&2; exit 1; }
done
rounds=${ROUNDS:-7}
declare -A best
for ((i = 1; i <= rounds; i++)); do
  echo "round $i/$rounds" >&2
  for b in "$@"; do
    while read -r name t unit; do
      k="$b | $name"
      if [[ -z "${best[$k]:-}" ]] || awk -v a="$t" -v b="${best[$k]%% *}" 'BEGIN{exit !(a < b)}'; then
        best[$k]="$t $unit"
      fi
    done < <("$b" --benchmark_filter="$filter" --benchmark_repetitions=5 \
      --benchmark_report_aggregates_only=true 2>/dev/null | awk '/_median /{print $1, $2, $3}')
  done
done
for k in "${!best[@]}"; do echo "$k ${best[$k]}"; done | sort
