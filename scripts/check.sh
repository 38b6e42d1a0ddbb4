#!/usr/bin/env bash
# Mirrors CI (.ci/run calls this after installing system packages). Run it before pushing.
set -euo pipefail
cd "$(dirname "$0")/.."
export SOFTPCA_DATA="${SOFTPCA_DATA:-$(cd .. && pwd)/shared/data}"

echo "== cargo fmt"
cargo fmt --all --check

echo "== layering: crate order, no GUI/GPU crates in the libraries, no import cycles between files"
bash scripts/check-layering.sh

echo "== no libclang in the default build (nothing may pull in bindgen or clang-sys)"
if cargo tree --workspace -e normal,build | grep -E 'bindgen|clang-sys'; then
  echo "the default dependency graph needs libclang (see above)" >&2
  exit 1
fi

echo "== cargo clippy"
cargo clippy --workspace --all-targets --release -- -D warnings
cargo clippy -p softpca-perceptual -p softpca -p softpca-tests --all-targets --release --features softpca-tests/qhull -- -D warnings

echo "== docs: every library's documentation without warnings"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --release

echo "== the libraries without the training stack (feature train off)"
cargo clippy -p softpca -p softpca-edit --no-default-features --all-targets --release -- -D warnings

echo "== a renderer's crate outside the workspace, using softpca by path (examples/renderer-consumer)"
cargo build --release --locked --manifest-path examples/renderer-consumer/Cargo.toml --target-dir "${CARGO_TARGET_DIR:-target}"

echo "== tests (the README's test command)"
cargo test --workspace --release

echo "== convex hulls against Qhull (feature qhull: bundled C + bindgen, needs libclang-dev)"
cargo test --release -p softpca-tests --features qhull hull

echo "== Mitsuba 3 reads and renders our RGL export (tests/mitsuba; SKIPPED without its venv outside CI)"
bash scripts/mitsuba-check.sh

echo "== fuzz smoke (each target briefly; only with nightly + cargo-fuzz, says so when it skips)"
bash scripts/fuzz-smoke.sh "${FUZZ_SMOKE_SECONDS:-20}"

# Last, in its own target folder: rustdoc's JSON needs RUSTC_BOOTSTRAP=1, and build scripts that
# watch that variable (proc-macro2, anyhow, thiserror) would otherwise rebuild everything above.
echo "== public API against the committed listing (api/; after a deliberate change: bash scripts/api-listing.sh --write)"
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}/api-json" bash scripts/api-listing.sh
