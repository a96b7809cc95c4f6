#!/usr/bin/env bash
# Throughput of hdpv_slam in one command: frames/s, ms per frame of each
# stage, peak RSS and ATE for the default, RPV-SLAM and PanoDARS
# configurations on the sample (1024x512) and on a 2000x1000 sequence.
# With --baseline DIR (another build's bin/ folder, e.g. of an older
# commit), every run is repeated with that build, alternating A B A B, and
# the ratio printed: on a noisy machine only a comparison made in one run
# means anything.
#
# Usage: scripts/bench.sh [--baseline BIN_DIR] [--repeat N] [--quick]
#   --repeat N   runs per configuration and build (default 1; the median is shown)
#   --quick      the sample only, 120 frames
# Environment: HDPV_BUILD_DIR (default build).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
BIN="$ROOT/${HDPV_BUILD_DIR:-build}/bin"
BASE=""
REPEAT=1
QUICK=0
while [ $# -gt 0 ]; do
  case "$1" in
    --baseline) BASE=$(cd "$2" && pwd); shift 2 ;;
    --repeat) REPEAT=$2; shift 2 ;;
    --quick) QUICK=1; shift ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "bench: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ ! -x "$BIN/hdpv_slam" ]; then bash scripts/build.sh; fi
if [ -n "$BASE" ] && [ ! -x "$BASE/hdpv_slam" ]; then
  echo "bench: $BASE/hdpv_slam not found (--baseline wants a build's bin/ folder)" >&2
  exit 2
fi

SAMPLE="$ROOT/data/sample"
SAMPLE_DIR="$SAMPLE" bash scripts/make_sample.sh
SEQS=("sample=$SAMPLE")
if [ "$QUICK" = 0 ]; then
  BIG="$ROOT/data/bench/yuto23_2000"
  if [ ! -f "$BIG/.complete" ]; then
    echo "bench: generating $BIG (once)" >&2
    "$BIN/hdpv_sim" --preset yuto --seed 23 --length 120 --width 2000 --height 1000 --out "$BIG" --overwrite --quiet
    touch "$BIG/.complete"
  fi
  SEQS+=("2000x1000=$BIG")
fi
LAST=""
[ "$QUICK" = 1 ] && LAST="--set dataset.last_frame=119"

declare -A CONFIGS=(
  [default]=""
  [rpv]="--set depth_association.enabled=false --set loop_closing.enabled=false"
  [panodars]="--set depth.densifier.method=panodars"
)
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
RESULTS="$WORK/results.tsv"
: > "$RESULTS"
# The LiDAR map is left out: it runs after the frames and is not SLAM throughput.
for seq in "${SEQS[@]}"; do
  name=${seq%%=*}
  dir=${seq#*=}
  for cfg in default rpv panodars; do
    for ((r = 0; r < REPEAT; ++r)); do
      for build in A B; do
        [ "$build" = B ] && [ -z "$BASE" ] && continue
        bin=$BIN
        [ "$build" = B ] && bin=$BASE
        out="$WORK/$name-$cfg-$build-$r"
        # shellcheck disable=SC2086
        "$bin/hdpv_slam" --config config/sample.yaml --dataset "$dir" --output "$out" --quiet \
          --set lidar_map.enabled=false ${CONFIGS[$cfg]} $LAST >/dev/null 2>"$out.err" ||
          { echo "bench: $name $cfg ($build) failed:" >&2; cat "$out.err" >&2; exit 1; }
        python3 - "$out/metrics.json" "$name" "$cfg" "$build" >>"$RESULTS" <<'EOF'
import json, sys
m = json.load(open(sys.argv[1]))
s = m["stage_ms"]
print("\t".join([sys.argv[2], sys.argv[3], sys.argv[4], str(m["fps"]), str(m["peak_rss_mb"]),
                 str(m.get("ate_rmse_m", float("nan")))] + [str(s[k]) for k in
                 ("load", "depth", "features", "tracking", "association", "mapping", "loop")]))
EOF
        echo "bench: $name $cfg ($build) done" >&2
      done
    done
  done
done

python3 - "$RESULTS" "${BASE:+1}" <<'EOF'
import statistics, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
have_base = len(sys.argv) > 2 and sys.argv[2] == "1"
groups = {}
for r in rows:
    groups.setdefault((r[0], r[1], r[2]), []).append([float(x) for x in r[3:]])
def med(v, i):
    return statistics.median(x[i] for x in v)
stages = ["load", "depth", "features", "tracking", "assoc", "mapping", "loop"]
head = f"{'sequence':10} {'config':16} {'frames/s':>8} {'peak MB':>8} {'ATE m':>7} " + " ".join(f"{s:>8}" for s in stages)
if have_base:
    head += f" {'fps / baseline':>15}"
print(head)
for (seq, cfg, build), v in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2])):
    line = f"{seq:10} {cfg + ('' if build == 'A' else ' (base)'):16} {med(v, 0):8.2f} {med(v, 1):8.0f} {med(v, 2):7.3f} "
    line += " ".join(f"{med(v, 3 + i):8.2f}" for i in range(len(stages)))
    if have_base and build == "A" and (seq, cfg, "B") in groups:
        line += f" {med(v, 0) / med(groups[(seq, cfg, 'B')], 0):15.3f}"
    print(line)
print("stage columns: mean ms per frame; frames/s = frames / wall time of the run (LiDAR map off)")
EOF
