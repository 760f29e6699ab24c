#!/usr/bin/env bash
# Hardware in the loop, in wall-clock time: `lf plant` (every robot's emulated servos and the
# emulated Vicon), one emulated chip per robot (scripts/qemu.sh: the firmware's `chip` binary
# on the board --board names, its PC link to `lf drive` on a pseudo-terminal, its servo bus to
# that robot's servos in the plant), and `lf drive` sending each chip its frames. Ends with
# exactly one line
#
#   hil: board=B robots=N chips=M worst_true_e_d_mm=A worst_true_e_alpha=B worst_true_e_theta=C instr_per_frame_median=D
#
# (the worst absolute true errors of any edge over the last 2 s, from the plant's true poses;
# the chips' instructions a frame, as they acknowledged them). Options:
#
#   --board m3|m4f   the chips' board: m3 the Cortex-M3 (lm3s6965evb, the default), m4f the
#                    Cortex-M4F (netduinoplus2, hardware FPU)
#   --duration S     run S seconds (default: the scenario's)
#   --edge           the followers' chips run their own edge law (mcu-edge:), not the PC's
#   --cut-pc S       stop lf drive with SIGKILL after S s (the PC's link gone: the chips'
#                    watchdogs must stop the wheels)
#   --keep DIR       keep the plant's bus capture, the logs and the chips' output in DIR
#   --no-noise       the plant's Vicon sends the true poses
#
# LF_BIN names an `lf` binary to use instead of building one (the tests pass theirs).
#
# The chips run under `-icount shift=0` (sleep=on, QEMU's default): one nanosecond of the chip's
# time per instruction while it computes, the host's clock while it sleeps between frames, so
# its watchdog keeps wall-clock periods and its SysTick counts a frame's instructions.
#
#     bash scripts/hil.sh SCENARIO [--board m3|m4f] [--duration S] [--edge] [--cut-pc S] [--keep DIR] [--no-noise]
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 1 ] || { sed -n '2,31p' "$0" >&2; exit 2; }
scenario=$1
shift
board=m3 duration="" edge=0 cut="" keep="" noise=()
while [ $# -gt 0 ]; do
  case "$1" in
    --board) board=${2:?--board needs m3 or m4f}; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --edge) edge=1; shift ;;
    --cut-pc) cut=$2; shift 2 ;;
    --keep) keep=$2; shift 2 ;;
    --no-noise) noise=(--no-noise); shift ;;
    *) echo "hil: unknown option $1" >&2; exit 2 ;;
  esac
done
source scripts/boards.sh
board "$board" hil

source scripts/lab.sh
lab_lf
build_firmware
chip=firmware/target/$target/release/chip

lab_work "$keep"
mkdir -p "$work/bus"

# A free UDP port on loopback for the Vicon stream.
port=$(free_udp_port)

"$lf" plant "$scenario" --vicon-to "127.0.0.1:$port" --capture "$work/bus" "${noise[@]}" >"$work/plant.out" 2>"$work/plant.err" &
plant=$!
pids+=("$plant")
wait_for() { # FILE PATTERN: up to 10 s
  for _ in $(seq 200); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
  echo "hil: no '$2' in $1:" >&2; cat "$1" >&2; return 1
}
wait_for "$work/plant.out" '^vicon '

buses=()
robots=0
while read -r _ robot path; do
  robots=$((robots + 1))
  out="$work/chip-$robot.out"
  bash scripts/qemu.sh "$board" "$path" pty "$chip" >"$out" 2>&1 &
  pids+=("$!")
  wait_for "$out" 'label serial1'
  pc=$(sed -n 's/.*redirected to \(\/dev\/pts\/[0-9]*\) (label serial1).*/\1/p' "$out")
  wire=mcu
  if [ "$edge" = 1 ] && [ "$robots" -gt 1 ]; then wire=mcu-edge; fi
  buses+=(--bus "$robot=$wire:$pc")
done < <(grep '^bus ' "$work/plant.out")

args=("$scenario" --vicon "127.0.0.1:$port" "${buses[@]}")
[ -n "$duration" ] && args+=(--duration "$duration")
status=0
if [ -n "$cut" ]; then
  "$lf" drive "${args[@]}" >"$work/drive.out" 2>"$work/drive.err" &
  drive=$!
  sleep "$cut"
  kill -KILL "$drive" 2>/dev/null || true
  wait "$drive" 2>/dev/null || status=$?
  date +%s.%N >"$work/cut_at"
  sleep 1 # the chips' watchdogs have 3 periods; the plant keeps recording
else
  "$lf" drive "${args[@]}" >"$work/drive.out" 2>"$work/drive.err" || status=$?
fi
kill -INT "$plant"
wait "$plant" || true
if [ -z "$cut" ] && [ "$status" != 0 ]; then
  echo "hil: lf drive exited $status" >&2
  cat "$work/drive.out" "$work/drive.err" >&2
  exit 1
fi

# The worst of every edge's worst_2s figures, and the chips' median.
worst=$(awk '/^true error/ {
    for (i = 1; i <= NF; i++) if ($i == "worst_2s") { w = i }
    split($(w + 1), d, "="); split($(w + 2), a, "="); split($(w + 3), t, "=")
    d[2] = d[2] < 0 ? -d[2] : d[2]; a[2] = a[2] < 0 ? -a[2] : a[2]; t[2] = t[2] < 0 ? -t[2] : t[2]
    if (d[2] > md) md = d[2]; if (a[2] > ma) ma = a[2]; if (t[2] > mt) mt = t[2]
  } END { printf "worst_true_e_d_mm=%.3f worst_true_e_alpha=%.6f worst_true_e_theta=%.6f", md * 1000, ma, mt }' "$work/plant.out")
median=$(sed -n 's/.*instructions a frame median \([0-9-]*\).*/\1/p' "$work/drive.out")
chips=$(grep -c 'its chip answers' "$work/drive.out" || true)
echo "hil: board=$board robots=$robots chips=$chips $worst instr_per_frame_median=${median:--}"
