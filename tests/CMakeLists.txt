include(GoogleTest)

# Shared maps live beside the checkout (../shared/maps); tests that need them skip when absent.
get_filename_component(CMN_SHARED_MAPS ${PROJECT_SOURCE_DIR}/../shared/maps ABSOLUTE)
set(CMN_TEST_DEFS CMN_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CMN_SHARED_MAPS="${CMN_SHARED_MAPS}"
    CMN_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}" CMN_PROJECT_VERSION="${PROJECT_VERSION}")

if(CMN_BUILD_TESTS)
  file(GLOB CMN_TEST_SOURCES CONFIGURE_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/estimators/*.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/hal/*.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/rt/*.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/daemon/*.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
  add_executable(cmn_tests ${CMN_TEST_SOURCES})
  target_link_libraries(cmn_tests PRIVATE cmn_hw_lib cmn_daemon cmn_rt cmn_hal cmn_map_io_cv opencv_imgcodecs cmn_rgb_model yaml-cpp GTest::gtest GTest::gmock GTest::gtest_main cmn_warnings)
  target_compile_definitions(cmn_tests PRIVATE ${CMN_TEST_DEFS})
  # zlib: tests/support/png_builder.hpp writes the PNGs that OpenCV's encoder cannot (palettes,
  # tRNS, 1-4 bit grey, interlacing) for the decoder tests.
  find_package(ZLIB REQUIRED)
  target_link_libraries(cmn_tests PRIVATE ZLIB::ZLIB)
  add_dependencies(cmn_tests cmn-map cmn-sim cmnctl cmnd cmn-hw)
  # 600 s: the emulated-robot tests drive in real time (about 2.5 min each, longer under ASan).
  gtest_discover_tests(cmn_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

  # The HAL's tests alone (and the slot re-export), without the daemon and the tools: what the
  # sanitizer builds need to check hal/ quickly (cmake --build build/tsan --target cmn_hal_tests).
  # Not part of `all` and not registered with ctest: cmn_tests runs the same tests.
  file(GLOB CMN_HAL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hal/*.cpp)
  add_executable(cmn_hal_tests EXCLUDE_FROM_ALL ${CMN_HAL_TEST_SOURCES}
                 ${CMAKE_CURRENT_SOURCE_DIR}/rt/latest_slot_test.cpp
                 ${CMAKE_CURRENT_SOURCE_DIR}/hal/support/counting_new.cpp)
  target_link_libraries(cmn_hal_tests PRIVATE cmn_hal cmn_map_io GTest::gtest GTest::gmock
                        GTest::gtest_main cmn_warnings)
  target_compile_definitions(cmn_hal_tests PRIVATE ${CMN_TEST_DEFS})

  # cmn-hw's subcommands alone (tests/tools/cmn_hw_*_test.cpp), for quick work on one device;
  # not part of `all` and not registered with ctest: cmn_tests runs the same tests.
  file(GLOB CMN_HW_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/cmn_hw_*_test.cpp)
  if(CMN_HW_TEST_SOURCES)
    add_executable(cmn_hw_tests EXCLUDE_FROM_ALL ${CMN_HW_TEST_SOURCES})
    target_link_libraries(cmn_hw_tests PRIVATE cmn_hw_lib cmn_hal GTest::gtest GTest::gmock GTest::gtest_main cmn_warnings)
    target_compile_definitions(cmn_hw_tests PRIVATE ${CMN_TEST_DEFS})
  endif()

  # The HAL's interface headers build against cmn_hal_iface alone (what rt/ links).
  add_library(cmn_hal_iface_check OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/hal/iface/iface_only.cpp)
  target_link_libraries(cmn_hal_iface_check PRIVATE cmn_hal_iface cmn_warnings)

  file(GLOB CMN_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  if(CMN_BENCH_SOURCES AND CMN_BUILD_BENCH)
    add_executable(cmn_bench ${CMN_BENCH_SOURCES})
    target_link_libraries(cmn_bench PRIVATE cmn_daemon cmn_hal cmn_map_io_cv cmn_rgb_model benchmark::benchmark
                          benchmark::benchmark_main)
    target_compile_definitions(cmn_bench PRIVATE ${CMN_TEST_DEFS})
  endif()
endif()

if(CMN_BUILD_FUZZ)
  file(GLOB CMN_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/*.cpp)
  foreach(src ${CMN_FUZZ_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE cmn_hal cmn_map_io)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# The tuning window, driven on a virtual X display (xvfb and xdotool come with tools/setup.sh).
if(CMN_BUILD_TESTS)
  add_test(NAME CmnMapTune.WindowSavesAndQuits
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/tune_gui_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(CmnMapTune.WindowSavesAndQuits PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()

# ---- hal/usb (issue 10): umockdev for the USB tests, libusb for their error codes ----------------
# tests/hal/usb_*_test.cpp (in cmn_hal_tests and cmn_tests) build testbeds with libumockdev; the
# ones that go through libusb re-run themselves under umockdev-wrapper (tests/hal/usb_testbed.hpp),
# so no separate executable is needed. tests/tools/cmn_hw_list_test.cpp uses the same testbeds.
if(CMN_BUILD_TESTS)
  pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0)
  pkg_check_modules(LIBUSB_TESTS REQUIRED IMPORTED_TARGET libusb-1.0)
  foreach(target cmn_tests cmn_hal_tests cmn_hw_tests)
    if(TARGET ${target})
      target_link_libraries(${target} PRIVATE PkgConfig::UMOCKDEV PkgConfig::LIBUSB_TESTS)
    endif()
  endforeach()
endif()
