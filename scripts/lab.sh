# What scripts/hil.sh and scripts/soak.sh share to run an emulated lab, sourced by both.

# lab_lf: sets `lf` to $LF_BIN (the tests pass theirs), or builds lf-cli and uses its binary.
lab_lf() {
  lf=${LF_BIN:-}
  if [ -z "$lf" ]; then
    cargo build --release --quiet -p lf-cli
    lf=target/release/lf
  fi
}

# lab_work KEEP: sets `work` to KEEP, or to a temporary folder, and `pids` to none; at exit
# every process in `pids` is stopped and a temporary `work` removed.
lab_work() {
  lab_keep=$1
  work=${lab_keep:-$(mktemp -d)}
  mkdir -p "$work"
  pids=()
  trap lab_cleanup EXIT
}

lab_cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [ -n "$lab_keep" ] || rm -rf "$work"
}

# free_udp_port: a UDP port free on loopback now, for the emulated Vicon stream, below the
# kernel's ephemeral range (scripts/free_udp_port.py says why).
free_udp_port() {
  python3 "$(dirname "${BASH_SOURCE[0]}")/free_udp_port.py"
}
