#!/usr/bin/env bash
# report.html in a real headless browser (Debian's Chromium): the page loads
# without a script error, its own check (the script at the end of
# src/pipeline/report.cpp: every plot has a visible data mark, every image
# decoded) passes, the expected plots are all there and the page fits a
# 1400 px window without sideways scrolling.
#
#   report_browser_test.sh BIN_DIR WORK_DIR [PIPELINE_TESTS]
#       generates a short sequence (cached in WORK_DIR/seq), runs hdpv_slam on
#       it and checks its report; with PIPELINE_TESTS (hdpv_pipeline_tests) also
#       a synthetic 12000-frame report (the decimation of a ~10 km run).
#   report_browser_test.sh --report FILE.html [PLOT_ID ...]
#       checks an existing report (e.g. a long run's) for the given plots.
#
# Exit 77 (ctest: skipped) when no Chromium is installed.
set -euo pipefail

REQUIRED_PLOTS="topview ape rte rre tracking depth association times map"

find_browser() {
  for b in chromium chromium-browser google-chrome; do
    if command -v "$b" >/dev/null 2>&1; then
      command -v "$b"
      return 0
    fi
  done
  return 1
}

BROWSER=$(find_browser) || {
  echo "SKIP: no chromium found (scripts/install-deps.sh installs Debian's chromium)"
  exit 77
}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

failures=0
fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}

# check_report FILE MIN_IMAGES PLOT_ID...
check_report() {
  local file=$1 min_images=$2
  shift 2
  local name
  name=$(basename "$(dirname "$file")")/$(basename "$file")
  [ -s "$file" ] || { fail "$name: missing or empty"; return; }
  local kb=$(( $(stat -c %s "$file") / 1024 ))
  # --virtual-time-budget lets the load handler run before the DOM is dumped.
  if ! timeout 180 "$BROWSER" --headless --no-sandbox --disable-gpu --hide-scrollbars \
      --user-data-dir="$TMP/profile" --window-size=1400,1000 --virtual-time-budget=20000 \
      --enable-logging=stderr --v=0 --dump-dom "file://$(realpath "$file")" \
      >"$TMP/dom.html" 2>"$TMP/console.txt"; then
    fail "$name: chromium failed"
    tail -5 "$TMP/console.txt"
    return
  fi
  if grep -E "CONSOLE.*(Uncaught|Error)" "$TMP/console.txt"; then fail "$name: script error in the console"; fi
  local status
  status=$(grep -o '<p id="report-status"[^>]*>[^<]*' "$TMP/dom.html" || true)
  [ -n "$status" ] || { fail "$name: no #report-status in the page"; return; }
  echo "$name ($kb KB): ${status#*>}"
  attr() { sed -n "s/.* data-$1=\"\([^\"]*\)\".*/\1/p" <<<"$status"; }
  [ "$(attr status)" = ok ] || fail "$name: the page's own check did not pass"
  local drawn=" $(attr drawn) "
  for id in "$@"; do
    [[ "$drawn" == *" $id "* ]] || fail "$name: plot '$id' not drawn"
  done
  local width=$(attr width) images
  [ "${width%/*}" -le "${width#*/}" ] || fail "$name: wider than the window ($width px): sideways scrolling"
  images=$( (grep -o '<img ' "$TMP/dom.html" || true) | wc -l)
  [ "$images" -ge "$min_images" ] || fail "$name: $images images, expected at least $min_images"
  [ "$kb" -le 8192 ] || fail "$name: $kb KB, over 8 MB"
}

if [ "${1:-}" = "--report" ]; then
  file=$2
  shift 2
  [ $# -gt 0 ] || set -- $REQUIRED_PLOTS
  check_report "$file" 0 "$@"
else
  BIN=$1 WORK=$2 PIPELINE_TESTS=${3:-}
  mkdir -p "$WORK"
  SIM_ARGS="--preset sample --seed 3 --length 60 --width 1024 --height 512 --quiet"
  if [ ! -f "$WORK/seq/.complete" ] || [ "$(cat "$WORK/seq/.complete")" != "$SIM_ARGS" ]; then
    "$BIN/hdpv_sim" $SIM_ARGS --overwrite --out "$WORK/seq"
    echo "$SIM_ARGS" >"$WORK/seq/.complete"
  fi
  SRC=$(cd "$(dirname "$0")/../.." && pwd)
  "$BIN/hdpv_slam" --config "$SRC/config/sample.yaml" --dataset "$WORK/seq" --output "$WORK/run" --overwrite \
    --quiet >"$WORK/slam.log" 2>&1 || { cat "$WORK/slam.log"; fail "hdpv_slam failed"; exit 1; }
  # 3 snapshots x 5 images and the ego-vehicle mask.
  check_report "$WORK/run/report.html" 16 $REQUIRED_PLOTS
  if [ -n "$PIPELINE_TESTS" ]; then
    mkdir -p "$WORK/synthetic"
    HDPV_REPORT_OUT="$WORK/synthetic" "$PIPELINE_TESTS" --gtest_filter=Report.LongRunIsDecimated >/dev/null
    check_report "$WORK/synthetic/long_run.html" 0 $REQUIRED_PLOTS
  fi
fi

if [ "$failures" -gt 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "report browser test passed"
