# Cross build for arm64 (aarch64) boards with Debian's cross compiler (crossbuild-essential-arm64)
# against a Debian 12 arm64 root that holds the target's libraries and headers (a sysroot, made by
# tools/setup.sh arm64-release: debootstrap --arch=arm64, then the -dev packages inside it). Debian
# cannot install the arm64 -dev packages beside the amd64 ones on the build machine: OpenCV's pull
# in GDAL, and libyaml-cpp-dev is not Multi-Arch: same (docs/packaging.md).
# Programs built here run under qemu-user-static with the sysroot as their root (tests, ctest's
# test discovery).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc-12)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++-12)
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES CMN_SYSROOT)  # try_compile projects see it too
if(NOT CMN_SYSROOT)
  message(FATAL_ERROR "arm64 toolchain: set CMN_SYSROOT to the arm64 root (tools/setup.sh arm64-release makes one)")
endif()
if(NOT EXISTS ${CMN_SYSROOT}/usr/lib/aarch64-linux-gnu/libc.so.6)
  message(FATAL_ERROR "arm64 toolchain: ${CMN_SYSROOT} is no arm64 Debian root (no usr/lib/aarch64-linux-gnu/libc.so.6); run tools/setup.sh arm64-release")
endif()
set(CMAKE_SYSROOT ${CMN_SYSROOT})
set(CMAKE_FIND_ROOT_PATH ${CMN_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(ENV{PKG_CONFIG_SYSROOT_DIR} ${CMN_SYSROOT})
set(ENV{PKG_CONFIG_LIBDIR} ${CMN_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${CMN_SYSROOT}/usr/share/pkgconfig)
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64-static -L ${CMN_SYSROOT})
# Debian's multiarch library folder, /usr/lib/aarch64-linux-gnu, as GNUInstallDirs picks natively
# (it does not when cross-compiling): the RGB plugin's place (estimators/CMakeLists.txt).
set(CMAKE_INSTALL_LIBDIR lib/${CMAKE_LIBRARY_ARCHITECTURE} CACHE PATH "object code libraries (Debian multiarch)")
# The package's architecture is the target's, not dpkg's on this machine.
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64 CACHE STRING "")
