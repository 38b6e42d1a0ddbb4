#!/usr/bin/env bash
# Layering of the workspace, lowest first:
#
#   brdf-core <- softpca-basis <- softpca-perceptual <- softpca-edit <- softpca
#             <- { softpca-cli (crates/cli), softpca-editor (crates/editor-app) }
#
# (softpca-tests in tests/ may depend on anything; fuzz/ is its own workspace.) Checks, and exits
# non-zero naming the offender on any violation:
#   1. no GUI/GPU crate (egui, eframe, egui-wgpu, egui_plot, wgpu, wgpu-core, wgpu-hal, winit) in
#      the normal dependency tree of a library crate (cargo tree -e normal);
#   2. crate order (cargo metadata --no-deps): normal and build dependencies on workspace crates
#      go strictly down the list (never up, never sideways: cli and editor do not depend on each
#      other); dev-dependencies may go down too, never up or sideways;
#   3. no import cycle between the files of any crate's src/: "A imports B" for every crate::,
#      super:: and self:: path in code (not comments), resolved to the deepest existing module
#      file; every strongly connected component is listed with its edges (file:line).
#      Run alone on one directory: perl scripts/layering.pl files crates/softpca/src
# A layer crate that does not exist yet is skipped with a note. Needs cargo and perl only
# (no python, no jq); offline when the registry cache has the dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."

# One entry per level, lowest first; crates of the same level separated by spaces.
LAYERS=(brdf-core softpca-basis softpca-perceptual softpca-edit softpca "softpca-cli softpca-editor")
LIBRARIES=(brdf-core softpca-basis softpca-perceptual softpca-edit softpca)
EXEMPT=(softpca-tests)
GUI_CRATES='egui|eframe|egui-wgpu|egui_plot|wgpu|wgpu-core|wgpu-hal|winit'

status=0

# --- 2. crate order (also lists the workspace crates for checks 1 and 3) ---
if ! meta=$(cargo metadata --format-version 1 --no-deps --offline 2>/dev/null ||
            cargo metadata --format-version 1 --no-deps); then
  echo "check-layering: cargo metadata failed (see above)" >&2
  exit 2
fi
exempt_args=()
for c in "${EXEMPT[@]}"; do exempt_args+=(--exempt "$c"); done
crates_out=$(perl scripts/layering.pl crates "${exempt_args[@]}" -- "${LAYERS[@]}" <<<"$meta") || status=1
declare -A crate_dir=()
ndeps=0
while read -r kind name dir; do
  case $kind in
    crate) crate_dir[$name]=$dir ;;
    deps) ndeps=$name ;;
  esac
done <<<"$crates_out"

# --- 1. no GUI/GPU crates under the libraries ---
for crate in "${LIBRARIES[@]}"; do
  [ -n "${crate_dir[$crate]:-}" ] || continue   # not in the workspace yet (noted above)
  if ! tree=$(cargo tree -p "$crate" -e normal --prefix none --offline 2>/dev/null ||
              cargo tree -p "$crate" -e normal --prefix none); then
    echo "check-layering: cargo tree -p $crate failed (see above)" >&2
    status=1
    continue
  fi
  bad=$(awk '{print $1}' <<<"$tree" | grep -xE "$GUI_CRATES" | sort -u | paste -sd' ' - || true)
  if [ -n "$bad" ]; then
    echo "layering violation: library $crate has GUI/GPU crates in its normal dependencies: $bad" >&2
    echo "  (see: cargo tree -p $crate -e normal -i <crate>)" >&2
    status=1
  fi
done

# --- 3. no import cycles between files ---
src_dirs=()
for crate in $(printf '%s\n' "${!crate_dir[@]}" | sort); do
  [[ " ${EXEMPT[*]} " == *" $crate "* ]] && continue
  if [ -d "${crate_dir[$crate]}/src" ]; then
    src_dirs+=("$(realpath --relative-to=. "${crate_dir[$crate]}/src")")
  fi
done
files_out="files 0 edges 0"
if [ ${#src_dirs[@]} -gt 0 ]; then
  files_out=$(perl scripts/layering.pl files "${src_dirs[@]}") || status=1
fi
read -r _ nfiles _ nedges <<<"$files_out"

if [ $status -eq 0 ]; then
  echo "layering ok: ${#crate_dir[@]} crates, $ndeps crate dependencies, $nfiles files, $nedges file edges checked"
else
  echo "layering check FAILED (${#crate_dir[@]} crates, $ndeps crate dependencies, $nfiles files, $nedges file edges checked)" >&2
fi
exit $status
