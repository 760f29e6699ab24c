#!/usr/bin/env bash
# One emulated robot chip: QEMU's model of BOARD running KERNEL, its first UART (the servo
# bus) on SERIAL0 and its second (the PC's link, or the experiment's telemetry) on SERIAL1,
# as QEMU's -serial takes them (file:PATH, a /dev/pts path, pty). The one place the boards'
# QEMU command lines are written: scripts/firmware.sh, scripts/hil.sh and `cargo run` in
# firmware/ (its runner) all start the chip through it.
#
#   m3   lm3s6965evb   (TI LM3S6965, Cortex-M3, no FPU; the paper's LPC1768 class)
#   m4f  netduinoplus2 (ST STM32F405, Cortex-M4F, single-precision FPU)
#
# Under -icount shift=0 the chip's clock advances one nanosecond per instruction while it
# runs (and with the host's while it sleeps, QEMU's sleep=on), so SysTick counts
# instructions; semihosting gives it the host's stdout and its exit status.
#
#     bash scripts/qemu.sh m3|m4f SERIAL0 SERIAL1 KERNEL
set -euo pipefail
[ $# -eq 4 ] || { sed -n '2,15p' "$0" >&2; exit 2; }
case "$1" in
  m3) machine=(-cpu cortex-m3 -machine lm3s6965evb) ;;
  m4f) machine=(-machine netduinoplus2) ;;
  *) echo "qemu.sh: board '$1' is not m3 or m4f" >&2; exit 2 ;;
esac
exec qemu-system-arm "${machine[@]}" -nographic -monitor none \
  -semihosting-config enable=on,target=native -icount shift=0 \
  -serial "$2" -serial "$3" -kernel "$4"
