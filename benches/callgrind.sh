#!/usr/bin/env bash
# Instructions per call of the follower law and its baselines under callgrind: repeatable on a
# shared machine, unlike wall time. Needs valgrind (Debian: apt-get install valgrind).
#     bash benches/callgrind.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --profile profiling -q --example control_cost
out=$(mktemp)
trap 'rm -f "$out"' EXIT
valgrind --tool=callgrind --callgrind-out-file="$out" target/profiling/examples/control_cost >/dev/null 2>&1
# Inclusive counts of each run_* loop per call (100,000 calls × 5 repeats, see
# examples/control_cost.rs), less the loop and input cost (run_inputs_only).
callgrind_annotate --inclusive=yes "$out" 2>/dev/null |
  grep -E '^ *[0-9,]+ .*control_cost\.rs:control_cost::run_' |
  sed -E 's/^ *([0-9,]+) .*::run_([a-z_0-9]+).*/\2 \1/' | tr -d ',' |
  awk '{ n[$1] = $2 / 500000 } END {
         base = n["inputs_only"]
         for (k in n) if (k != "inputs_only") printf "%-40s %6.0f instructions/call\n", k, n[k] - base
       }' | sort
