#!/usr/bin/env bash
# The one test command: installs what a fresh machine lacks, then runs every check.
# Format, lints with -D warnings, all Rust tests (release: the fuzz targets' committed corpora
# replayed among them) with the firmware run on both
# emulated boards (QEMU: the Cortex-M3 and the Cortex-M4F), a 2-minute soak of lf drive against lf plant, the no_std crates
# built for thumbv7m-none-eabi, then the Python
# package built and installed into .venv, its type stubs checked against it (mypy's stubtest)
# and its pytest suite (against ROBOTIS's SDK too, and every command and snippet of the docs).
set -euo pipefail
cd "$(dirname "$0")/.."
# What the checkout looks like before: the checks must leave it as they found it.
tree_before=$(git status --porcelain 2>/dev/null || true)

# Each step's header says how long the checks have run so far (bash's SECONDS), so that a
# slow step shows in the log.
step() { printf '\n== [%dm%02ds] %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*"; }

step "toolchain: rustfmt, clippy, thumbv7m-none-eabi (board m3), thumbv7em-none-eabihf (board m4f)"
rustup component list --installed | grep -q '^rustfmt' || rustup component add rustfmt
rustup component list --installed | grep -q '^clippy' || rustup component add clippy
for target in thumbv7m-none-eabi thumbv7em-none-eabihf; do
  rustup target list --installed | grep -qx "$target" || rustup target add "$target"
done

step "qemu-system-arm (the firmware's emulated boards: lm3s6965evb, netduinoplus2)"
if ! command -v qemu-system-arm >/dev/null; then
  sudo_=""; [ "$(id -u)" = 0 ] || sudo_="sudo"
  $sudo_ apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_ apt-get install -y -qq qemu-system-arm >/dev/null
fi
qemu-system-arm --version | head -1

step "cargo fmt --check"
cargo fmt --all --check
cargo fmt --check --manifest-path firmware/Cargo.toml

step "cargo clippy -D warnings (with ROS 2 over DDS, and lf without it as the first cargo run builds it)"
cargo clippy --workspace --all-targets --release --features lf-cli/ros2 -- -D warnings
cargo clippy -p lf-cli --all-targets --release -- -D warnings
(cd firmware && cargo clippy --release -- -D warnings && cargo clippy --release --target thumbv7em-none-eabihf -- -D warnings)

step "cargo test (release; tests/firmware.rs and hil.rs run the firmware on both boards in QEMU and must not skip)"
LF_REQUIRE_QEMU=1 cargo test --workspace --release --features lf-cli/ros2

step "soak: lf drive against lf plant for 2 minutes, 10 robots at 100 Hz, its memory flat and its log replayed (scripts/soak.sh)"
# lf as the README's first command builds it (without DDS), for the soak and for pytest. While
# the soak runs (a loop at 100 Hz: two cores mostly idle for two minutes), lf-ros2, the binary
# of lf's ROS 2 commands that pytest runs, builds beside it at the lowest priority; the checks
# wait for it after the soak and stop if it failed.
cargo build --release --quiet -p lf-cli
nice -n 19 cargo build --release --quiet -p lf-cli --features ros2 --bin lf-ros2 &
lf_ros2_build=$!
LF_BIN=target/release/lf bash scripts/soak.sh --minutes 2
wait "$lf_ros2_build"

step "lf-core and lf-dynamixel for the Cortex-M3 (no_std, no allocator)"
cargo build -p lf-core -p lf-dynamixel --release --target thumbv7m-none-eabi

step "python: .venv with the package and its test dependencies (pyproject.toml)"
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q ".[test,dask]"

step "mypy stubtest: the type stubs match the native module and leader_follower.dynamixel"
.venv/bin/python -m mypy.stubtest leader_follower._native leader_follower.dynamixel

step "pytest"
.venv/bin/python -m pytest -q python/tests

step "the checkout is as the checks found it"
tree_after=$(git status --porcelain 2>/dev/null || true)
if [ "$tree_before" != "$tree_after" ]; then
  echo "the checks changed the work tree:" >&2
  diff <(echo "$tree_before") <(echo "$tree_after") >&2 || true
  exit 1
fi
echo "unchanged"
step "done"
