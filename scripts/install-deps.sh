#!/usr/bin/env bash
# Installs exactly the Debian 12 packages stereoplanes builds, tests and benchmarks with.
# Idempotent: does nothing when every package is already installed. Needs root (or sudo).
#   scripts/install-deps.sh           build, tests, C++ benchmarks
#   scripts/install-deps.sh --peers   also the Python peers the benchmarks compare against
#                                     (Open3D's ICP, OpenCV's Python SGBM/BM): make peers
#   scripts/install-deps.sh --real    also python3, for scripts/real-data.sh: make real
set -euo pipefail

packages=(
  build-essential cmake make pkg-config
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-calib3d-dev
  libeigen3-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
)
if [ "${1:-}" = "--peers" ]; then
  packages+=(python3-open3d python3-opencv python3-numpy)
fi
if [ "${1:-}" = "--real" ]; then
  packages+=(python3)  # scripts/real-data.sh unpacks a real scene from a Debian package: make real
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then sudo_cmd=(sudo); else
    echo "install-deps: missing ${missing[*]}; run this script as root" >&2; exit 1; fi
fi
echo "install-deps: installing ${missing[*]}"
"${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
"${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
