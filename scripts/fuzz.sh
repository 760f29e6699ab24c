#!/usr/bin/env bash
# Coverage-guided fuzzing of every input surface (fuzz/fuzz_targets): each target for SECONDS
# (default 60). The corpora live in fuzz/corpus/<target> and are kept small (-max_len, cmin),
# so that every run replays what earlier ones found (tests/fuzz_corpus.rs replays them in
# `cargo test` too). With --smoke each target fuzzes a temporary copy of its corpus, so the
# checkout is left as it was.
# Needs the nightly toolchain and cargo-fuzz: installed here when missing.
#
#     bash scripts/fuzz.sh [SECONDS] [--smoke]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
smoke="${2:-}"
rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal
cargo fuzz --version >/dev/null 2>&1 || cargo install cargo-fuzz --locked
for t in $(cargo +nightly fuzz list); do
  if [ "$smoke" = "--smoke" ]; then
    # libFuzzer writes new inputs into its first corpus folder: a copy, thrown away after.
    fresh=$(mktemp -d)
    if [ -d "fuzz/corpus/$t" ]; then cp -R "fuzz/corpus/$t/." "$fresh/"; fi
    dirs=("$fresh")
  else
    mkdir -p "fuzz/corpus/$t"
    dirs=("fuzz/corpus/$t")
  fi
  # The shipped scenarios seed the TOML target (read only), so its mutations start from real
  # files.
  if [ "$t" = scenario_toml ]; then dirs+=("scenarios"); fi
  printf '\n-- %s, %s s\n' "$t" "$secs"
  log=$(mktemp)
  status=0
  cargo +nightly fuzz run --release "$t" "${dirs[@]}" -- \
    -max_total_time="$secs" -max_len=4096 -print_final_stats=1 >"$log" 2>&1 || status=$?
  grep -E '^(Done|stat::number_of_executed_units|stat::new_units_added)|#[0-9]+ *DONE' "$log" || true
  if [ "$status" != 0 ]; then
    tail -n 40 "$log" >&2
    echo "fuzz: $t failed (exit $status); a crash input is in fuzz/artifacts/$t" >&2
    exit 1
  fi
  rm -f "$log"
  if [ "$smoke" = "--smoke" ]; then
    rm -rf "$fresh"
  else
    cargo +nightly fuzz cmin --release "$t" "fuzz/corpus/$t" >/dev/null 2>&1 || true
  fi
  if [ -d "fuzz/corpus/$t" ]; then
    echo "corpus: $(find "fuzz/corpus/$t" -type f | wc -l) inputs, $(du -sh "fuzz/corpus/$t" | cut -f1)"
  fi
done
