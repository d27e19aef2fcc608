#!/usr/bin/env bash
# Installs what the build needs (Debian 12 packages only), configures and builds one CMake preset.
# Quick when nothing changed: dpkg is asked, not apt, and ninja rebuilds only what changed.
#   tools/setup.sh [PRESET]      PRESET: release (default), debug, asan, tsan, fuzz
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"

packages=(cmake ninja-build g++ pkg-config
  libeigen3-dev libopencv-dev libpng-dev zlib1g-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev libusb-1.0-0-dev libsystemd-dev libboost-dev
  umockdev libumockdev-dev
  python3-onnx
  xvfb xauth xdotool)
case "$preset" in
  fuzz) packages+=(clang libclang-rt-14-dev) ;;
esac

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >&2
fi

build_dir=build
[ "$preset" = release ] || build_dir="build/$preset"
if [ ! -f "$build_dir/build.ninja" ]; then
  cmake --preset "$preset" >&2
fi
cmake --build "$build_dir" -j "$(nproc)" >&2
