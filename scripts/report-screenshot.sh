#!/usr/bin/env bash
# Look at `softpca report`'s page as a person would: render DIR/index.html with headless Chromium
# into full-page screenshots (one PNG per viewport-high slice, top to bottom) to look at.
#
#   scripts/report-screenshot.sh [DIR] [OUT_PREFIX] [WIDTHxHEIGHT]
#     DIR          the report folder (default softpca-report)
#     OUT_PREFIX   screenshot path prefix (default DIR/screenshot → DIR/screenshot-full.png and
#                  DIR/screenshot-top.png)
#     WIDTHxHEIGHT the window of the top screenshot (default 1280x900)
#
# Skips (exit 0, says so) when no Chromium is installed; Debian: apt-get install chromium.
# The page is opened from disk with the network disabled (--host-resolver-rules maps every host
# to nowhere), so a screenshot that shows every figure is also a check that the page fetches
# nothing.
set -euo pipefail

dir=${1:-softpca-report}
prefix=${2:-$dir/screenshot}
win=${3:-1280x900}

if [[ ! -f "$dir/index.html" ]]; then
    echo "no $dir/index.html: run \`softpca report --out $dir\` first" >&2
    exit 1
fi

browser=""
for b in chromium chromium-browser google-chrome chrome; do
    if command -v "$b" >/dev/null 2>&1; then
        browser=$b
        break
    fi
done
if [[ -z "$browser" ]]; then
    echo "skipping: no chromium found (apt-get install chromium)"
    exit 0
fi

url="file://$(cd "$dir" && pwd)/index.html"
w=${win%x*}
h=${win#*x}
common=(--headless --no-sandbox --disable-gpu --hide-scrollbars --disable-extensions
    --host-resolver-rules="MAP * ~NOTFOUND" --virtual-time-budget=5000)

# The top of the page at the given window.
"$browser" "${common[@]}" --window-size="$w,$h" --screenshot="$prefix-top.png" "$url" \
    >/dev/null 2>&1
# The whole page: a window as tall as the document (Chromium has no full-page flag in headless
# screenshot mode); the height comes from the page's own layout via --dump-dom is not possible,
# so use a generous fixed height (the MERL report is about 11000 CSS px at 1280 wide;
# REPORT_SCREENSHOT_HEIGHT overrides).
full_h=${REPORT_SCREENSHOT_HEIGHT:-14000}
"$browser" "${common[@]}" --window-size="$w,$full_h" --screenshot="$prefix-full.png" "$url" \
    >/dev/null 2>&1

for f in "$prefix-top.png" "$prefix-full.png"; do
    if [[ ! -s "$f" ]]; then
        echo "chromium wrote no $f" >&2
        exit 1
    fi
    echo "$f"
done
