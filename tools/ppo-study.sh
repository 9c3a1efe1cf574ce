#!/usr/bin/env bash
# The learner's convergence study of docs/learning.md ("Measured") in one command:
#   1. a constant set-point sweep per food (robocut-sim sweep --json): the fixed policy's R and
#      the best cell's, what the runs are compared with;
#   2. PPO from scratch on the paper's ten foods, each with the paper's knife, seeds 1..N;
#   3. PPO fine-tuned from the shipped pre-trained models on the other foods of each knife;
#   4. the tables and convergence counts of tools/ppo_study.py for 2 and 3, and the sweeps' own
#      table (tools/sweep_table.py, docs/metrics.md).
# Every run goes through robocut-learn train (the daemon's control step in lockstep). Progress
# on stderr; the JSON of every run stays in OUT for other analyses.
set -euo pipefail

usage() {
  cat <<'EOF'
usage: tools/ppo-study.sh [--out DIR] [--seeds N] [--scratch-slices S] [--fine-slices F]
                          [--sweep-seeds K] [--foods LIST] [--jobs J] [--bin DIR]
  --out DIR            where the runs, sweeps and tables go (default ppo-study)
  --seeds N            seeds 1..N per food (default 5)
  --scratch-slices S   slices per run from scratch (default 15)
  --fine-slices F      slices per fine-tuning run (default 5)
  --sweep-seeds K      food samples per sweep cell (default 5)
  --foods LIST         comma-separated subset of the paper's ten foods (default all ten)
  --jobs J             runs in parallel (default: the number of CPUs)
  --bin DIR            where robocut-learn and robocut-sim are (default build/bin)
Writes OUT/scratch.md, OUT/fine.md (tables and counts) and OUT/sweeps.md, and prints them.
Exit codes: 0 done, 1 a run failed (named), 64 usage.
EOF
}

here=$(cd "$(dirname "$0")/.." && pwd)
out=ppo-study
seeds=5
scratch_slices=15
fine_slices=5
sweep_seeds=5
foods="cucumber,tofu,butter,cheese,sausage,baguette,potato,lemon,carrot,sweet_potato"
jobs=$(nproc)
bin="$here/build/bin"
positive() { [[ "$2" =~ ^[1-9][0-9]*$ ]] || { echo "ppo-study: $1 '$2': expected a positive integer" >&2; exit 64; }; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h | --help) usage; exit 0 ;;
    --out) out=${2:?}; shift 2 ;;
    --seeds) positive "$1" "${2:-}"; seeds=$2; shift 2 ;;
    --scratch-slices) positive "$1" "${2:-}"; scratch_slices=$2; shift 2 ;;
    --fine-slices) positive "$1" "${2:-}"; fine_slices=$2; shift 2 ;;
    --sweep-seeds) positive "$1" "${2:-}"; sweep_seeds=$2; shift 2 ;;
    --foods) foods=${2:?}; shift 2 ;;
    --jobs) positive "$1" "${2:-}"; jobs=$2; shift 2 ;;
    --bin) bin=${2:?}; shift 2 ;;
    *) echo "ppo-study: unknown argument '$1'" >&2; usage >&2; exit 64 ;;
  esac
done
for t in robocut-learn robocut-sim; do
  [[ -x "$bin/$t" ]] || { echo "ppo-study: $bin/$t not found: build first or give --bin" >&2; exit 64; }
done

# The paper's knife per food, and the food each shipped model was pre-trained on.
knife_of() {
  case "$1" in
    cucumber | tofu | butter | cheese | sausage) echo fruit ;;
    baguette | potato | lemon | carrot | sweet_potato) echo serrated ;;
    *) echo "ppo-study: '$1' is not one of the paper's ten foods" >&2; exit 64 ;;
  esac
}
declare -A pretrained=([fruit]=cucumber [serrated]=baguette)
declare -A model=([fruit]="$here/firmware_cfg/models/ppo_fruit_cucumber.model"
                  [serrated]="$here/firmware_cfg/models/ppo_serrated_baguette.model")
IFS=, read -r -a food_list <<< "$foods"
for f in "${food_list[@]}"; do knife_of "$f" > /dev/null; done

mkdir -p "$out/sweeps" "$out/scratch" "$out/fine"
jobs_file="$out/jobs.txt"
: > "$jobs_file"
q() { printf '%q' "$1"; }
learn=$(q "$bin/robocut-learn")
for f in "${food_list[@]}"; do
  k=$(knife_of "$f")
  echo "$(q "$bin/robocut-sim") sweep --food $f --knife $k --seeds $sweep_seeds --json > $(q "$out/sweeps/$f.json")" >> "$jobs_file"
  for ((s = 1; s <= seeds; s++)); do
    echo "$learn train --food $f --knife $k --slices $scratch_slices --seed $s --out /dev/null --json > $(q "$out/scratch/$f.$s.json")" >> "$jobs_file"
    if [[ "$f" != "${pretrained[$k]}" ]]; then
      echo "$learn train --food $f --knife $k --slices $fine_slices --seed $s --init $(q "${model[$k]}") --out /dev/null --json > $(q "$out/fine/$f.$s.json")" >> "$jobs_file"
    fi
  done
done
total=$(wc -l < "$jobs_file")
echo "ppo-study: $total runs on $jobs jobs into $out" >&2
# Progress on stderr (redrawn on a terminal, a line per 10 runs into a log); a failed run is named and fails the study.
fails="$out/failed.txt"
: > "$fails"
n=0
while IFS= read -r line; do
  n=$((n + 1))
  if [[ "$line" == FAIL* ]]; then echo "${line#FAIL }" >> "$fails"; fi
  if [[ -t 2 ]]; then
    printf '\rppo-study: %d/%d runs' "$n" "$total" >&2
  elif (( n % 10 == 0 || n == total )); then
    echo "ppo-study: $n/$total runs" >&2  # into a log: a line per 10 runs
  fi
done < <(tr '\n' '\0' < "$jobs_file" |
  xargs -0 -P "$jobs" -I{} bash -c '{} 2>/dev/null && echo ok || echo "FAIL {}"')
if [[ -t 2 ]]; then echo >&2; fi
if [[ -s "$fails" ]]; then
  echo "ppo-study: $(wc -l < "$fails") runs failed, the first: $(head -1 "$fails")" >&2
  exit 1
fi

py=/usr/bin/python3
{
  echo "From scratch, $scratch_slices slices, seeds 1-$seeds:"
  echo
  "$py" "$here/tools/ppo_study.py" --runs "$out/scratch" --sweeps "$out/sweeps" "${food_list[@]}"
} > "$out/scratch.md"
{
  echo "Fine-tuned from the shipped pre-trained models, $fine_slices slices, seeds 1-$seeds:"
  echo
  "$py" "$here/tools/ppo_study.py" --runs "$out/fine" --sweeps "$out/sweeps" "${food_list[@]}"
} > "$out/fine.md"
# The sweeps' own table (docs/metrics.md): best cell against the fixed policy, R's spread along
# each set-point, the fixed policy's CR against the paper's.
sweep_files=()
for f in "${food_list[@]}"; do sweep_files+=("$out/sweeps/$f.json"); done
{
  echo "Constant set-point sweeps, $sweep_seeds samples per cell:"
  echo
  "$py" "$here/tools/sweep_table.py" "${sweep_files[@]}"
} > "$out/sweeps.md"
cat "$out/scratch.md"
echo
cat "$out/fine.md"
echo
cat "$out/sweeps.md"
