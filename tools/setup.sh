#!/usr/bin/env bash
# Installs what the build needs (Debian 12 packages only), configures and builds one CMake preset.
# Quick when nothing changed: dpkg is asked, not apt, and ninja rebuilds only what changed.
#   tools/setup.sh [PRESET] [--no-build]
#     PRESET: release (default), debug, asan, tsan, fuzz, arm64-release
#     --no-build: install and configure only
# arm64-release also makes the arm64 sysroot, build/sysroot-arm64: a Debian 12 arm64 root
# (debootstrap, run through qemu-user-static) with the target's -dev packages (docs/packaging.md).
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"
build=1
[ "${2:-}" = --no-build ] && build=0

packages=(cmake ninja-build g++ pkg-config
  libeigen3-dev libopencv-dev libpng-dev zlib1g-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev libusb-1.0-0-dev libsystemd-dev libboost-dev
  umockdev libumockdev-dev
  python3-onnx
  xvfb xauth xdotool)
case "$preset" in
  fuzz) packages+=(clang libclang-rt-14-dev) ;;
  arm64-release) packages+=(crossbuild-essential-arm64 qemu-user-static binfmt-support debootstrap) ;;
esac
# What the arm64 sysroot holds: the target's side of the packages above, and dpkg-dev for the
# packages' dependency list (dpkg-shlibdeps runs inside it).
sysroot_packages=(libc6-dev libstdc++-12-dev dpkg-dev
  libeigen3-dev libopencv-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev libgtest-dev libgmock-dev
  libbenchmark-dev libusb-1.0-0-dev libsystemd-dev libboost-dev libpng-dev libumockdev-dev umockdev)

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

# The arm64 sysroot: debootstrapped once, then topped up with what is missing.
if [ "$preset" = arm64-release ]; then
  sysroot=build/sysroot-arm64
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  if [ ! -x "$sysroot/usr/bin/apt-get" ]; then
    echo "setup: debootstrapping the arm64 sysroot in $sysroot (minutes: every package's scripts run under qemu)" >&2
    mkdir -p build
    "${sudo_cmd[@]}" debootstrap --arch=arm64 --variant=minbase bookworm "$sysroot" http://deb.debian.org/debian >&2
  fi
  missing=()
  for p in "${sysroot_packages[@]}"; do
    "${sudo_cmd[@]}" chroot "$sysroot" dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
      missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${missing[*]} into $sysroot" >&2
    "${sudo_cmd[@]}" chroot "$sysroot" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" chroot "$sysroot" apt-get install -y -qq --no-install-recommends \
      "${missing[@]}" >&2
  fi
  # Programs run under qemu-aarch64 -L sysroot see the sysroot's file for any path it has: its
  # /dev/ptmx (a device node of no devpts here) would make every pseudo-terminal fail with ENODEV
  # (the device emulators' ptys); without it, qemu opens this machine's.
  "${sudo_cmd[@]}" rm -f "$sysroot/dev/ptmx"
  # The cross linker follows the root's symlinks on this machine: an absolute one (libz.so, the
  # BLAS / LAPACK alternatives) would point out of the root, so they are made relative.
  root_abs=$(realpath "$sysroot")
  while IFS= read -r link; do
    target=$(readlink "$link")
    case "$target" in /*) ;; *) continue ;; esac
    "${sudo_cmd[@]}" ln -sfn "$(realpath -m -s --relative-to="$(dirname "$link")" "$root_abs$target")" "$link"
  done < <(find "$root_abs/usr/lib" "$root_abs/etc/alternatives" -type l 2>/dev/null)
fi

build_dir=build
[ "$preset" = release ] || build_dir="build/$preset"
if [ ! -f "$build_dir/build.ninja" ]; then
  cmake --preset "$preset" >&2
fi
[ "$build" -eq 1 ] || exit 0
cmake --build "$build_dir" -j "$(nproc)" >&2
