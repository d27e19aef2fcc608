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
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs highgui)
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
