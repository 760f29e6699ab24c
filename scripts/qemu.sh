#!/usr/bin/env bash
# One emulated robot chip: QEMU's model of BOARD running KERNEL, its first UART (the servo
# bus) on SERIAL0 and its second (the PC's link, or the experiment's telemetry) on SERIAL1,
# as QEMU's -serial takes them (file:PATH, a /dev/pts path, pty). The one place the boards'
# QEMU command lines are written: scripts/firmware.sh, scripts/hil.sh and `cargo run` in
# firmware/ (its runner) all start the chip through it; the boards are in scripts/boards.sh.
#
# Under -icount shift=0 the chip's clock advances one nanosecond per instruction while it
# runs (and with the host's while it sleeps, QEMU's sleep=on), so SysTick counts
# instructions; semihosting gives it the host's stdout and its exit status.
#
#     bash scripts/qemu.sh m3|m4f SERIAL0 SERIAL1 KERNEL
set -euo pipefail
[ $# -eq 4 ] || { sed -n '2,11p' "$0" >&2; exit 2; }
source "$(dirname "$0")/boards.sh"
board "$1" qemu.sh
exec qemu-system-arm "${machine[@]}" -nographic -monitor none \
  -semihosting-config enable=on,target=native -icount shift=0 \
  -serial "$2" -serial "$3" -kernel "$4"
