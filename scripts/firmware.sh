#!/usr/bin/env bash
# Experiment 1 on the robot's chip: builds the firmware's table-driven binary for BOARD and
# runs it in QEMU (scripts/qemu.sh), printing its figures, among them
#
#   board: …
#   instructions per sample: median A, max B
#   flash: F bytes (…)
#   stack: high-water mark S bytes
#
# Options:
#   --board m3|m4f   m3: thumbv7m-none-eabi on the lm3s6965evb (the default); m4f:
#                    thumbv7em-none-eabihf on the netduinoplus2 (hardware FPU)
#   --out DIR        keep the servo bus (DIR/uart0.bin) and the telemetry (DIR/uart1.bin)
#                    there (default: a temporary folder, removed)
#
# `cd firmware && cargo run --release` runs the same for the M3.
#
#     bash scripts/firmware.sh [--board m3|m4f] [--out DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
board=m3 out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --board) board=${2:?--board needs m3 or m4f}; shift 2 ;;
    --out) out=${2:?--out needs a folder}; shift 2 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "firmware.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
source scripts/boards.sh
board "$board" firmware.sh
build_firmware
keep=$out
out=${out:-$(mktemp -d)}
mkdir -p "$out"
[ -n "$keep" ] || trap 'rm -rf "$out"' EXIT
# The run takes under a second of the host's time; 120 s means it hung.
timeout 120 bash scripts/qemu.sh "$board" "file:$out/uart0.bin" "file:$out/uart1.bin" \
  "firmware/target/$target/release/lf-firmware"
