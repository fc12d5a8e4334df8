#!/usr/bin/env bash
# Sets up and runs every test of the project (the README's second command; .ci/run calls it).
# Needs only a Rust toolchain (rustup's cargo with rustfmt and clippy) on a fresh machine.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never
step() { printf '\n== %s ==\n' "$*"; }

step "toolchain"
cargo --version
rustup component add rustfmt clippy >/dev/null 2>&1 || true

step "format (cargo fmt --check)"
cargo fmt --all -- --check

step "lint (cargo clippy -D warnings)"
cargo clippy --workspace --all-targets -- -D warnings

step "tests (cargo test: every default member; the py crate is tested by scripts/test-python.sh below)"
cargo test --no-fail-fast 2>&1 | tee target/cargo-test.log
# cargo exits non-zero on failure above (pipefail); print the totals for the log reader
grep -E '^test result:' target/cargo-test.log | awk '{p+=$4; f+=$6; i+=$8} END {printf "\nrust: %d passed, %d failed, %d skipped\n", p, f, i}'

if [ -f scripts/test-python.sh ]; then
  step "python package (maturin build, ruff, stubtest, pytest)"
  bash scripts/test-python.sh
fi
