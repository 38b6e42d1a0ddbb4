#!/usr/bin/env bash
# Fails when egui, eframe, wgpu or winit appear in the normal dependency tree of the libraries
# (brdf-core, softpca). One-way layering: brdf-core <- softpca <- {cli, editor-app}.
set -euo pipefail
cd "$(dirname "$0")/.."
status=0
for crate in brdf-core softpca; do
  tree=$(cargo tree -p "$crate" -e normal --prefix none --offline 2>/dev/null || cargo tree -p "$crate" -e normal --prefix none)
  bad=$(echo "$tree" | awk '{print $1}' | grep -E '^(egui|eframe|egui-wgpu|egui_plot|wgpu|wgpu-core|wgpu-hal|winit)$' | sort -u || true)
  if [ -n "$bad" ]; then
    echo "layering violation: $crate depends on: $bad" >&2
    status=1
  fi
  # softpca must not depend on the apps, brdf-core must not depend on softpca.
  if [ "$crate" = brdf-core ] && echo "$tree" | awk '{print $1}' | grep -qx softpca; then
    echo "layering violation: brdf-core depends on softpca" >&2; status=1
  fi
done
[ $status -eq 0 ] && echo "layering ok"
exit $status
