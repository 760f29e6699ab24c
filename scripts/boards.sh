# The boards the firmware runs on, sourced by scripts/qemu.sh, firmware.sh and hil.sh: each
# board's Rust target, its QEMU machine, and the firmware built for it.
#
#   m3   thumbv7m-none-eabi     lm3s6965evb   (TI LM3S6965, Cortex-M3, no FPU; the LPC1768's class)
#   m4f  thumbv7em-none-eabihf  netduinoplus2 (ST STM32F405, Cortex-M4F, single-precision FPU)

# board BOARD WHO: sets `target` and `machine` (QEMU's arguments) for BOARD, or exits 2 with
# WHO's message.
board() {
  case "$1" in
    m3) target=thumbv7m-none-eabi machine=(-cpu cortex-m3 -machine lm3s6965evb) ;;
    m4f) target=thumbv7em-none-eabihf machine=(-machine netduinoplus2) ;;
    *) echo "$2: --board '$1' is not m3 or m4f" >&2; exit 2 ;;
  esac
}

# build_firmware: both of the firmware's binaries for `target`, in
# firmware/target/$target/release (lf-firmware, chip); QEMU checked for first.
build_firmware() {
  command -v qemu-system-arm >/dev/null || { echo "qemu-system-arm is missing (scripts/check.sh installs it)" >&2; exit 2; }
  (cd "$(dirname "${BASH_SOURCE[0]}")/../firmware" && env -u CARGO_TARGET_DIR cargo build --release --quiet --target "$target")
}
