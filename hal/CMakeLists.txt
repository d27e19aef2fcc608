# cmn_hal_iface: the device interfaces, the sample types and the hand-offs that every backend and
# rt/ share (devices.hpp, types.hpp, latest_slot.hpp, deadman.hpp). Header-only: what rt/ may see
# without linking the simulator, the mocks or a driver (docs/DESIGN.md §2). The cold-path
# conversions declared in types.hpp (to_scan, to_sample, device_state_name; they allocate or are
# for messages) are defined in cmn_hal, so code linking only this target must not call them.
add_library(cmn_hal_iface INTERFACE)
target_link_libraries(cmn_hal_iface INTERFACE cmn_estimators)

# cmn_hal: the interfaces' cold-path definitions (types.cpp), the simulator backend (hal/sim/)
# and the scriptable mock (hal/mock/).
file(GLOB_RECURSE CMN_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(CMN_HAL_SOURCES)
  add_library(cmn_hal ${CMN_HAL_SOURCES})
  target_link_libraries(cmn_hal PUBLIC cmn_hal_iface cmn_map_io Threads::Threads
                        PRIVATE cmn_warnings)
  # hal/sim/world_sim.cpp: connected components and the distance transform of the simulated world
  # (cmn_map_io, which reads the world map, links no OpenCV).
  target_link_libraries(cmn_hal PRIVATE opencv_core opencv_imgproc)
  target_include_directories(cmn_hal SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  # hal/usb/: hot-plug and reset through libusb (Debian 12: libusb-1.0-0-dev, built with udev).
  pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
  target_link_libraries(cmn_hal PRIVATE PkgConfig::LIBUSB)
else()
  add_library(cmn_hal INTERFACE)
  target_link_libraries(cmn_hal INTERFACE cmn_hal_iface cmn_map_io)
endif()
