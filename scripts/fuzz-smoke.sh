#!/usr/bin/env bash
# Run every fuzz target briefly (default 30 s each) on seeds made by our own code. Needs the
# nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`); without them it says so and exits 0,
# so CI passes on machines that lack them. A crash fails the script and leaves the input under
# fuzz/artifacts/TARGET/.
#   scripts/fuzz-smoke.sh [SECONDS] [TARGET...]
# Environment: FUZZ_SMOKE_SECONDS (default 30), FUZZ_SMOKE_SKIP=1 to skip.
set -euo pipefail
cd "$(dirname "$0")/.."

secs="${1:-${FUZZ_SMOKE_SECONDS:-30}}"
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(merl_reader set_request model_set envmap_exr session_resume rgl_reader)

if [ "${FUZZ_SMOKE_SKIP:-0}" = 1 ]; then
  echo "fuzz-smoke: skipped (FUZZ_SMOKE_SKIP=1)"
  exit 0
fi
if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "fuzz-smoke: skipped: no nightly toolchain (rustup toolchain install nightly)"
  exit 0
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
  echo "fuzz-smoke: skipped: cargo-fuzz not installed (cargo install cargo-fuzz)"
  exit 0
fi
export SOFTPCA_DATA="${SOFTPCA_DATA:-$(cd .. && pwd)/shared/data}"

# Seeds (≤ 64 KiB each), made by our own writers from the real data on small grids.
if [ ! -d fuzz/corpus/merl_reader ] || [ ! -d fuzz/corpus/session_resume ] || [ ! -d fuzz/corpus/rgl_reader ]; then
  echo "fuzz-smoke: generating seed corpora"
  cargo run --release --quiet -p softpca-tests --example make_fuzz_seeds -- fuzz/corpus
fi

echo "fuzz-smoke: building the targets"
cargo +nightly fuzz build -O >/dev/null

for t in "${targets[@]}"; do
  echo "== fuzz-smoke: $t for ${secs}s"
  mkdir -p "fuzz/corpus/$t"
  # -timeout: an input taking over 1 s is a failure; -rss_limit_mb/-malloc_limit_mb: an input that
  # makes a loader allocate past its documented bounds is one too.
  log="$(mktemp)"
  rc=0
  # (cargo-fuzz's default corpus is fuzz/corpus/$t, where the seeds are.)
  nice -n 10 cargo +nightly fuzz run -O "$t" -- \
    -max_total_time="$secs" -timeout=1 -rss_limit_mb=2048 -malloc_limit_mb=1024 \
    -print_final_stats=1 >"$log" 2>&1 || rc=$?
  grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|stat::peak_rss_mb|SUMMARY|==[0-9]+==)|panicked at" "$log" || true
  if [ "$rc" -ne 0 ]; then
    tail -40 "$log" >&2
    rm -f "$log"
    echo "fuzz-smoke: $t FAILED (input saved under fuzz/artifacts/$t/)" >&2
    exit 1
  fi
  rm -f "$log"
done
echo "fuzz-smoke: all targets ran without crashes"
