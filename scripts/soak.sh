#!/usr/bin/env bash
# A long drive: `lf drive` against `lf plant` (emulated servos on pseudo-terminals, the
# emulated Vicon with its noise) for M minutes, a marching chain of N robots at HZ, its MCAP
# log written and replayed. Ends with exactly one line
#
#   soak: minutes=M ticks=T missed=X lateness_p99_us=A latency_p99_us=B rss_start_kb=C rss_end_kb=D mcap_ok=yes|no worst_true_e_d_mm=E
#
# rss_start_kb is lf drive's resident memory one minute in (half-way for a run of less than
# two minutes), rss_end_kb its last sample before the end (sampled every 5 s); mcap_ok is yes
# when `lf replay` recomputes every tick of the log bit for bit; worst_true_e_d_mm the worst
# |e_d| of any edge over the last 2 s, from the plant's true poses. Exits 1, after the line,
# if the memory grew by more than 1,024 kB after the first minute, the log is not reproduced,
# or the drive did not end normally. Options:
#
#   --minutes M    how long (default 30)
#   --robots N     the chain's robots (default 10, at least 2)
#   --rate HZ      the loop's rate and the Vicon's (default 100)
#   --keep DIR     keep the scenario, the outputs and the log in DIR
#
# LF_BIN names an `lf` binary to use instead of building one.
#
#     bash scripts/soak.sh [--minutes M] [--robots N] [--rate HZ] [--keep DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=30 robots=10 rate=100 keep=""
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes=$2; shift 2 ;;
    --robots) robots=$2; shift 2 ;;
    --rate) rate=$2; shift 2 ;;
    --keep) keep=$2; shift 2 ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "soak: unknown option $1" >&2; exit 2 ;;
  esac
done
number() { [[ "$2" =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "soak: --$1 $2: expected a positive number" >&2; exit 2; }; }
number minutes "$minutes"; number rate "$rate"
[[ "$robots" =~ ^[0-9]+$ ]] && [ "$robots" -ge 2 ] || { echo "soak: --robots $robots: a whole number, at least 2 (a formation)" >&2; exit 2; }
awk -v m="$minutes" -v r="$rate" 'BEGIN { exit !(m > 0 && r > 0) }' || { echo "soak: --minutes and --rate must be positive" >&2; exit 2; }

source scripts/lab.sh
lab_lf
lab_work "$keep"

secs=$(awk -v m="$minutes" 'BEGIN { printf "%.3f", m * 60 }')
period=$(awk -v r="$rate" 'BEGIN { printf "%.6f", 1 / r }')
# The chain: each robot 0.4 m behind the one before (Corollary 4, marching), started there,
# the leader on the paper's circle; the gains of scenarios/chain10.toml.
{
  echo "name = \"soak\""
  echo "description = \"a marching chain of $robots for the soak\""
  echo "period_secs = $period"
  echo "duration_secs = $secs"
  echo "[leader]"
  echo "initial_pose = [0.445, -0.032, -0.02]"
  echo "[leader.trajectory]"
  echo "type = \"circle\""
  echo "radius = 0.7"
  echo "period_secs = 20.0"
  for i in $(seq 1 $((robots - 1))); do
    parent=$([ "$i" = 1 ] && echo leader || echo "m$((i - 1))")
    echo "[[followers]]"
    echo "name = \"m$i\""
    echo "follows = \"$parent\""
    echo "initial_pose = [$(awk -v i="$i" 'BEGIN { printf "%.3f", 0.445 - 0.4 * i }'), -0.032, 0.0]"
    echo "gains = { k_d = 0.25, k_alpha = 0.07, k_theta = 0.07 }"
    echo "formation = { mode = \"marching\", distance = 0.4 }"
    echo "min_distance = 0.1"
  done
} >"$work/soak.toml"

port=$(free_udp_port)
"$lf" plant "$work/soak.toml" --vicon-to "127.0.0.1:$port" --rate "$rate" >"$work/plant.out" 2>"$work/plant.err" &
plant=$!
pids+=("$plant")
for _ in $(seq 200); do grep -q '^vicon ' "$work/plant.out" 2>/dev/null && break; sleep 0.05; done
grep -q '^vicon ' "$work/plant.out" || { echo "soak: lf plant did not start:" >&2; cat "$work/plant.err" >&2; exit 1; }
buses=()
while read -r _ robot path; do buses+=(--bus "$robot=$path"); done < <(grep '^bus ' "$work/plant.out")

"$lf" drive "$work/soak.toml" --vicon "127.0.0.1:$port" "${buses[@]}" --mcap "$work/soak.mcap" \
  >"$work/drive.out" 2>"$work/drive.err" &
drive=$!
pids+=("$drive")
# Resident memory every 5 s, with the seconds since the start.
start=$(date +%s)
while kill -0 "$drive" 2>/dev/null; do
  rss=$(awk '/^VmRSS:/ { print $2 }' "/proc/$drive/status" 2>/dev/null || true)
  [ -n "$rss" ] && echo "$(($(date +%s) - start)) $rss" >>"$work/rss"
  sleep 5
done
status=0
wait "$drive" || status=$?
kill -INT "$plant"
wait "$plant" || true

settle=$(awk -v s="$secs" 'BEGIN { print (s >= 120 ? 60 : s / 2) }')
rss_start=$(awk -v t="$settle" '$1 >= t { print $2; exit }' "$work/rss")
rss_end=$(tail -n 1 "$work/rss" | awk '{ print $2 }')
timing=$(grep '^timing: ' "$work/drive.out" || true)
field() { sed -n "s/.* $1=\([^ ]*\).*/\1/p" <<<" $timing"; }
mcap_ok=no
if [ "$status" = 0 ] && "$lf" replay "$work/soak.mcap" >"$work/replay.out" 2>&1; then mcap_ok=yes; fi
worst=$(awk '/^true error/ {
    for (i = 1; i <= NF; i++) if ($i == "worst_2s") { split($(i + 1), d, "=") }
    d[2] = d[2] < 0 ? -d[2] : d[2]; if (d[2] > w) w = d[2]
  } END { printf "%.3f", w * 1000 }' "$work/plant.out")
echo "soak: minutes=$minutes ticks=$(field ticks) missed=$(field missed) lateness_p99_us=$(field lateness_p99_us) latency_p99_us=$(field latency_p99_us) rss_start_kb=${rss_start:-?} rss_end_kb=${rss_end:-?} mcap_ok=$mcap_ok worst_true_e_d_mm=$worst"

fail=0
if [ "$status" != 0 ]; then
  echo "soak: lf drive exited $status:" >&2
  cat "$work/drive.err" >&2
  fail=1
fi
if [ "$mcap_ok" != yes ]; then
  echo "soak: the log was not reproduced:" >&2
  cat "$work/replay.out" >&2 || true
  fail=1
fi
if [ -z "${rss_start:-}" ] || [ $((rss_end - rss_start)) -gt 1024 ]; then
  echo "soak: lf drive's memory grew after the first minute: ${rss_start:-?} → ${rss_end:-?} kB" >&2
  fail=1
fi
exit "$fail"
