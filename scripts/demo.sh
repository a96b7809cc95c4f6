#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to a SLAM result:
# installs missing packages, builds, generates the sample sequence (once,
# cached under data/sample), runs hdpv_slam on it and prints ATE/RTE/RRE.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
BUILD_DIR=${HDPV_BUILD_DIR:-build}
bash scripts/install-deps.sh
bash scripts/build.sh
BIN="$ROOT/$BUILD_DIR/bin"

SAMPLE="$ROOT/data/sample"
SAMPLE_DIR="$SAMPLE" bash scripts/make_sample.sh   # generated once, then reused

OUT="$ROOT/data/runs/demo"
"$BIN/hdpv_slam" --config config/sample.yaml --dataset "$SAMPLE" --output "$OUT" --overwrite
echo
echo "== hdpv demo: sample sequence =="
"$BIN/hdpv_eval" --gt "$SAMPLE/groundtruth_tum.txt" --est "$OUT/trajectory_tum.txt" --format tum \
  --lengths 25,50,75,100,125,150
echo "report:     $OUT/report.html"
echo "metrics:    $OUT/metrics.json"
echo "trajectory: $OUT/trajectory_tum.txt (and trajectory_kitti.txt)"
echo "LiDAR map:  $OUT/map_lidar.ply (registered with the estimate; map_lidar_gt.ply with the reference poses)"
echo "ego mask:   $OUT/ego_mask.png (the ego vehicle found in the panoramas; docs/real_traits.md)"
