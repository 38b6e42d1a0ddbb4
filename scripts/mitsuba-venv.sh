#!/usr/bin/env bash
# A Python virtual environment with Mitsuba 3 (CPU variants scalar_rgb / scalar_spectral) and
# numpy, for the Mitsuba check (scripts/mitsuba-check.sh). From PyPI; nothing else is needed.
#   scripts/mitsuba-venv.sh [DIR]   (default: ${CARGO_TARGET_DIR:-target}/mitsuba-venv)
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${1:-${CARGO_TARGET_DIR:-target}/mitsuba-venv}"
if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c "import mitsuba, numpy" 2>/dev/null; then
  exit 0
fi
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check mitsuba==3.9.1 numpy==2.4.6
"$venv/bin/python" -c "import mitsuba as mi; mi.set_variant('scalar_rgb'); mi.set_variant('scalar_spectral')"
echo "mitsuba-venv: ready at $venv"
