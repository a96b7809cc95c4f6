#!/usr/bin/env bash
# Installs dependencies, builds and runs the whole test suite.
#
#   scripts/test.sh [CTEST_ARGS...]             Release build in ${HDPV_BUILD_DIR:-build}, whole suite
#   scripts/test.sh --sanitize [CTEST_ARGS...]  ASan + UBSan build (gcc, RelWithDebInfo) in
#                                               ${HDPV_ASAN_BUILD_DIR:-build-asan}, whole suite
#   scripts/test.sh --tsan [CTEST_ARGS...]      TSan build in ${HDPV_TSAN_BUILD_DIR:-build-tsan}, the
#                                               tests labelled `threads` (ctest -L threads)
#   scripts/test.sh --ci                        the normal suite, then --sanitize -L sanitize_ci
#                                               (what .ci/run runs; docs/reliability.md says why)
#
# Under --sanitize and --tsan every sanitizer report fails its test: ASan and
# UBSan halt at the first report (exit 1), LeakSanitizer fails the process at
# exit, TSan exits 66 after printing every race it saw. Reports from
# uninstrumented system libraries are suppressed by tests/tsan.supp (TSan) only,
# each line with its reason. The sanitized builds leave out the benchmarks.
# Their tests' ctest TIMEOUTs are scaled (HDPV_TEST_TIMEOUT_SCALE in
# cmake/HdpvHelpers.cmake); no test is left out.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

MODE=normal
case "${1:-}" in
  --sanitize) MODE=sanitize; shift ;;
  --tsan) MODE=tsan; shift ;;
  --ci) MODE=ci; shift ;;
esac

if [ "$MODE" = normal ]; then
  bash scripts/install-deps.sh
  bash scripts/build.sh
  BUILD_DIR=${HDPV_BUILD_DIR:-build}
  cd "$BUILD_DIR"
  ctest --output-on-failure -j"$(nproc)" "$@"
  exit 0
fi

if [ "$MODE" = ci ]; then
  bash scripts/test.sh "$@"
  # Only what the sanitize_ci suites need is built (not the apps, the simulator's
  # and the end-to-end tests).
  HDPV_BUILD_TARGETS="hdpv_core_tests hdpv_geometry_tests hdpv_io_tests hdpv_depth_tests hdpv_features_tests
    hdpv_optim_tests hdpv_mapping_tests hdpv_tracking_tests hdpv_loop_tests hdpv_eval_tests hdpv_pipeline_tests" \
    exec bash scripts/test.sh --sanitize -L sanitize_ci
fi

# configure_and_build DIR CMAKE_ARGS...: -O1 -g1 (line numbers in the reports;
# compiles faster than -O2 -g on 2 cores, and the suite still runs in minutes).
configure_and_build() {
  local dir=$1
  shift
  local gen=()
  command -v ninja >/dev/null && gen=(-G Ninja)
  if [ ! -f "$dir/CMakeCache.txt" ]; then
    cmake -S . -B "$dir" "${gen[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
      -DHDPV_BUILD_BENCH=OFF "$@"
  fi
  local targets=()
  [ -n "${HDPV_BUILD_TARGETS:-}" ] && read -r -a targets <<<"$(echo $HDPV_BUILD_TARGETS)" && targets=(--target "${targets[@]}")
  cmake --build "$dir" -j"${HDPV_JOBS:-$(nproc)}" "${targets[@]}"
}

bash scripts/install-deps.sh
if [ "$MODE" = sanitize ]; then
  BUILD_DIR=${HDPV_ASAN_BUILD_DIR:-build-asan}
  configure_and_build "$BUILD_DIR" -DHDPV_SANITIZE=ON
  # detect_leaks: LeakSanitizer at exit; halt_on_error: the first report ends the
  # process with exit 1 (UBSan's checks are recoverable unless told to halt).
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:abort_on_error=0:print_stacktrace=1:strict_init_order=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
  cd "$BUILD_DIR"
  ctest --output-on-failure -j"$(nproc)" "$@"
else
  BUILD_DIR=${HDPV_TSAN_BUILD_DIR:-build-tsan}
  configure_and_build "$BUILD_DIR" -DHDPV_TSAN=ON
  # halt_on_error=0: every race of a run is printed, the process then exits 66.
  # history_size=7: enough history to print (and match) both stacks of a race.
  # report_atomic_races=0: no report where one of the two accesses is atomic.
  # hdpv's code has no std::atomic but core/interrupt.cpp's signal flag; the
  # atomics are TBB's inline task code, whose other side (the wait for a loop's
  # end, the reuse of the caller's stack after it) is inside uninstrumented
  # libtbb: those reports are all false.
  export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=0:exitcode=66:second_deadlock_stack=1:history_size=7:report_atomic_races=0:suppressions=$ROOT/tests/tsan.supp}
  cd "$BUILD_DIR"
  # The threaded tests, unless the caller chose (e.g. `-R hdpv_depth_tests`).
  label=(-L threads)
  for a in "$@"; do
    case "$a" in -L | -R | -E | -LE | --label-regex | --tests-regex) label=() ;; esac
  done
  ctest --output-on-failure -j"$(nproc)" "${label[@]}" "$@"
fi
