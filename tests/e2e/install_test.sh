#!/usr/bin/env bash
# `cmake --install` into a fresh prefix, then every data-reading tool run from
# another working directory: the installed tree finds its own data.
# Usage: install_test.sh BUILD_DIR
set -euo pipefail
build=$1
prefix=$(mktemp -d)
work=$(mktemp -d)
trap 'rm -rf "$prefix" "$work"' EXIT
cmake --install "$build" --prefix "$prefix" >/dev/null
cd "$work"
"$prefix/bin/hdpv_sim" --preset sample --seed 2 --length 15 --quiet --out seq
# The network weights (PanoDARS) and the sim's calibration and textures came from share/hdpv.
"$prefix/bin/hdpv_depth" --dataset seq --method panodars --frames 0:1 --json depth.json >/dev/null
grep -q '"method": "panodars"' depth.json
# The vocabulary (loop closing) and the configs.
"$prefix/bin/hdpv_slam" --config "$prefix/share/hdpv/config/sample.yaml" --dataset seq --output run --quiet \
  --set lidar_map.enabled=false 2>/dev/null >/dev/null
test -s run/trajectory_tum.txt
"$prefix/bin/hdpv_ablation" --help >/dev/null
echo "install test: tools and data under $prefix work from $work"
