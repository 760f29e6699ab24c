#!/usr/bin/env bash
# The one test command: installs what a fresh machine lacks, then runs every check.
# Format, lints with -D warnings, all Rust tests (release), the Cortex-M3 build of lf-core,
# then the Python package built and installed into .venv and its pytest suite.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n== %s\n' "$*"; }

step "toolchain: rustfmt, clippy, thumbv7m-none-eabi"
rustup component list --installed | grep -q '^rustfmt' || rustup component add rustfmt
rustup component list --installed | grep -q '^clippy' || rustup component add clippy
rustup target list --installed | grep -qx thumbv7m-none-eabi || rustup target add thumbv7m-none-eabi

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy -D warnings"
cargo clippy --workspace --all-targets --release -- -D warnings

step "cargo test (release)"
cargo test --workspace --release

step "lf-core for the Cortex-M3 (no_std, no allocator)"
cargo build -p lf-core --release --target thumbv7m-none-eabi

step "python: .venv with the package and its test dependencies (pyproject.toml)"
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q ".[test]"

step "pytest"
.venv/bin/python -m pytest -q python/tests
