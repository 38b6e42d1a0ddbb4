#!/usr/bin/env bash
# The libraries' public API, one line per item (scripts/api-listing.pl over rustdoc's JSON), against
# the committed listing in api/. `--write` regenerates api/ after a deliberate API change;
# without it the script fails when the API differs from api/ and shows the difference.
#
# rustdoc's JSON output is unstable; RUSTC_BOOTSTRAP=1 lets the pinned stable toolchain
# (rust-version 1.95) produce it, so CI needs no nightly. The JSON format is the toolchain's; the
# listing is plain text and does not depend on it. Build scripts that watch RUSTC_BOOTSTRAP rerun
# when it changes, so check.sh gives this script a target folder of its own.
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-check}"
target="${CARGO_TARGET_DIR:-target}"
status=0
crates=(brdf-core softpca-basis softpca-perceptual softpca-edit softpca)
for crate in "${crates[@]}"; do
  RUSTC_BOOTSTRAP=1 cargo rustdoc --release -q -p "$crate" --lib -- -Z unstable-options --output-format json
done
all=()
for crate in "${crates[@]}"; do all+=("$target/doc/${crate//-/_}.json"); done
for crate in "${crates[@]}"; do
  json="$target/doc/${crate//-/_}.json"
  deps=()
  for other in "${all[@]}"; do [ "$other" != "$json" ] && deps+=("$other"); done
  listing=$(perl scripts/api-listing.pl "$json" "${deps[@]}")
  if [ "$mode" = "--write" ]; then
    mkdir -p api
    printf '%s\n' "$listing" > "api/$crate.txt"
    echo "api/$crate.txt: $(printf '%s\n' "$listing" | wc -l) items"
  elif ! diff -u "api/$crate.txt" <(printf '%s\n' "$listing") > /tmp/api-diff.$$ 2>&1; then
    echo "public API of $crate differs from api/$crate.txt (if deliberate: bash scripts/api-listing.sh --write):" >&2
    head -60 /tmp/api-diff.$$ >&2
    status=1
  fi
done
rm -f /tmp/api-diff.$$
[ "$mode" = "--write" ] || { [ $status -eq 0 ] && echo "public API unchanged"; }
exit $status
