#!/usr/bin/env bash
# Mitsuba 3 itself reads `softpca export --rgl` files and renders what `softpca render --path-trace`
# renders (tests/mitsuba/check_rgl.py): four reference materials and one edited material.
# In CI (CI=true) the virtual environment is made (scripts/mitsuba-venv.sh) and a missing Mitsuba
# fails; elsewhere the check prints a SKIPPED line when the environment is absent.
#   scripts/mitsuba-check.sh [extra arguments for check_rgl.py, e.g. --render-spp 1024]
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
venv="${SOFTPCA_MITSUBA_VENV:-$target/mitsuba-venv}"
require=()
if [ "${CI:-}" = true ]; then
  bash scripts/mitsuba-venv.sh "$venv"
  require=(--require)
fi
if [ ! -x "$venv/bin/python" ]; then
  echo "SKIPPED: Mitsuba 3 check: no Python environment at $venv (bash scripts/mitsuba-venv.sh)"
  exit 0
fi
export SOFTPCA_DATA="${SOFTPCA_DATA:-$(cd .. && pwd)/shared/data}"
cargo build --release --quiet -p softpca-cli
bin="$target/release/softpca"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
tables=()
for m in beige-fabric chrome blue-acrylic gold-metallic-paint; do
  "$bin" tabulate --material "$m" -o "$work/$m.binary" 2>/dev/null
  tables+=("$work/$m.binary")
done
# An edited material, with the models the test suite trained (target/softpca-test-cache).
if "$bin" edit "$work/blue-acrylic.binary" --set glossy=0.3 -o "$work/edited.binary" \
    --cache-dir "$target/softpca-test-cache" >/dev/null 2>"$work/edit.log"; then
  tables+=("$work/edited.binary")
elif [ "${CI:-}" = true ]; then
  cat "$work/edit.log" >&2
  exit 1
else
  echo "mitsuba-check: no trained models in $target/softpca-test-cache; the edited material is left out"
fi
"$venv/bin/python" tests/mitsuba/check_rgl.py --softpca "$bin" --work "$work/check" "${require[@]}" \
  "${tables[@]}" "$@"
