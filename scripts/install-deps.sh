#!/usr/bin/env bash
# Installs the Debian 12 packages hdpv needs. Idempotent: quiet and quick when
# everything is present. Needs root (or sudo) only when something is missing.
#   --fuzz: also clang and its runtime (libFuzzer, sanitizers) and time (CPU
#           seconds per target) for scripts/fuzz.sh.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libopencv-dev libceres-dev libsuitesparse-dev
  libpcl-dev libyaml-cpp-dev libtinyxml2-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libembree-dev libtbb-dev libcli11-dev libspdlog-dev libnanoflann-dev
  chromium python3-matplotlib
)
for arg in "$@"; do
  case "$arg" in
    --fuzz) PACKAGES+=(clang libclang-rt-14-dev time) ;;
    *) echo "install-deps: unknown option $arg" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done" >&2
