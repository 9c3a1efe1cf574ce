#!/usr/bin/env bash
# Build the libFuzzer targets (tests/fuzz/*_fuzz.cpp, clang-19 with ASan + UBSan) and run them
# from the seed corpora in tests/fuzz/corpus/<target>/.
#
# usage: tools/fuzz.sh [--smoke | --seconds S | --runs N] [--jobs J] [TARGET...]
#   --smoke      every target for 5 s with a fixed seed (CI: about a minute in all)
#   --seconds S  every target for S seconds (default 60)
#   --runs N     every target for N executions (the figures in docs/security.md: 10000000)
#   --jobs J     targets run J at a time (default 1)
#   --timeout S  one input taking longer than S seconds is a finding (default 10; raise it when
#                the fuzzers share the machine at low priority: a starved process times out)
#   TARGET...    only these (default: all of them)
# Prints a table (target, executions, exec/s, crashes, coverage edges, features, corpus) and
# exits 1 when any target crashed (the input is kept in build-fuzz/artifacts/). New inputs the
# fuzzer finds go to build-fuzz/corpus/<target>/, never into the tree.
# Installs clang-19 if missing (opt-in: the default build does not need it).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"

mode=(-max_total_time=60)
jobs=1
timeout=10
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --smoke) mode=(-max_total_time=5 -seed=1); shift ;;
    --seconds) mode=(-max_total_time="${2:?--seconds needs a number}"); shift 2 ;;
    --runs) mode=(-runs="${2:?--runs needs a number}"); shift 2 ;;
    --jobs) jobs="${2:?--jobs needs a number}"; shift 2 ;;
    --timeout) timeout="${2:?--timeout needs a number}"; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "fuzz.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
all=(rtde_codec_fuzz rtde_server_fuzz api_request_fuzz netft_rdt_fuzz ati_can_fuzz config_fuzz
     session_log_fuzz recorded_csv_fuzz knife_model_fuzz ppo_model_fuzz)
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")
for t in "${targets[@]}"; do
  [[ " ${all[*]} " == *" $t "* ]] || { echo "fuzz.sh: no target '$t' (targets: ${all[*]})" >&2; exit 2; }
done

if ! command -v clang++-19 >/dev/null 2>&1; then
  echo "fuzz: installing clang-19"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends clang-19
fi
tools/setup-deps.sh >/dev/null
CXX=clang++-19 cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DROBOCUT_FUZZ=ON \
  -DROBOCUT_RTSAN_TESTS=OFF -DROBOCUT_BUILD_BENCHMARKS=OFF >/dev/null
echo "fuzz: building ${targets[*]}"
cmake --build build-fuzz -j "$(nproc)" --target "${targets[@]}" >/dev/null

mkdir -p build-fuzz/artifacts build-fuzz/logs
# The PPO model seed is the target's own model (its shape is the target's).
if [[ " ${targets[*]} " == *" ppo_model_fuzz "* ]]; then
  mkdir -p build-fuzz/seeds/ppo_model_fuzz
  ROBOCUT_FUZZ_WRITE_SEED=build-fuzz/seeds/model build-fuzz/bin/ppo_model_fuzz >/dev/null 2>&1 || true
  [ -s build-fuzz/seeds/model ] || { echo "fuzz: ppo_model_fuzz wrote no seed" >&2; exit 1; }
  { printf '\x00'; cat build-fuzz/seeds/model; } > build-fuzz/seeds/ppo_model_fuzz/model
  { printf '\x01'; cat build-fuzz/seeds/model; } > build-fuzz/seeds/ppo_model_fuzz/model_fixup
fi

run_one() {
  local t=$1 seeds=tests/fuzz/corpus/$1
  [ "$t" = ppo_model_fuzz ] && seeds=build-fuzz/seeds/ppo_model_fuzz
  mkdir -p "build-fuzz/corpus/$t"
  # -rss_limit_mb: a loader that allocates without bound is a finding too.
  if build-fuzz/bin/"$t" "build-fuzz/corpus/$t" "$seeds" "${mode[@]}" -print_final_stats=1 \
       -rss_limit_mb=2048 -timeout="$timeout" -artifact_prefix="build-fuzz/artifacts/$t-" \
       > "build-fuzz/logs/$t.log" 2>&1; then
    echo 0 > "build-fuzz/logs/$t.crashes"
  else
    echo 1 > "build-fuzz/logs/$t.crashes"
  fi
}
echo "fuzz: running ${#targets[@]} targets (${mode[*]}, $jobs at a time)"
running=0
for t in "${targets[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then wait -n; running=$((running - 1)); fi
done
wait

crashed=0
printf '| target | executions | exec/s | crashes | coverage (edges) | features | corpus |\n'
printf '|---|---|---|---|---|---|---|\n'
for t in "${targets[@]}"; do
  log="build-fuzz/logs/$t.log"
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  done_line=$(grep -E '^#[0-9]+[[:space:]]+(DONE|pulse|NEW|REDUCE|INITED)' "$log" | tail -1 || true)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<< "$done_line")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<< "$done_line")
  corp=$(sed -n 's/.* corp: \([0-9]*\/[0-9]*[a-zA-Z]*\).*/\1/p' <<< "$done_line")
  c=$(cat "build-fuzz/logs/$t.crashes")
  [ "$c" = 0 ] || crashed=1
  printf '| %s | %s | %s | %s | %s | %s | %s |\n' "$t" "${execs:-?}" "${speed:-?}" "$c" "${cov:-?}" \
    "${ft:-?}" "${corp:-?}"
done
if [ "$crashed" = 1 ]; then
  for t in "${targets[@]}"; do
    if [ "$(cat "build-fuzz/logs/$t.crashes")" != 0 ]; then
      echo "== $t crashed: build-fuzz/logs/$t.log"
      grep -m1 -A25 -E "ERROR: |==ERROR|deadly signal|runtime error|uncaught" "build-fuzz/logs/$t.log" || tail -30 "build-fuzz/logs/$t.log"
    fi
  done
  ls build-fuzz/artifacts/ >&2
  exit 1
fi
echo "fuzz: no crashes"
