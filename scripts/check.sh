#!/usr/bin/env bash
# Mirrors CI (.ci/run calls this after installing system packages). Run it before pushing.
set -euo pipefail
cd "$(dirname "$0")/.."
export SOFTPCA_DATA="${SOFTPCA_DATA:-$(cd .. && pwd)/shared/data}"

echo "== cargo fmt"
cargo fmt --all --check

echo "== layering: no GUI/GPU crates below the apps"
bash scripts/check-layering.sh

echo "== cargo clippy"
cargo clippy --workspace --all-targets --release -- -D warnings

echo "== tests (the README's test command)"
cargo test --workspace --release

echo "== fuzz smoke (each target briefly; only with nightly + cargo-fuzz, says so when it skips)"
bash scripts/fuzz-smoke.sh "${FUZZ_SMOKE_SECONDS:-20}"
