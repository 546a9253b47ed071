#!/usr/bin/env bash
# Designs per second of `hmt sweep` on 1 and 2 threads and on 1 and 2 MPI ranks, and the
# scaling efficiency (rate / (workers × one worker's rate)); the files are checked identical.
#   benchmarks/sweep_ranks.sh [PROBLEM.toml] [POINTS]     (default: the thesis OC design, 20000)
set -euo pipefail
cd "$(dirname "$0")/.."
problem=${1:-problems/thesis_output_coupled_design.toml}
points=${2:-20000}
hmt=build/cli/hmt
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
stem=$(basename "$problem" .toml)
mpirun=(mpirun --allow-run-as-root --oversubscribe)
run() {  # NAME RANKS THREADS
  local name=$1 ranks=$2 threads=$3 t0 t1
  t0=$(date +%s.%N)
  if [ "$ranks" -eq 1 ]; then
    "$hmt" sweep "$problem" --method sobol --points "$points" --threads "$threads" --quiet --no-plot --out-dir "$work/$name"
  else
    "${mpirun[@]}" -n "$ranks" "$hmt" sweep "$problem" --method sobol --points "$points" --threads "$threads" --quiet --no-plot --out-dir "$work/$name"
  fi
  t1=$(date +%s.%N)
  echo "$name $ranks $threads $(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')"
}
echo "hmt sweep $problem --method sobol --points $points ($(nproc) cores; wall time of the whole command, start-up included)"
printf "%-16s %6s %8s %10s %14s %11s\n" case ranks threads "wall s" "designs/s" efficiency
base=""
for spec in "1x1 1 1" "1x2 1 2" "2x1 2 1"; do
  read -r name ranks threads <<<"$spec"
  read -r _ _ _ secs < <(run "$name" "$ranks" "$threads")
  rate=$(awk -v n="$points" -v s="$secs" 'BEGIN { print n / s }')
  [ -z "$base" ] && base=$rate
  eff=$(awk -v r="$rate" -v k="$ranks" -v t="$threads" -v b="$base" 'BEGIN { print r / (k * t * b) }')
  printf "%-16s %6d %8d %10.2f %14.0f %11.2f\n" "$name" "$ranks" "$threads" "$secs" "$rate" "$eff"
done
for name in 1x2 2x1; do
  cmp -s "$work/1x1/${stem}_sweep.csv" "$work/$name/${stem}_sweep.csv" || { echo "sweep_ranks: $name's file differs from 1x1's" >&2; exit 1; }
done
echo "files: identical for every case"
