#!/usr/bin/env bash
# Runs the libFuzzer targets (built with ASan + UBSan by scripts/sanitize.sh into build-asan/)
# on corpora seeded from problems/, tests/fuzz/seeds/, tests/fuzz/regressions/ and the public
# maps in ../shared/data (read from there; the corpora live in build-asan/fuzz/, never in the repo).
#
#   scripts/fuzz.sh [--seconds N | --runs N] [--jobs J] [--max-len BYTES] [TARGET ...]
#
# Default: 60 s per target, two targets at a time (CI). The long run: --runs 1000000.
# Each input may take 10 s and 2 GB at most. A crash, leak, undefined behaviour, timeout or
# out-of-memory stops that target with its input in build-asan/fuzz/findings/TARGET/, and
# fuzz.sh fails: fix it, and add the input to tests/fuzz/regressions/TARGET/.
set -euo pipefail
cd "$(dirname "$0")/.."
limit=(-max_total_time=60)
jobs=2
max_len=65536
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) limit=(-max_total_time="$2"); shift 2 ;;
    --runs) limit=(-runs="$2"); shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --max-len) max_len="$2"; shift 2 ;;
    -*) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -eq 0 ] && targets=(steady_problem design_problem efficiency_map duty_csv catalogue cycle_problem trace_csv power_range topology_problem engine_csv)
for t in "${targets[@]}"; do
  [ -x build-asan/tests/fuzz/fuzz_"$t" ] || { scripts/sanitize.sh --no-tests; break; }
done
shared=../shared/data
work=build-asan/fuzz
mkdir -p "$work"

seed() {  # TARGET CORPUS
  local t=$1 c=$2
  mkdir -p "$c"
  cp -n tests/fuzz/regressions/"$t"/* tests/fuzz/seeds/"$t"/* "$c"/ 2>/dev/null || true
  rm -f "$c"/README.md
  case "$t" in
    steady_problem|design_problem|cycle_problem|power_range|topology_problem) cp -n problems/*.toml "$c"/ ;;
    trace_csv) cp -n problems/cycles/*.csv "$c"/ ;;
    # the shipped engine files cut to their first 16 kB (the fuel map is 150 kB)
    engine_csv) for m in problems/engines/*.csv; do [ -f "$c/$(basename "$m")" ] || head -c 16000 "$m" >"$c/$(basename "$m")"; done ;;
    duty_csv) cp -n problems/*.csv "$c"/ ;;
    # the public maps cut to their first 16 kB: a whole 100 kB map is slow to run and no richer
    efficiency_map) [ -d "$shared/efficiency-maps" ] && for m in "$shared"/efficiency-maps/*map*.csv; do [ -f "$c/$(basename "$m")" ] || head -c 16000 "$m" >"$c/$(basename "$m")"; done ;;
    catalogue) [ -d "$shared/efficiency-maps" ] && find "$shared/efficiency-maps" -name '*catalogue*.csv' -exec cp -n {} "$c"/ \; ;;
  esac
  return 0
}

run() {  # TARGET
  local t=$1 c="$work/corpus/$1" f="$work/findings/$1" log="$work/$1.log"
  seed "$t" "$c"
  mkdir -p "$f"
  # The problem files name their base machine and duty files relative to problems/.
  local rc=0
  ( cd problems && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
      ../build-asan/tests/fuzz/fuzz_"$t" "${limit[@]}" -timeout=10 -rss_limit_mb=2048 -max_len="$max_len" \
      -print_final_stats=1 -artifact_prefix="../$f/" "../$c" ) >"$log" 2>&1 || rc=$?
  local runs
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  local secs
  secs=$(grep -o 'Done [0-9]* runs in [0-9]* second' "$log" | grep -o 'in [0-9]*' | grep -o '[0-9]*' || echo "?")
  local cov
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  if [ "$rc" -eq 0 ]; then
    echo "fuzz $t: $runs runs in $secs s, coverage $cov, no finding"
  else
    echo "fuzz $t: FINDING (exit $rc) — input in $f/, log $log:" >&2
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "$log" | head -8 >&2
    return 1
  fi
}

status=0
pids=()
for t in "${targets[@]}"; do
  run "$t" &
  pids+=($!)
  if [ ${#pids[@]} -ge "$jobs" ]; then
    wait "${pids[0]}" || status=1
    pids=("${pids[@]:1}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || status=1; done
exit $status
