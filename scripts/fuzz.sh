#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang, ASan + UBSan) into
# ${HDPV_FUZZ_BUILD_DIR:-build-fuzz} and runs each for SECONDS (default 60)
# from its seed corpus, printing per target the executions and what it found.
# Exits non-zero when any target found a crash, hang, leak, out-of-memory or
# sanitizer report; the input is left in <build>/fuzz/findings/.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]      e.g. scripts/fuzz.sh 300 config cnn
#
# HDPV_FUZZ_JOBS=N runs N targets at a time (default 1); HDPV_FUZZ_RUNS=N stops a
# target after N executions when that comes before SECONDS; HDPV_JOBS: build jobs.
# New corpus entries go to <build>/fuzz/corpus/<target>/, never into the repo.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
[ $# -gt 0 ] && shift
BUILD_DIR=${HDPV_FUZZ_BUILD_DIR:-build-fuzz}
FUZZ_JOBS=${HDPV_FUZZ_JOBS:-1}
ALL_TARGETS=(lcp ccp ground_truth lidar_scan depth_png config tum kitti cnn vocabulary)
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL_TARGETS[@]}")

bash scripts/install-deps.sh --fuzz
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$BUILD_DIR" -G Ninja -DHDPV_FUZZ=ON -DHDPV_BUILD_TESTS=OFF \
    -DHDPV_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
fi
cmake --build "$BUILD_DIR" -j"${HDPV_JOBS:-$(nproc)}" --target hdpv_fuzz_all

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:print_stacktrace=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
OUT="$BUILD_DIR/fuzz"
mkdir -p "$OUT/findings" "$OUT/logs"

run_target() {
  local name=$1 exe="$OUT/${1}_fuzz" args=() work="$OUT/corpus/$1"
  [ -x "$exe" ] || { echo "fuzz: $exe not built" >"$OUT/logs/$name.log"; return 1; }
  [ -f "fuzz/dict/$name.dict" ] && args=(-dict="fuzz/dict/$name.dict")
  [ -n "${HDPV_FUZZ_RUNS:-}" ] && args+=(-runs="$HDPV_FUZZ_RUNS")
  mkdir -p "$work"
  rm -f "$OUT/findings/$name-"*
  # CPU seconds (user + system) of the fuzzer to <name>.cpu: on a shared machine
  # wall seconds overstate the work done.
  local t0 t1
  t0=$(date +%s.%N)
  /usr/bin/time -f '%U %S' -o "$OUT/logs/$name.time" \
  "$exe" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$OUT/findings/$name-" "${args[@]}" "$work" "fuzz/corpus/$name" \
    >"$OUT/logs/$name.log" 2>&1 || true
  t1=$(date +%s.%N)
  # (time's first line is "Command exited with non-zero status N" when it failed)
  tail -n1 "$OUT/logs/$name.time" | awk -v t0="$t0" -v t1="$t1" '{printf "%.0f %.0f\n", $1 + $2, t1 - t0}' \
    >"$OUT/logs/$name.cpu"
}

pids=()
for name in "${TARGETS[@]}"; do
  run_target "$name" &
  pids+=($!)
  while [ "$(jobs -rp | wc -l)" -ge "$FUZZ_JOBS" ]; do wait -n || true; done
done
for p in "${pids[@]}"; do wait "$p" || true; done

status=0
printf '%-14s %12s %8s %6s %6s %7s  %s\n' target executions exec/s cpu_s wall_s corpus result
for name in "${TARGETS[@]}"; do
  log="$OUT/logs/$name.log"
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  read -r cpu wall <"$OUT/logs/$name.cpu" 2>/dev/null || cpu='?' wall='?'
  units=$(find "$OUT/corpus/$name" -type f 2>/dev/null | wc -l)
  found=$(find "$OUT/findings" -name "$name-*" -type f 2>/dev/null | sort | tr '\n' ' ')
  result=ok
  if [ -n "$found" ] || grep -qE '^(==[0-9]+==ERROR|SUMMARY: |.*runtime error:)' "$log" || [ -z "$execs" ]; then
    result="FOUND: ${found:-see $log}"
    status=1
  fi
  printf '%-14s %12s %8s %6s %6s %7s  %s\n' "$name" "${execs:-?}" "${rate:-?}" "${cpu:-?}" "${wall:-?}" "$units" "$result"
done
exit $status
