#!/usr/bin/env bash
# A PNG of a report.html (hdpv_slam's or tools/ablation.py's) in headless
# Chromium, as the page looks in a 1400 px wide window.
#
#   scripts/screenshot_report.sh REPORT.html OUT.png [--width PX] [--height PX] [--section LIST]
#
# Default: the whole page. --height: only its top PX pixels. --section: only
# those parts of hdpv_slam's report, a comma list of sec-head (title and
# metrics), sec-top (top view), sec-ape (error along the path), sec-rel
# (RTE / RRE per length), sec-frame (per-frame plots), sec-map, sec-loops,
# sec-frames (panoramas), sec-more; e.g. --section sec-head,sec-top.
set -euo pipefail
usage() { sed -n '5p' "$0" | sed 's/^# *//' >&2; exit 2; }
[ $# -ge 2 ] || usage
REPORT=$(realpath "$1") OUT=$2
shift 2
WIDTH=1400 HEIGHT="" SECTION=""
while [ $# -gt 0 ]; do
  case $1 in
    --width) WIDTH=$2; shift 2 ;;
    --height) HEIGHT=$2; shift 2 ;;
    --section) SECTION=$2; shift 2 ;;
    *) usage ;;
  esac
done
BROWSER=""
for b in chromium chromium-browser google-chrome; do
  if command -v "$b" >/dev/null 2>&1; then BROWSER=$(command -v "$b"); break; fi
done
[ -n "$BROWSER" ] || { echo "screenshot_report: no chromium (sudo apt-get install chromium)" >&2; exit 1; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
run() {
  timeout 180 "$BROWSER" --headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$TMP/profile" \
    --virtual-time-budget=20000 "$@" 2>/dev/null
}
URL="file://$REPORT"
[ -z "$SECTION" ] || URL="$URL#only=$SECTION"
if [ -z "$HEIGHT" ]; then
  # hdpv_slam's report writes its height into #report-status once loaded;
  # other pages get a tall window.
  HEIGHT=$(run --window-size="$WIDTH,1000" --dump-dom "$URL" |
    sed -n 's/.*id="report-status"[^>]* data-height="\([0-9]*\)".*/\1/p' | head -1)
  HEIGHT=${HEIGHT:-6000}
fi
run --window-size="$WIDTH,$HEIGHT" --screenshot="$(realpath -m "$OUT")" "$URL" >/dev/null
echo "screenshot_report: wrote $OUT (${WIDTH}x${HEIGHT})"
