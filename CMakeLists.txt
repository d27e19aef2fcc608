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
# The sanitizer and cross builds run tests only: their benchmarks would measure nothing useful.
option(CMN_BUILD_BENCH "Build the benchmarks (cmn_bench) with the tests" ON)
option(CMN_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
set(CMN_SANITIZE "" CACHE STRING "Sanitizers to build with: '', 'address,undefined' or 'thread'")

add_library(cmn_warnings INTERFACE)
target_compile_options(cmn_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Wnull-dereference
  -Wimplicit-fallthrough)
if(CMN_WERROR)
  target_compile_options(cmn_warnings INTERFACE -Werror)
endif()

# No fused multiply-add unless the source asks for one: GCC contracts a*b+c by default where the
# CPU has FMA (every arm64 board; x86-64 only with -mfma), and the rounding it saves moves the
# filters' results. With it off, an arm64 build computes what the amd64 tests and cmn-sim figures
# measured (tools/test-arm64).
add_compile_options(-ffp-contract=off)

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
  if(CMN_BUILD_BENCH)
    find_package(benchmark REQUIRED)
  endif()
endif()
if(CMN_BUILD_TESTS OR CMN_BUILD_FUZZ)
  add_subdirectory(tests)
endif()

# --- Installation and the Debian packages (tools/make-deb, docs/packaging.md) ----------------
# Three packages from one CPack configuration, one component each:
#   cmn        (daemon) cmnd, cmnctl, cmn-hw, the units, sysusers and udev rules, /etc/cmn/cmnd.yaml
#              (a conffile), the sample maps and the config reference. Links no OpenCV.
#   cmn-tools  (tools)  cmn-map (photos, `tune`), cmn-sim, cmn-rt-jitter: OpenCV with highgui.
#   cmn-rgb    (rgb)    the RGB network's plugin, cmn-rgb-dnn.so (OpenCV's DNN), for perception.mode rgb.
# Layout: binaries in bin; units, sysusers and udev rules where systemd and udev look in /usr; the
# plugin in lib/<triplet>/cmn (estimators/rgb/rgb_occupancy_model.cpp looks there).
include(GNUInstallDirs)
install(TARGETS cmnd cmnctl cmn-hw RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT daemon)
install(TARGETS cmn-map cmn-sim cmn-rt-jitter RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
install(TARGETS cmn_rgb_dnn LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmn COMPONENT rgb)
install(FILES systemd/cmnd.service systemd/cmnd.socket DESTINATION lib/systemd/system COMPONENT daemon)
install(FILES systemd/sysusers.d/cmn.conf DESTINATION lib/sysusers.d COMPONENT daemon)
install(FILES systemd/udev/60-cmn.rules DESTINATION lib/udev/rules.d COMPONENT daemon)
# configs/sim.yaml names its maps relative to itself (configs/maps); the installed copy points at
# where the maps are installed.
set(CMN_MAPS_INSTALL_DIR ${CMAKE_INSTALL_FULL_DATADIR}/cmn/maps)
file(READ configs/sim.yaml CMN_SIM_YAML)
string(REPLACE ": maps/" ": ${CMN_MAPS_INSTALL_DIR}/" CMN_SIM_YAML "${CMN_SIM_YAML}")
file(WRITE ${CMAKE_BINARY_DIR}/cmnd.yaml "${CMN_SIM_YAML}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS configs/sim.yaml)
install(FILES ${CMAKE_BINARY_DIR}/cmnd.yaml DESTINATION /etc/cmn COMPONENT daemon)
install(DIRECTORY configs/maps/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cmn/maps COMPONENT daemon)
# Debian wants a copyright file and a changelog in each package's doc folder
# (/usr/share/doc/PACKAGE); gzip -n keeps the changelog's bytes the same from build to build.
execute_process(COMMAND gzip -9nc ${PROJECT_SOURCE_DIR}/systemd/deb/changelog
                OUTPUT_FILE ${CMAKE_BINARY_DIR}/changelog.gz COMMAND_ERROR_IS_FATAL ANY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS systemd/deb/changelog)
foreach(cmn_pkg cmn cmn-tools cmn-rgb)
  if(cmn_pkg STREQUAL "cmn")
    set(cmn_comp daemon)
  elseif(cmn_pkg STREQUAL "cmn-tools")
    set(cmn_comp tools)
  else()
    set(cmn_comp rgb)
  endif()
  install(FILES systemd/deb/copyright ${CMAKE_BINARY_DIR}/changelog.gz DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/${cmn_pkg} COMPONENT ${cmn_comp})
endforeach()
install(FILES docs/config.md DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/cmn COMPONENT daemon)

set(CPACK_GENERATOR DEB)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL daemon tools rgb)
# The packages install where the rewritten cmnd.yaml and the units (ExecStart=/usr/bin/cmnd) say:
# tools/make-deb configures with CMAKE_INSTALL_PREFIX=/usr.
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_PACKAGE_NAME cmn)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})  # tools/make-deb --version overrides it
set(CPACK_PACKAGE_VENDOR "cmn")
set(CPACK_PACKAGE_CONTACT "cmn maintainers <maintainers@users.noreply.cmn.example>")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# tools and rgb depend on the same version of cmn (CPack writes "cmn (= VERSION)").
set(CPACK_DEBIAN_ENABLE_COMPONENT_DEPENDS ON)
set(CPACK_COMPONENT_TOOLS_DEPENDS daemon)
set(CPACK_COMPONENT_RGB_DEPENDS daemon)

set(CPACK_DEBIAN_DAEMON_PACKAGE_NAME cmn)
set(CPACK_DEBIAN_DAEMON_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_DAEMON_PACKAGE_RECOMMENDS "systemd")
set(CPACK_DEBIAN_DAEMON_PACKAGE_SUGGESTS "cmn-tools, cmn-rgb")
# CPack puts the first line on the Description: line and indents the others itself.
set(CPACK_DEBIAN_DAEMON_DESCRIPTION "Coarse Map Navigation daemon for small ground robots
cmnd localizes a robot on a coarse, hand-drawn map from a uniform belief and
drives it to a goal cell; cmnctl talks to it and cmn-hw brings up its devices.
The package holds no graphical or image-processing library: cmn-tools has the
map maker and the simulator, cmn-rgb the RGB network's runtime.

The package installs cmnd.service but does not enable or start it: edit
/etc/cmn/cmnd.yaml (the simulator by default), then run
systemctl enable --now cmnd. It creates the system user cmnd and group cmn.")
set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME cmn-tools)
set(CPACK_DEBIAN_TOOLS_DESCRIPTION "Coarse Map Navigation tools: map maker and simulator
cmn-map turns a photo of a drawn room into a coarse map (with a live tuning
window), derives coarse maps from building maps and inspects them; cmn-sim
measures success rates over simulated trials on real building maps and renders
them; cmn-rt-jitter measures the control loop's wake-up latency.")
set(CPACK_DEBIAN_RGB_PACKAGE_NAME cmn-rgb)
set(CPACK_DEBIAN_RGB_DESCRIPTION "Coarse Map Navigation: the RGB panorama network's runtime
The plugin cmnd loads for perception.mode rgb: it runs an ONNX model that
maps four camera views to a local occupancy grid through OpenCV's DNN
module. cmn ships no trained weights: see perception.rgb_model in
/usr/share/doc/cmn/config.md.")
# CMake 3.25's CPack does not mark /etc files as conffiles by itself: say so, so that dpkg keeps a
# locally edited cmnd.yaml on upgrade.
file(WRITE ${CMAKE_BINARY_DIR}/conffiles "/etc/cmn/cmnd.yaml\n")
set(CPACK_DEBIAN_DAEMON_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/systemd/deb/postinst ${PROJECT_SOURCE_DIR}/systemd/deb/prerm
    ${PROJECT_SOURCE_DIR}/systemd/deb/postrm ${CMAKE_BINARY_DIR}/conffiles)
set(CPACK_STRIP_FILES ON)  # the release preset keeps debug info; the packages need not
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
