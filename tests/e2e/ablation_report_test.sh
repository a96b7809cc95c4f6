#!/usr/bin/env bash
# tools/ablation.py's report.html from a finished sweep (metrics.json files
# written here, no SLAM run): the Table I grid per sequence (a row per θ,
# ATE / RTE / RRE per densifier, the best in bold, cells linking each run's
# report) and, with python3-matplotlib, its plot embedded; with Chromium the
# page also loads without a console error.
#   ablation_report_test.sh SOURCE_DIR
set -euo pipefail
SRC=$1
# The tool's own interpreter (Debian's, where python3-matplotlib lives).
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$TMP/seq"
SWEEP=$TMP/sweep
i=0
for dens in interp panodars; do
  for theta in off 1 2; do
    run=$SWEEP/runs/s1__${dens}__theta-$theta
    mkdir -p "$run"
    i=$((i + 1))
    printf '{"ate_rmse_m": %s, "rte_percent": %s, "rre_deg_per_m": %s, "frames": 100, "frames_lost": 0, "loops_closed": 1, "fps": 9}\n' \
      "0.$((20 + i))" "0.$((40 + i))" "0.00$((30 + i))" >"$run/metrics.json"
    echo "<!doctype html><title>run</title>" >"$run/report.html"
  done
done
"$PY" "$SRC/tools/ablation.py" --config "$SRC/config/sample.yaml" --dataset "s1=$TMP/seq" --out "$SWEEP" \
  --thetas off,1,2 --collect-only >/dev/null
page=$SWEEP/report.html
fail() { echo "FAIL: $*"; exit 1; }
grep -q "<table class='grid'>" "$page" || fail "no Table I grid"
[ "$(grep -o '<tr><th>' "$page" | wc -l)" -ge 3 ] || fail "expected a row per θ"
grep -q "N/A (off)" "$page" || fail "no θ = off row"
grep -q "class='best'" "$page" || fail "no best value marked"
grep -q "href='runs/s1__panodars__theta-2/report.html'" "$page" || fail "cells do not link the runs' reports"
grep -q "0.21" "$page" || fail "ATE of the first run missing"
if "$PY" -c "import matplotlib" 2>/dev/null; then
  grep -q "src='data:image/png;base64," "$page" || fail "plot not embedded"
else
  echo "note: python3-matplotlib not installed, plot not checked"
fi
for b in chromium chromium-browser google-chrome; do
  if command -v "$b" >/dev/null 2>&1; then
    timeout 120 "$b" --headless --no-sandbox --disable-gpu --user-data-dir="$TMP/profile" --enable-logging=stderr \
      --v=0 --virtual-time-budget=5000 --dump-dom "file://$page" >"$TMP/dom.html" 2>"$TMP/console.txt" ||
      fail "chromium failed"
    if grep -E "CONSOLE.*(Uncaught|Error)" "$TMP/console.txt"; then fail "console error"; fi
    grep -q "class=\"grid\"" "$TMP/dom.html" || fail "grid not in the loaded page"
    break
  fi
done
echo "ablation report test passed"
