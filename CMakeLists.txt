cmake_minimum_required(VERSION 3.25)
project(cmn VERSION 0.1.0 LANGUAGES CXX)

# Coarse Map Navigation daemon and tools. Layout and dependency rules: docs/DESIGN.md §2.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(CMN_WERROR "Treat warnings as errors" ON)
option(CMN_BUILD_TESTS "Build unit tests and benchmarks" ON)
option(CMN_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
set(CMN_SANITIZE "" CACHE STRING "Sanitizers to build with: '', 'address,undefined' or 'thread'")

add_library(cmn_warnings INTERFACE)
target_compile_options(cmn_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Wnull-dereference
  -Wimplicit-fallthrough)
if(CMN_WERROR)
  target_compile_options(cmn_warnings INTERFACE -Werror)
endif()

if(CMN_BUILD_FUZZ)
  # Coverage feedback from the libraries under test, not only from the fuzz targets' own files.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

if(CMN_SANITIZE)
  add_compile_options(-fsanitize=${CMN_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${CMN_SANITIZE})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs highgui dnn)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(estimators)
add_subdirectory(hal)
add_subdirectory(rt)
add_subdirectory(daemon)
add_subdirectory(tools)

if(CMN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
endif()
if(CMN_BUILD_TESTS OR CMN_BUILD_FUZZ)
  add_subdirectory(tests)
endif()

# --- Installation and the Debian package (tools/make-deb) -------------------------------------
# Layout: binaries in bin; systemd units, sysusers and udev rules where systemd and udev look in
# /usr; the default config in /etc/cmn (a conffile: upgrades keep local edits); sample maps and the
# config reference in share.
include(GNUInstallDirs)
foreach(cmn_bin cmnd cmnctl cmn-map cmn-sim)
  if(TARGET ${cmn_bin})  # cmnd and cmnctl arrive with issue 4's other parts
    install(TARGETS ${cmn_bin} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()
install(FILES systemd/cmnd.service systemd/cmnd.socket DESTINATION lib/systemd/system)
install(FILES systemd/sysusers.d/cmn.conf DESTINATION lib/sysusers.d)
install(FILES systemd/udev/60-cmn.rules DESTINATION lib/udev/rules.d)
# configs/sim.yaml names its maps relative to itself (configs/maps); the installed copy points at
# where the maps are installed.
set(CMN_MAPS_INSTALL_DIR ${CMAKE_INSTALL_FULL_DATADIR}/cmn/maps)
file(READ configs/sim.yaml CMN_SIM_YAML)
string(REPLACE ": maps/" ": ${CMN_MAPS_INSTALL_DIR}/" CMN_SIM_YAML "${CMN_SIM_YAML}")
file(WRITE ${CMAKE_BINARY_DIR}/cmnd.yaml "${CMN_SIM_YAML}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS configs/sim.yaml)
install(FILES ${CMAKE_BINARY_DIR}/cmnd.yaml DESTINATION /etc/cmn)
install(DIRECTORY configs/maps/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cmn/maps)
install(FILES docs/config.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

set(CPACK_GENERATOR DEB)
# The package installs where the rewritten cmnd.yaml and the units (ExecStart=/usr/bin/cmnd) say:
# tools/make-deb configures with CMAKE_INSTALL_PREFIX=/usr.
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_PACKAGE_NAME cmn)
set(CPACK_PACKAGE_VENDOR "cmn")
set(CPACK_PACKAGE_CONTACT "cmn maintainers <maintainers@users.noreply.cmn.example>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Coarse Map Navigation daemon for small ground robots")
# CPack puts the summary on the Description: line and indents these lines itself.
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION "cmnd localizes a robot on a coarse, hand-drawn map from a uniform belief and
drives it to a goal cell; cmnctl talks to it, cmn-map makes coarse maps and
cmn-sim measures success rates in simulation.

The package installs cmnd.service but does not enable or start it: edit
/etc/cmn/cmnd.yaml (the simulator by default), then run
systemctl enable --now cmnd. It creates the system user cmnd and group cmn.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "systemd")
# CMake 3.25's CPack does not mark /etc files as conffiles by itself: say so, so that dpkg keeps a
# locally edited cmnd.yaml on upgrade.
file(WRITE ${CMAKE_BINARY_DIR}/conffiles "/etc/cmn/cmnd.yaml\n")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/systemd/deb/postinst ${PROJECT_SOURCE_DIR}/systemd/deb/prerm
    ${PROJECT_SOURCE_DIR}/systemd/deb/postrm ${CMAKE_BINARY_DIR}/conffiles)
set(CPACK_STRIP_FILES ON)  # the release preset keeps debug info; the package need not
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
